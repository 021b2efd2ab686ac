"""Desired joint trajectories for tracking (docs/method.md §10 "tracking", [E25]).

The Cartesian line p(t) = A + s(t) (B - A) uses the quintic time scaling
s = 10 u^3 - 15 u^4 + 6 u^5, u = t / T, which starts and ends at rest (s' = s'' = 0 at
both ends); after T the target is held. Joint positions come from the arm's closed-form
inverse kinematics on the grid; velocities and accelerations from the model's Jacobian,
q' = J^-1 p' and q'' = J^-1 (p'' - J' q'), so the three are consistent by construction.

On any arm (``path_trajectory``) a CartesianPath is solved by Drake's InverseKinematics
at knots ``knot_step`` apart, each within the joint limits and the closest to the knot
before (the first the closest to a given pose), and q_d is the cubic spline through the
knots with continuous second derivative, at rest at both ends; q'_d and q''_d are its
derivatives, consistent with q_d by construction.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.trajectories import PiecewisePolynomial

from drake_sdre.model.cartesian_path import CartesianPath
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.inverse_kinematics import solve_position
from drake_sdre.model.kinematics import Elbow, SphericalArmGeometry

__all__ = [
    "IK_JUMP_LIMIT",
    "JointTrajectory",
    "cartesian_line",
    "path_trajectory",
    "position_manipulability",
    "quintic_time_scaling",
]

# The largest joint step (rad or m) between two IK knots before the path counts as
# jumping branches.
IK_JUMP_LIMIT = 0.2


def quintic_time_scaling(times, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns s(t), s'(t), s''(t) of the rest-to-rest quintic over [0, duration].

    Args:
        times: the times (s); beyond ``duration`` s = 1, before 0 s = 0.
        duration: T > 0.
    """
    if not duration > 0:
        raise ValueError(f"duration must be > 0, got {duration}")
    u = np.clip(np.asarray(times, dtype=float) / duration, 0.0, 1.0)
    inside = (np.asarray(times) > 0) & (np.asarray(times) < duration)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    s_dot = np.where(inside, (30 * u**2 - 60 * u**3 + 30 * u**4) / duration, 0.0)
    s_ddot = np.where(inside, (60 * u - 180 * u**2 + 120 * u**3) / duration**2, 0.0)
    return s, s_dot, s_ddot


@dataclasses.dataclass(frozen=True)
class JointTrajectory:
    """q_d, q'_d, q''_d on a time grid (N x K each)."""

    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def state_trajectory(self) -> PiecewisePolynomial:
        """[q_d; q'_d] as a cubic Hermite spline whose derivative is [q'_d; q''_d]."""
        return PiecewisePolynomial.CubicHermite(
            self.times, np.vstack([self.position, self.velocity]),
            np.vstack([self.velocity, self.acceleration]))

    def desired_torque(self, model: ManipulatorModel) -> np.ndarray:
        """S_d = M(q_d) q''_d + C(q_d, q'_d) q'_d + D_f q'_d [E25], N x K (the model's)."""
        damping = model.damping()
        columns = [model.mass_matrix(q) @ a + model.bias(q, v) + damping @ v
                   for q, v, a in zip(self.position.T, self.velocity.T, self.acceleration.T,
                                      strict=True)]
        return np.array(columns).T


def cartesian_line(model: ManipulatorModel, start, end, duration: float, times,
                   elbow: Elbow | str = Elbow.UP,
                   geometry: SphericalArmGeometry | None = None) -> JointTrajectory:
    """Joint trajectory moving the arm's end effector along a straight line.

    Args:
        model: the arm's model (for the Jacobian; its end effector is the line's point).
        start: A (m).
        end: B (m).
        duration: T (s); the target is held after it.
        times: the grid (s).
        elbow: the IK branch, kept along the whole line.
        geometry: the arm's link lengths (default: the source's).

    Returns:
        The JointTrajectory.

    Raises:
        ValueError: a point of the line out of reach, or a singular Jacobian on it.
    """
    geometry = geometry or SphericalArmGeometry()
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    times = np.asarray(times, dtype=float)
    s, s_dot, s_ddot = quintic_time_scaling(times, duration)
    plant, context = model.plant, model.context
    frame, world = model.end_effector_frame, plant.world_frame()
    positions, velocities, accelerations = [], [], []
    for index in range(times.size):
        point = start + s[index] * (end - start)
        q = geometry.inverse(point, elbow)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, np.zeros(q.size))
        jacobian = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world)
        if abs(np.linalg.det(jacobian)) < 1e-9:
            raise ValueError(f"the line passes a singular pose at t = {times[index]:.4f} s")
        v = np.linalg.solve(jacobian, s_dot[index] * (end - start))
        plant.SetVelocities(context, v)
        bias = plant.CalcBiasTranslationalAcceleration(
            context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world).ravel()
        a = np.linalg.solve(jacobian, s_ddot[index] * (end - start) - bias)
        positions.append(q)
        velocities.append(v)
        accelerations.append(a)
    return JointTrajectory(times.copy(), np.array(positions).T, np.array(velocities).T,
                           np.array(accelerations).T)


def path_trajectory(model: ManipulatorModel, path: CartesianPath, times, near,
                    knot_step: float = 0.01) -> JointTrajectory:
    """Joint trajectory moving any arm's end effector along ``path``.

    Args:
        model: the arm's model (its end effector and joint limits).
        path: the CartesianPath.
        times: the grid (s).
        near: the pose the first knot's solution is closest to (N).
        knot_step: the time between IK knots (s), > 0; rounded to fit the path's duration.

    Returns:
        The JointTrajectory on ``times``; after the path's duration its last pose, at rest.

    Raises:
        ValueError: a knot out of reach within the joint limits, or two knots more than
            IK_JUMP_LIMIT apart in a joint (the solution changed branch).
    """
    if not (np.isfinite(knot_step) and knot_step > 0):
        raise ValueError(f"knot_step must be > 0 s, got {knot_step}")
    times = np.asarray(times, dtype=float)
    count = max(2, round(path.duration / knot_step))
    knots = np.linspace(0.0, path.duration, count + 1)
    points = path.positions(knots)
    solutions = []
    previous = np.asarray(near, dtype=float)
    for knot, point in zip(knots, points, strict=True):
        try:
            q = solve_position(model, point, previous)
        except ValueError as error:
            raise ValueError(f"at t = {knot:.4f} s: {error}") from None
        if solutions and np.max(np.abs(q - previous)) > IK_JUMP_LIMIT:
            joint = model.joint_names()[int(np.argmax(np.abs(q - previous)))]
            raise ValueError(f"the inverse kinematics jumps at t = {knot:.4f} s (joint "
                             f"{joint!r} moves {np.max(np.abs(q - previous)):.3g} between "
                             "knots): the path passes near a singular pose or a joint limit")
        solutions.append(q)
        previous = q
    size = model.num_coordinates
    spline = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        knots, np.array(solutions).T, np.zeros((size, 1)), np.zeros((size, 1)))
    held = np.minimum(times, path.duration).tolist()
    moving = times < path.duration  # at rest once the path is run
    position = spline.vector_values(held)
    velocity = spline.derivative(1).vector_values(held) * moving
    acceleration = spline.derivative(2).vector_values(held) * moving
    return JointTrajectory(times.copy(), position, velocity, acceleration)


def position_manipulability(model: ManipulatorModel, positions: np.ndarray) -> float:
    """The smallest singular value of the end effector's translational Jacobian (m/rad)
    over the columns of ``positions`` (N x K): 0 at a singular pose."""
    plant, context = model.plant, model.context
    frame, world = model.end_effector_frame, plant.world_frame()
    smallest = np.inf
    for q in np.asarray(positions, dtype=float).T:
        plant.SetPositions(context, q)
        jacobian = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world)
        smallest = min(smallest, float(np.linalg.svd(jacobian, compute_uv=False)[-1]))
    return smallest
