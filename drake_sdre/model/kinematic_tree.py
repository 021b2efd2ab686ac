"""A fully actuated robot's kinematic tree, read from a MultibodyPlant's Context, as the
arrays drake_sdre.model.tree_kernels computes M(q) and C(q, v) from (docs/method.md §3, "The
compiled path").

Only the bodies that move with the robot's joints are kept, parents before children; a
joint outside the robot (a welded table, another model's joint held at its Context value)
is kept as a fixed transform, which leaves the robot's block of M and of the bias term
unchanged (those joints do not move in the model's Context). Read once: a change to the
model's Context made afterwards needs a new tree.

Each body b carries, in its own frame B: the fixed pose of its joint's frame F in the
parent P (R_PF, p_PF), the joint's axis a (in F), the fixed pose of B in the joint's child
frame M (R_MB, p_MB), the joint's motion subspace S_b (a unit joint rate's spatial velocity
of B relative to P, [w; v] at Bo in B, constant) and its spatial inertia about Bo in B
(Drake's 6 x 6 [[I, m [p]x], [-m [p]x, m E]]).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex

__all__ = [
    "FIXED",
    "PRISMATIC",
    "REVOLUTE",
    "KinematicTree",
    "UnsupportedTreeError",
    "kinematic_tree",
]

REVOLUTE, PRISMATIC, FIXED = 0, 1, 2
_KINDS = {"revolute": REVOLUTE, "prismatic": PRISMATIC}


class UnsupportedTreeError(ValueError):
    """The plant holds something the tree kernels do not model (the message says what)."""


@dataclasses.dataclass(frozen=True)
class KinematicTree:
    """The robot's moving bodies, parents first (arrays read-only).

    Attributes:
        joints: n x 3 integers per body: the parent's row (-1: a fixed root frame), the
            joint's kind (REVOLUTE, PRISMATIC or FIXED) and its coordinate (-1 for FIXED).
        frames: n x 33 per body: R_PF (row-major), p_PF, a, R_MB (row-major), p_MB, S_b.
        inertias: n x 6 x 6 spatial inertias about Bo in B.
        reflected_inertia: N, added to M's diagonal (rotor inertia x gear ratio^2).
    """

    joints: np.ndarray
    frames: np.ndarray
    inertias: np.ndarray
    reflected_inertia: np.ndarray

    @property
    def num_bodies(self) -> int:
        """n, the bodies that move with the robot."""
        return self.joints.shape[0]


def _pose(transform) -> tuple[np.ndarray, np.ndarray]:
    return transform.rotation().matrix(), transform.translation()


def _motion_subspace(kind: int, axis: np.ndarray, R_MB: np.ndarray,
                     p_MB: np.ndarray) -> np.ndarray:
    """S_b: the joint's unit twist of M in F ([a; 0] or [0; a] at Mo in M) moved to Bo
    and expressed in B."""
    if kind == REVOLUTE:
        return np.concatenate([R_MB.T @ axis, -R_MB.T @ np.cross(p_MB, axis)])
    return np.concatenate([np.zeros(3), R_MB.T @ axis])


def kinematic_tree(plant: MultibodyPlant, context, velocity_indices: np.ndarray) -> KinematicTree:
    """The tree of the robot whose velocities are ``velocity_indices`` (the plant's), at
    ``context``'s parameters and its positions of the other joints.

    Args:
        plant: a finalized MultibodyPlant.
        context: its Context (inertias, frames, rotor parameters and the held joints).
        velocity_indices: the robot's velocities among the plant's, in the model's order.

    Returns:
        The KinematicTree.

    Raises:
        UnsupportedTreeError: a robot joint that is neither revolute nor prismatic, a body
            reached by more than one joint, or joints whose parents make a loop.
    """
    coordinate_of = {int(index): place for place, index in enumerate(velocity_indices)}
    inboard = {}
    for index in plant.GetJointIndices():  # a removed joint (a locked one, welded) is gone
        joint = plant.get_joint(index)
        child = int(joint.child_body().index())
        if child in inboard:
            raise UnsupportedTreeError(f"body {joint.child_body().name()!r} has two inboard joints")
        inboard[child] = joint

    def is_robot_joint(joint) -> bool:
        return joint.num_velocities() > 0 and joint.velocity_start() in coordinate_of

    def joints_to_world(body: int) -> list:
        """The inboard joints from ``body`` down to the world (or to a floating body, which
        has none)."""
        chain, seen = [], set()
        while body != 0 and body in inboard:
            if body in seen:
                raise UnsupportedTreeError(
                    f"body {plant.get_body(BodyIndex(body)).name()!r} is on a loop of "
                    "joints' parents")
            seen.add(body)
            chain.append(inboard[body])
            body = int(inboard[body].parent_body().index())
        return chain

    chains = {body: joints_to_world(body) for body in range(1, plant.num_bodies())}
    moving = [body for body, chain in chains.items() if any(map(is_robot_joint, chain))]
    order = sorted(moving, key=lambda body: (len(chains[body]), body))  # parents first
    row_of = {body: row for row, body in enumerate(order)}
    joints = np.zeros((len(order), 3), dtype=np.int64)
    frames = np.zeros((len(order), 33))
    inertias = np.zeros((len(order), 6, 6))
    for row, body in enumerate(order):
        joint = inboard[body]
        parent = int(joint.parent_body().index())
        if is_robot_joint(joint):
            kind = _KINDS.get(joint.type_name())
            if kind is None or joint.num_velocities() != 1:
                raise UnsupportedTreeError(
                    f"joint {joint.name()!r} is {joint.type_name()}; the tree kernels model "
                    "revolute and prismatic joints")
            R_PF, p_PF = _pose(joint.frame_on_parent().CalcPoseInBodyFrame(context))
            axis = (joint.revolute_axis() if kind == REVOLUTE
                    else joint.translation_axis())
            X_BM = joint.frame_on_child().CalcPoseInBodyFrame(context)
            R_MB, p_MB = _pose(X_BM.inverse())
            coordinate = coordinate_of[joint.velocity_start()]
        else:  # held in the Context: its pose now, for good
            kind, coordinate, axis = FIXED, -1, np.zeros(3)
            R_PF, p_PF = _pose(plant.CalcRelativeTransform(
                context, plant.get_body(BodyIndex(parent)).body_frame(),
                plant.get_body(BodyIndex(body)).body_frame()))
            R_MB, p_MB = np.eye(3), np.zeros(3)
        subspace = (np.zeros(6) if kind == FIXED
                    else _motion_subspace(kind, np.asarray(axis, dtype=float), R_MB, p_MB))
        joints[row] = (row_of.get(parent, -1), kind, coordinate)
        frames[row] = np.concatenate([R_PF.ravel(), p_PF, axis, R_MB.ravel(), p_MB, subspace])
        inertias[row] = plant.get_body(BodyIndex(body)).CalcSpatialInertiaInBodyFrame(
            context).CopyToFullMatrix6()
    reflected = np.zeros(len(velocity_indices))
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        start = actuator.joint().velocity_start()
        if start in coordinate_of:
            reflected[coordinate_of[start]] += actuator.calc_reflected_inertia(context)
    for array in (joints, frames, inertias, reflected):
        array.setflags(write=False)
    return KinematicTree(joints, frames, inertias, reflected)
