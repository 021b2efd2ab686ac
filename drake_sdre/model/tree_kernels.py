"""Compiled M(q) and C(q, v) of a kinematic tree (drake_sdre.model.kinematic_tree), for the
controller's compiled path (docs/method.md §3, "The compiled path").

They compute what drake_sdre.model.dynamics asks of the MultibodyPlant (the reference they are
tested against, to 1e-12): M = sum over bodies of J_b^T I_b J_b from each body's Jacobian
in its own frame, plus the reflected inertias on the diagonal; the bias term
c(q, v) = C(q, v) v by the recursive Newton-Euler algorithm with no gravity and no
acceleration; and the Christoffel C by the same exact central difference of the quadratic
c as the plant route, C[:, j] = (c(v + e_j) - c(v - e_j)) / 4. Spatial vectors are Drake's
[w; v], at the body origin, in the body frame.

Pure numerics: nothing here builds a Drake system. Plain Python until ``load``.
"""

from __future__ import annotations

import math

import numpy as np

from drake_sdre.core import _numba
from drake_sdre.core._numba import compiled

__all__ = ["load", "mass_and_coriolis"]

_loaded = False


def load() -> None:
    """Makes the kernels numba's (compiled, or loaded from numba's cache, at their first
    call). Needs numba."""
    global _loaded
    if not _loaded:
        _numba.compile_marked(globals())
        _loaded = True


@compiled
def _body_poses(q, joints, frames):
    """(R_PB, p_PB) of every body in its parent at q (n x 3 x 3, n x 3)."""
    count = joints.shape[0]
    rotations = np.empty((count, 3, 3))
    positions = np.empty((count, 3))
    for b in range(count):
        kind, coordinate = joints[b, 1], joints[b, 2]
        frame = frames[b]
        joint_rotation = np.eye(3)  # R_FM
        offset = np.zeros(3)  # p_FM
        if kind == 0:  # revolute: R_FM = cos I + sin [a]x + (1 - cos) a a^T
            cosine, sine = math.cos(q[coordinate]), math.sin(q[coordinate])
            a0, a1, a2 = frame[12], frame[13], frame[14]
            for i in range(3):
                for j in range(3):
                    joint_rotation[i, j] = ((cosine if i == j else 0.0)
                                            + (1.0 - cosine) * frame[12 + i] * frame[12 + j])
            joint_rotation[0, 1] -= sine * a2
            joint_rotation[0, 2] += sine * a1
            joint_rotation[1, 0] += sine * a2
            joint_rotation[1, 2] -= sine * a0
            joint_rotation[2, 0] -= sine * a1
            joint_rotation[2, 1] += sine * a0
        elif kind == 1:  # prismatic: p_FM = a q
            for i in range(3):
                offset[i] = frame[12 + i] * q[coordinate]
        R_FB = np.empty((3, 3))  # R_FM R_MB
        p_FB = np.empty(3)  # p_FM + R_FM p_MB
        for i in range(3):
            total = offset[i]
            for k in range(3):
                total += joint_rotation[i, k] * frame[24 + k]
            p_FB[i] = total
            for j in range(3):
                element = 0.0
                for k in range(3):
                    element += joint_rotation[i, k] * frame[15 + 3 * k + j]
                R_FB[i, j] = element
        for i in range(3):  # R_PB = R_PF R_FB, p_PB = p_PF + R_PF p_FB
            total = frame[9 + i]
            for k in range(3):
                total += frame[3 * i + k] * p_FB[k]
            positions[b, i] = total
            for j in range(3):
                element = 0.0
                for k in range(3):
                    element += frame[3 * i + k] * R_FB[k, j]
                rotations[b, i, j] = element
    return rotations, positions


@compiled
def _to_body(rotation, position, motion, result):
    """``result`` = a spatial velocity [w; v] at Po in P, moved to Bo and expressed in B
    (R_PB, p_PB)."""
    m0 = motion[3] + motion[1] * position[2] - motion[2] * position[1]  # v + w x p
    m1 = motion[4] + motion[2] * position[0] - motion[0] * position[2]
    m2 = motion[5] + motion[0] * position[1] - motion[1] * position[0]
    for i in range(3):
        result[i] = (rotation[0, i] * motion[0] + rotation[1, i] * motion[1]
                     + rotation[2, i] * motion[2])
        result[3 + i] = rotation[0, i] * m0 + rotation[1, i] * m1 + rotation[2, i] * m2


@compiled
def _add_to_parent(rotation, position, force, parent_force):
    """``parent_force`` += a spatial force [t; f] at Bo in B, moved to Po and expressed in
    P (R_PB, p_PB)."""
    f0 = rotation[0, 0] * force[3] + rotation[0, 1] * force[4] + rotation[0, 2] * force[5]
    f1 = rotation[1, 0] * force[3] + rotation[1, 1] * force[4] + rotation[1, 2] * force[5]
    f2 = rotation[2, 0] * force[3] + rotation[2, 1] * force[4] + rotation[2, 2] * force[5]
    for i in range(3):
        parent_force[i] += (rotation[i, 0] * force[0] + rotation[i, 1] * force[1]
                            + rotation[i, 2] * force[2])
    parent_force[0] += position[1] * f2 - position[2] * f1
    parent_force[1] += position[2] * f0 - position[0] * f2
    parent_force[2] += position[0] * f1 - position[1] * f0
    parent_force[3] += f0
    parent_force[4] += f1
    parent_force[5] += f2


@compiled
def _inertia_times(inertia, motion, result):
    """``result`` = I V for a 6 x 6 spatial inertia and a spatial vector."""
    for i in range(6):
        total = 0.0
        for k in range(6):
            total += inertia[i, k] * motion[k]
        result[i] = total


@compiled
def _bias(velocity, joints, frames, inertias, rotations, positions, work, bias):
    """``bias`` = c(q, v) = C(q, v) v at the poses of ``_body_poses`` (RNEA, no gravity,
    q'' = 0); ``work``: n x 3 x 6 scratch (each body's V, A and f) and one 2 x 6 row more."""
    count = joints.shape[0]
    s, h = work[count, 0], work[count, 1]
    for b in range(count):
        parent, coordinate = joints[b, 0], joints[b, 2]
        rate = velocity[coordinate] if coordinate >= 0 else 0.0
        V, A, f = work[b, 0], work[b, 1], work[b, 2]
        if parent >= 0:
            _to_body(rotations[b], positions[b], work[parent, 0], V)
            _to_body(rotations[b], positions[b], work[parent, 1], A)
        else:
            for i in range(6):
                V[i] = A[i] = 0.0
        for i in range(6):  # the joint's twist S_b q'
            s[i] = frames[b, 27 + i] * rate
            V[i] += s[i]
        # A += V x s (motion cross product), the velocity-product acceleration
        A[0] += V[1] * s[2] - V[2] * s[1]
        A[1] += V[2] * s[0] - V[0] * s[2]
        A[2] += V[0] * s[1] - V[1] * s[0]
        A[3] += V[1] * s[5] - V[2] * s[4] + V[4] * s[2] - V[5] * s[1]
        A[4] += V[2] * s[3] - V[0] * s[5] + V[5] * s[0] - V[3] * s[2]
        A[5] += V[0] * s[4] - V[1] * s[3] + V[3] * s[1] - V[4] * s[0]
        _inertia_times(inertias[b], V, h)
        _inertia_times(inertias[b], A, f)
        # f += V x* h (force cross product)
        f[0] += V[1] * h[2] - V[2] * h[1] + V[4] * h[5] - V[5] * h[4]
        f[1] += V[2] * h[0] - V[0] * h[2] + V[5] * h[3] - V[3] * h[5]
        f[2] += V[0] * h[1] - V[1] * h[0] + V[3] * h[4] - V[4] * h[3]
        f[3] += V[1] * h[5] - V[2] * h[4]
        f[4] += V[2] * h[3] - V[0] * h[5]
        f[5] += V[0] * h[4] - V[1] * h[3]
    for i in range(bias.shape[0]):
        bias[i] = 0.0
    for b in range(count - 1, -1, -1):
        parent, coordinate = joints[b, 0], joints[b, 2]
        if coordinate >= 0:
            total = 0.0
            for i in range(6):
                total += frames[b, 27 + i] * work[b, 2, i]
            bias[coordinate] += total
        if parent >= 0:
            _add_to_parent(rotations[b], positions[b], work[b, 2], work[parent, 2])


@compiled
def _mass_matrix(joints, frames, inertias, reflected, rotations, positions, size):
    """M = sum_b J_b^T I_b J_b + diag(reflected), J_b the body Jacobian in B (6 x N)."""
    count = joints.shape[0]
    jacobians = np.zeros((count, size, 6))  # J_b's columns as rows
    momentum = np.empty(6)
    mass = np.zeros((size, size))
    for b in range(count):
        parent, coordinate = joints[b, 0], joints[b, 2]
        if parent >= 0:
            for j in range(size):
                _to_body(rotations[b], positions[b], jacobians[parent, j], jacobians[b, j])
        if coordinate >= 0:
            for i in range(6):
                jacobians[b, coordinate, i] += frames[b, 27 + i]
        for j in range(size):
            _inertia_times(inertias[b], jacobians[b, j], momentum)
            for i in range(j + 1):
                total = 0.0
                for k in range(6):
                    total += jacobians[b, i, k] * momentum[k]
                mass[i, j] += total
    for j in range(size):
        mass[j, j] += reflected[j]
        for i in range(j):
            mass[j, i] = mass[i, j]
    return mass


@compiled
def _mass_and_coriolis(q, v, joints, frames, inertias, reflected):
    """``mass_and_coriolis`` in nopython mode."""
    size = q.shape[0]
    rotations, positions = _body_poses(q, joints, frames)
    mass = _mass_matrix(joints, frames, inertias, reflected, rotations, positions, size)
    coriolis = np.empty((size, size))
    shifted = np.empty(size)
    work = np.empty((joints.shape[0] + 1, 3, 6))
    forward = np.empty(size)
    backward = np.empty(size)
    for j in range(size):
        for i in range(size):
            shifted[i] = v[i]
        shifted[j] = v[j] + 1.0
        _bias(shifted, joints, frames, inertias, rotations, positions, work, forward)
        shifted[j] = v[j] - 1.0
        _bias(shifted, joints, frames, inertias, rotations, positions, work, backward)
        for i in range(size):
            coriolis[i, j] = 0.25 * (forward[i] - backward[i])
    return mass, coriolis


def mass_and_coriolis(q: np.ndarray, v: np.ndarray, tree) -> tuple[np.ndarray, np.ndarray]:
    """(M(q), C(q, v)) of ``tree`` (a drake_sdre.model.kinematic_tree.KinematicTree), as the
    MultibodyPlant it was read from computes them (the robot's block).

    Args:
        q, v: the robot's positions and velocities (N finite floats each, not re-checked).
        tree: the robot's kinematic tree.

    Returns:
        (M, C), N x N each.
    """
    load()
    return _numba.call(_mass_and_coriolis, np.ascontiguousarray(q, dtype=np.float64),
                       np.ascontiguousarray(v, dtype=np.float64), tree.joints, tree.frames,
                       tree.inertias, tree.reflected_inertia)
