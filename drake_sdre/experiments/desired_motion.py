"""A scenario's desired motion on the controller's model: the joint targets of a
regulation (given, by inverse kinematics, or the default motion) or a tracking trajectory
(the 3-DoF arm's line, or any arm's Cartesian path solved by inverse kinematics).
"""

from __future__ import annotations

import numpy as np

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trajectory import (
    JointTrajectory,
    cartesian_line,
    path_trajectory,
    position_manipulability,
)
from drake_sdre.model.cartesian_path import (
    CartesianPath,
    PathKind,
    circle_path,
    line_path,
    waypoint_path,
)
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.inverse_kinematics import solve_position
from drake_sdre.model.kinematics import SphericalArmGeometry

__all__ = [
    "DEFAULT_MOTION_STEP",
    "PATH_LIMIT_MARGIN",
    "PATH_RANDOM_POSES",
    "PATH_TRIAL_KNOTS",
]


DEFAULT_MOTION_STEP = {"revolute": 0.3, "prismatic": 0.03}
# How far inside its limits (rad or m) a path's first pose is sought; how many poses
# drawn at random are tried besides the default motion's and the mid-range one; the knots
# of the coarse solve that compares them.
PATH_LIMIT_MARGIN = 0.1
PATH_RANDOM_POSES = 8
PATH_TRIAL_KNOTS = 30


def _default_motion(model: ManipulatorModel) -> tuple[np.ndarray, np.ndarray]:
    """The default pose and that pose moved by DEFAULT_MOTION_STEP, both clipped into the
    joint limits (a default pose of zeros can lie outside them: the Panda's joint 4)."""
    lower, upper = model.position_limits()
    start = np.clip(model.default_positions(), lower, upper)
    steps = []
    for name, kind in zip(model.joint_names(), model.joint_kinds(), strict=True):
        if kind not in DEFAULT_MOTION_STEP:
            raise ScenarioError(f"joint {name!r} is {kind}: give motion.initial_position and "
                                "motion.target_position")
        steps.append(DEFAULT_MOTION_STEP[kind])
    return start, np.clip(start + np.asarray(steps), lower, upper)


def _check_within_limits(model: ManipulatorModel, key: str, q: np.ndarray) -> None:
    lower, upper = model.position_limits()
    for name, value, low, high in zip(model.joint_names(), q, lower, upper, strict=True):
        if not low - 1e-12 <= value <= high + 1e-12:
            raise ScenarioError(f"motion.{key}: joint {name!r} at {value:.6g} is outside its "
                                f"limits [{low:.6g}, {high:.6g}]")


def _joint_targets(scenario: Scenario, model: ManipulatorModel) -> tuple[np.ndarray, np.ndarray]:
    """(q(0), q_target): joint space as given; Cartesian by the arm's closed form or, with
    ``model.end_effector``, by Drake's InverseKinematics; else the default motion."""
    motion, size = scenario.motion, model.num_coordinates
    if motion.initial_position or motion.target_position:
        pairs = (("initial_position", motion.initial_position),
                 ("target_position", motion.target_position))
        joints = []
        for key, value in pairs:
            if len(value) != size:
                raise ScenarioError(f"motion.{key} must have {size} entries, got {len(value)}")
            joints.append(np.asarray(value, dtype=float))
    elif motion.start or motion.target:
        joints = _cartesian_targets(scenario, model)
    else:
        joints = list(_default_motion(model))
    for key, q in zip(("initial_position", "target_position"), joints, strict=True):
        _check_within_limits(model, key, q)
    return joints[0], joints[1]


def _cartesian_targets(scenario: Scenario, model: ManipulatorModel) -> list[np.ndarray]:
    motion = scenario.motion
    if len(motion.start) != 3 or len(motion.target) != 3:
        raise ScenarioError("motion.start and motion.target are points (x, y, z) in metres")
    if scenario.model.end_effector is not None:
        try:
            start = solve_position(model, motion.start, model.default_positions())
            return [start, solve_position(model, motion.target, start)]
        except ValueError as error:
            raise ScenarioError(f"inverse kinematics: {error}") from None
    if model.num_coordinates != 3:
        raise ScenarioError("Cartesian start and target need model.end_effector (a body name) "
                            "on any arm but the 3-DoF one; or give initial_position and "
                            "target_position")
    geometry = SphericalArmGeometry()
    try:
        return [geometry.inverse(motion.start, motion.elbow),
                geometry.inverse(motion.target, motion.elbow)]
    except ValueError as error:
        raise ScenarioError(f"inverse kinematics: {error}") from None


def _desired_motion(scenario: Scenario, model: ManipulatorModel, grid: np.ndarray):
    """(x(0), the desired-state keyword of the diagram builders, the trajectory or None,
    S_d on the grid or None)."""
    size = model.num_coordinates
    motion = scenario.motion
    if motion.trajectory_duration > 0:
        trajectory = _tracking_trajectory(scenario, model, grid)
        return (np.concatenate([trajectory.position[:, 0], np.zeros(size)]),
                {"desired_trajectory": trajectory.state_trajectory()}, trajectory,
                trajectory.desired_torque(model))
    initial, target = _joint_targets(scenario, model)
    return (np.concatenate([initial, np.zeros(size)]),
            {"desired_state": np.concatenate([target, np.zeros(size)])}, None, None)


def _tracking_trajectory(scenario: Scenario, model: ManipulatorModel,
                         times: np.ndarray) -> JointTrajectory:
    """The desired joint trajectory of a tracking scenario on ``times``: the 3-DoF arm's
    line by its closed form, or any arm's ``motion.path`` by inverse kinematics."""
    motion = scenario.motion
    if not motion.path:
        if model.num_coordinates != 3 or len(motion.start) != 3 or len(motion.target) != 3:
            raise ScenarioError("a Cartesian trajectory needs the 3-DoF arm, start and "
                                "target, or motion.path (line, circle, waypoints) on any arm")
        try:
            return cartesian_line(model, motion.start, motion.target,
                                  motion.trajectory_duration, times, motion.elbow)
        except ValueError as error:
            raise ScenarioError(f"trajectory: {error}") from None
    failures, scores = [], []
    coarse = np.linspace(0.0, motion.trajectory_duration, PATH_TRIAL_KNOTS + 1)
    poses = _path_poses(scenario, model)
    for near in poses:
        start = motion.start or model.end_effector_position(near)
        try:
            trial = path_trajectory(model, _cartesian_path(motion, start), coarse, near,
                                    motion.trajectory_duration / PATH_TRIAL_KNOTS)
        except ValueError as error:
            failures.append(str(error))
            scores.append(np.inf)
            continue
        scores.append(np.abs(trial.acceleration).max()
                      / max(position_manipulability(model, trial.position), 1e-12))
    if not np.isfinite(min(scores)):
        raise ScenarioError(f"trajectory: {failures[0]}" + (
            "" if motion.initial_position or motion.start else
            "; from no pose tried; give motion.initial_position, a pose of the arm the path "
            "may start near"))
    near = poses[int(np.argmin(scores))]
    start = motion.start or model.end_effector_position(near)
    try:
        return path_trajectory(model, _cartesian_path(motion, start), times, near,
                               motion.path_knot_step)
    except ValueError as error:
        raise ScenarioError(f"trajectory: {error}") from None


def _path_poses(scenario: Scenario, model: ManipulatorModel) -> list[np.ndarray]:
    """The poses a path's first IK knot may be sought near: ``motion.initial_position``
    where given; else the default motion's target (or, under ``motion.start``, the default
    pose), the middle of the joint ranges narrower than a turn, and PATH_RANDOM_POSES poses
    drawn uniformly from the middle half of each range (a fixed seed), each kept
    PATH_LIMIT_MARGIN inside the limits. ``_tracking_trajectory`` scores each by its path,
    solved coarsely: the peak joint acceleration per unit of the end effector's
    manipulability, and keeps the best (docs/method.md §16): the default motion's target
    lies near a singular pose on the Kinova and the SO-100 (171 and 1628 rad/s^2 at its
    peak)."""
    motion = scenario.motion
    lower, upper = model.position_limits()
    margin = np.minimum(PATH_LIMIT_MARGIN, 0.25 * (upper - lower))
    if motion.initial_position:
        return [np.asarray(motion.initial_position, dtype=float)]
    pose = model.default_positions() if motion.start else _default_motion(model)[1]
    middle = np.where(upper - lower < 2 * np.pi, 0.5 * (lower + upper), pose)
    low, high = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    draws = np.random.default_rng(0).uniform(0.25, 0.75, size=(PATH_RANDOM_POSES, lower.size))
    candidates = [pose, middle, *(low + draws * (high - low))]
    return [np.clip(candidate, lower + margin, upper - margin) for candidate in candidates]


def _cartesian_path(motion, start) -> CartesianPath:
    """The CartesianPath of ``motion.path`` from ``start``."""
    duration = motion.trajectory_duration
    if motion.path == PathKind.LINE:
        return line_path(start, motion.target, duration)
    if motion.path == PathKind.CIRCLE:
        return circle_path(start, motion.circle_radius, motion.circle_normal, duration)
    return waypoint_path([list(start), *motion.waypoints], duration)
