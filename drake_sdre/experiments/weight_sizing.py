"""The weights a scenario leaves empty, sized to the controller's model: the source's
defaults, or Q, R0 and F from the arm under ``controller.bandwidth`` (docs/method.md §16).
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from drake_sdre.control.arm_weights import (
    BANDWIDTH_SHARE,
    ArmWeights,
    arm_weights,
    effort_bandwidth,
    mass_along_path,
    speed_bound,
)
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trajectory import JointTrajectory
from drake_sdre.model.dynamics import ManipulatorModel

__all__ = [
    "POSITION_WEIGHT",
    "SIZING_POSES",
    "VELOCITY_WEIGHT",
    "sized_to_model",
]


# Where a scenario gives no weights and no bandwidth, Q = diag(10 1_N, 20 1_N) and
# R0 = I_N (the source's regulation weights for N joints); where it gives no motion, the
# model's default pose to that pose moved by these steps (rad for a revolute joint, m for a
# prismatic one).
POSITION_WEIGHT, VELOCITY_WEIGHT = 10.0, 20.0


# The poses of a regulation's straight joint-space path at which M is averaged.
SIZING_POSES = 9

_LOGGER = logging.getLogger(__name__)


def sized_to_model(scenario: Scenario, model: ManipulatorModel, path: np.ndarray,
                   step: np.ndarray) -> Scenario:
    """``scenario`` with the weights it leaves empty sized to the model.

    Under ``controller.bandwidth`` > 0, Q, R0 and F follow from the arm's mass matrix along
    ``path``, its damping, its effort limits and the controller's period (docs/method.md
    §16, ``drake_sdre.control.arm_weights``); else Q = diag(10 1_N, 20 1_N), R0 = I_N where unset.

    Args:
        scenario: the settings.
        model: the controller's model.
        path: the motion's poses (P x N), where M is averaged.
        step: the initial error q(0) - q_d(0) (N,), whose first command the effort limits
            bound.

    Raises:
        ScenarioError: a bandwidth with Q, R0 or F given, or a bad bandwidth.
    """
    return _sized(scenario, model, path, step)[0]


def _sized(scenario: Scenario, model: ManipulatorModel, path: np.ndarray,
           step: np.ndarray) -> tuple[Scenario, ArmWeights | None]:
    controller, size = scenario.controller, model.num_coordinates
    if controller.bandwidth == 0:
        changes = {}
        if not controller.Q:
            changes["Q"] = np.diag(np.concatenate([np.full(size, POSITION_WEIGHT),
                                                   np.full(size, VELOCITY_WEIGHT)])).tolist()
        if not controller.R0:
            changes["R0"] = np.eye(size).tolist()
        if not changes:
            return scenario, None
        return dataclasses.replace(scenario, controller=dataclasses.replace(
            controller, **changes)), None
    given = [key for key in ("Q", "R0", "F") if getattr(controller, key)]
    if given:
        raise ScenarioError(f"controller.bandwidth sizes Q, R0 and F to the arm; it excludes "
                            f"{', '.join(given)} (give controller.bandwidth: 0 to set them)")
    weights = _arm_weights(scenario, model, path, step)
    if weights.limited_by is not None:
        _LOGGER.info("controller.bandwidth %.3g Hz lowered to %.3g Hz by the %s bound",
                     controller.bandwidth, weights.omega / (2 * math.pi), weights.limited_by)
    sized = dataclasses.replace(controller, Q=weights.Q.tolist(), R0=weights.R0.tolist(),
                                F=weights.F.tolist())
    return dataclasses.replace(scenario, controller=sized), weights


def _arm_weights(scenario: Scenario, model: ManipulatorModel, path: np.ndarray,
                 step: np.ndarray) -> ArmWeights:
    controller = scenario.controller
    period = controller.sample_period or scenario.model.plant_time_step
    mean_mass = mass_along_path(model.mass_matrix, path)
    gravity = np.max(np.abs([model.gravity(q) for q in path]), axis=0)
    try:
        speed = BANDWIDTH_SHARE * speed_bound(period, controller.derivative_time_constant)
        effort = effort_bandwidth(mean_mass, model.damping(), np.asarray(step, dtype=float),
                                  model.effort_limits() - gravity, controller.damping_ratio)
        r0 = 1.1 if controller.r0 is None else controller.r0
        return arm_weights(mean_mass, model.damping(), controller.bandwidth,
                           controller.damping_ratio, r0, max_omega=speed, effort_omega=effort)
    except ValueError as error:
        raise ScenarioError(f"controller.bandwidth: {error}") from None


def _sizing_path(initial: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The straight joint-space path of a regulation, SIZING_POSES poses (P x N)."""
    return initial + np.linspace(0.0, 1.0, SIZING_POSES)[:, None] * (target - initial)


def _motion_sizing(model: ManipulatorModel, initial_state: np.ndarray, desired: dict,
                   trajectory: JointTrajectory | None) -> tuple[np.ndarray, np.ndarray]:
    """(the poses where the weights average M, the initial error) of a motion: a
    trajectory's points every 50 grid steps and no error, or a regulation's straight path
    and its step."""
    size = model.num_coordinates
    if trajectory is not None:
        return trajectory.position[:, ::50].T, np.zeros(size)
    initial, target = initial_state[:size], desired["desired_state"][:size]
    return _sizing_path(initial, target), initial - target
