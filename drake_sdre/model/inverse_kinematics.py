"""Joint positions that put a robot's end effector at a point, for any arm, through
Drake's InverseKinematics (docs/method.md §10; the 3-DoF arm keeps its closed form in
``drake_sdre.model.kinematics``).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from drake_sdre.core import _validation
from drake_sdre.model.dynamics import ManipulatorModel

__all__ = [
    "POSITION_TOLERANCE",
    "solve_position",
]

POSITION_TOLERANCE = 1e-6  # m: how close the end effector must come to the point


def solve_position(model: ManipulatorModel, position, near) -> np.ndarray:
    """The joint positions within the joint limits that put the model's end effector at
    ``position``, the closest to ``near`` (a quadratic cost; it picks the branch).

    Args:
        model: the robot (its end effector frame and joint limits).
        position: the point (x, y, z) in the world (m).
        near: q the solution should stay close to (N), also the solver's initial guess.

    Returns:
        q (N).

    Raises:
        ValueError: the point cannot be reached within the joint limits.
    """
    point = _validation.as_vector("position", position, 3)
    guess = _validation.as_vector("near", near, model.num_coordinates)
    plant = model.plant
    if plant.num_positions() != model.num_coordinates:
        raise ValueError("Cartesian targets need a model that is the robot alone "
                         "(give initial_position and target_position)")
    ik = InverseKinematics(plant, with_joint_limits=True)
    ik.AddPositionConstraint(model.end_effector_frame, np.zeros(3), plant.world_frame(),
                             point - POSITION_TOLERANCE, point + POSITION_TOLERANCE)
    program = ik.get_mutable_prog()
    program.AddQuadraticErrorCost(np.eye(guess.size), guess, ik.q())
    lower, upper = model.position_limits()
    program.SetInitialGuess(ik.q(), np.clip(guess, lower, upper))
    result = Solve(program)
    q = result.GetSolution(ik.q())
    reached = model.end_effector_position(q)
    if not result.is_success() or np.linalg.norm(reached - point) > 10 * POSITION_TOLERANCE:
        raise ValueError(f"the end effector {model.end_effector_frame.body().name()!r} cannot "
                         f"reach {point.tolist()} m within the joint limits (closest found: "
                         f"{np.round(reached, 4).tolist()} m)")
    return np.clip(q, lower, upper)
