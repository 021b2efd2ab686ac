"""From a Scenario to a built diagram, a TrialRunner and a learning rule, and back to files."""

from __future__ import annotations

import copy
import dataclasses
import functools
import logging
import math
import os
from collections.abc import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.trajectories import PiecewisePolynomial

from drake_sdre.control.arm_weights import (
    BANDWIDTH_SHARE,
    ArmWeights,
    arm_weights,
    effort_bandwidth,
    mass_along_path,
    speed_bound,
)
from drake_sdre.control.scaling_law import RLaw
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.closed_loop_linearization import ModelLoopLinearizer
from drake_sdre.experiments.diagram import (
    ControlDiagram,
    ControlledPlant,
    RobotPlant,
    build_control_diagram,
    build_controlled_plant,
    build_robot_plant,
)
from drake_sdre.experiments.settings import (
    ControllerKind,
    LearningKind,
    LiftedLinearization,
    Scenario,
    tunable_settings,
)
from drake_sdre.experiments.trajectory import (
    JointTrajectory,
    cartesian_line,
    path_trajectory,
    position_manipulability,
)
from drake_sdre.experiments.trials import KeptLogs, TrialHistory, TrialRunner, TrialSink
from drake_sdre.learning.lifted_model import LiftedTrial, end_refinement
from drake_sdre.learning.rules import (
    LearningRule,
    NewtonRule,
    NoLearning,
    NormOptimalRule,
    PDTypeRule,
    RegulationRule,
    TrackingRule,
    check_newton_step,
    check_norm_optimal_weights,
)
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.learning.trial_linearization import FrozenGainLinearizer
from drake_sdre.model.cartesian_path import (
    CartesianPath,
    PathKind,
    circle_path,
    line_path,
    waypoint_path,
)
from drake_sdre.model.dynamics import (
    ManipulatorModel,
    ModelError,
    literal_spherical_arm_inertias,
    parse_model_file,
    vp_pendulum_inertia,
)
from drake_sdre.model.inverse_kinematics import solve_position
from drake_sdre.model.kinematics import SphericalArmGeometry
from drake_sdre.model.sample_timing import SampleTiming
from drake_sdre.systems import (
    InverseDynamicsBaseline,
    PDController,
    PDParameters,
    SDDREController,
    SDDREParameters,
)

__all__ = [
    "Experiment",
    "WireExperiment",
    "build_experiment",
    "build_simulated_robot",
    "build_wire_experiment",
    "check_scenario",
    "learning_rule",
    "results_bytes",
    "sddre_parameters",
    "sized_to_model",
]


# Where a scenario gives no weights and no bandwidth, Q = diag(10 1_N, 20 1_N) and
# R0 = I_N (the source's regulation weights for N joints); where it gives no motion, the
# model's default pose to that pose moved by these steps (rad for a revolute joint, m for a
# prismatic one).
POSITION_WEIGHT, VELOCITY_WEIGHT = 10.0, 20.0
DEFAULT_MOTION_STEP = {"revolute": 0.3, "prismatic": 0.03}
# How far inside its limits (rad or m) a path's first pose is sought; how many poses
# drawn at random are tried besides the default motion's and the mid-range one; the knots
# of the coarse solve that compares them.
PATH_LIMIT_MARGIN = 0.1
PATH_RANDOM_POSES = 8
PATH_TRIAL_KNOTS = 30
# The poses of a regulation's straight joint-space path at which M is averaged.
SIZING_POSES = 9

_LOGGER = logging.getLogger(__name__)
_INVERSE_DYNAMICS_NEEDS_BANDWIDTH = ("controller inverse_dynamics takes its gains from "
                                     "controller.bandwidth (> 0)")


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


def _grid(scenario: Scenario, size: int) -> np.ndarray:
    steps = scenario.t_final / scenario.grid_step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ScenarioError(f"grid_step {scenario.grid_step} does not divide t_final "
                            f"{scenario.t_final}")
    points = (scenario.bench.samples + 1 if scenario.bench.irregular_sampling
              else round(steps) + 1)
    _check_memory(scenario, size, points)
    return np.linspace(0.0, scenario.t_final, round(steps) + 1)


def results_bytes(trials: int, size: int, points: int,
                  kept: KeptLogs = KeptLogs.ALL) -> int:
    """An upper bound on what a run writes for ``trials`` trials of ``size`` joints on
    ``points`` grid points: the trial store's files, kept until the results are written
    (``drake_sdre.results.trial_store``: every trial's signals, its table and the next one,
    float64, uncompressed), history.npz uncompressed (each logged trial's signals and
    table) and 16 MB for the plots, the summary and the animation."""
    per_trial = 8 * points * (7 + 9 * size + 2 * size * size)
    logged = {KeptLogs.ALL: trials, KeptLogs.FIRST_LAST: min(trials, 2),
              KeptLogs.NONE: 0}[KeptLogs(kept)]
    stored = trials * (per_trial + 8 * points * size)
    return stored + logged * per_trial + 16_000_000


def history_bytes(trials: int, size: int, points: int) -> int:
    """The bytes a TrialHistory of ``trials`` trials holds: per trial its table and the
    logs resampled on ``points`` grid points (state, desired state, torque, the two gain
    matrices, r, V, the rates, the sensed state and the actuator command)."""
    rows = size + 2 * size + 2 * size + size + 2 * size * size + 4 + 2 * size + size
    return 8 * rows * points * trials


def _check_memory(scenario: Scenario, size: int, points: int) -> None:
    """Refuses settings whose trial history cannot fit in half the machine's memory."""
    needed = history_bytes(scenario.trials, size, points)
    available = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if needed > available / 2:
        raise ScenarioError(
            f"the trials' logs would need {needed / 2**30:.3g} GiB ({scenario.trials} trials "
            f"x {points} grid points), more than half of this machine's "
            f"{available / 2**30:.3g} GiB; raise grid_step, shorten t_final or run fewer "
            "trials")


def _matrix(group, key: str, size: int) -> np.ndarray:
    value = np.asarray(getattr(group, key), dtype=float)
    if value.shape != (size, size):
        raise ScenarioError(f"{key} must be {size}x{size} (or its diagonal), got {value.shape}")
    return value


def sddre_parameters(scenario: Scenario, size: int) -> SDDREParameters:
    """The controller's tunables from the scenario (checked)."""
    settings = scenario.controller
    try:
        return SDDREParameters(
            Q=_matrix(settings, "Q", 2 * size),
            F=settings.resolved_final_weight(), R0=_matrix(settings, "R0", size),
            r0=settings.resolved_r0(), rho1=settings.rho1,
            rho2_bar=settings.resolved_rho2_bar(), t_final=scenario.t_final,
            gain_mode=settings.gain_mode, riccati_weight=settings.riccati_weight,
            r_law=scenario.r_law.options(),
            derivative_time_constant=settings.derivative_time_constant,
            riccati_form=settings.riccati_form)
    except ValueError as error:
        raise ScenarioError(str(error)) from None


MODEL_BASED_RULES = (LearningKind.NORM_OPTIMAL, LearningKind.NEWTON)


@dataclasses.dataclass
class ModelLoop:
    """What the model-based rules linearise (docs/method.md §15).

    Attributes:
        linearizer: the model loop's ModelLoopLinearizer, or the FrozenGainLinearizer.
        grid: the table's grid (K,): times, or sample numbers under a SampleTiming.
        spacing: the grid's step in time (s): grid_step, or the nominal sample period.
        hold: the table is held between columns (indexed by sample).
        tracking: the trials track a trajectory.
    """

    linearizer: ModelLoopLinearizer | FrozenGainLinearizer
    grid: np.ndarray
    spacing: float
    hold: bool
    tracking: bool

    def nodes(self, node_step: float) -> np.ndarray:
        """The nodes' indices: every round(node_step / spacing) grid points and the last,
        the first and the last interval halved and halved again down to one grid step:
        the loop changes fastest at the trial's ends (the filter's start; the gains as the
        time to go vanishes), docs/method.md §15."""
        last = self.grid.size - 1
        stride = max(1, round(node_step / self.spacing))
        nodes = set(range(0, last, stride)) | {last}
        first_span, last_span = min(stride, last), last - max(nodes - {last})
        nodes |= set(_halvings(first_span)) | {last - step for step in _halvings(last_span)}
        return np.array(sorted(nodes))

    def linearize(self, table: np.ndarray, nodes: np.ndarray, trial: TrialData | None = None,
                  *, node_step: float) -> LiftedTrial:
        """The loop linearised along the trial of ``table`` (``trial``, the one it ran) at
        ``nodes`` and at the points ``end_refinement`` grades towards t_f (docs/method.md
        §15): the model loop's or, with a FrozenGainLinearizer, the measured trial's."""
        times = self.linearizer.table_times
        points = np.setdiff1d(end_refinement(times[-1], self.spacing, node_step), times[nodes])
        if isinstance(self.linearizer, FrozenGainLinearizer):
            return self.linearizer(table, nodes, points, trial)
        return self.linearizer(table, nodes, points)


def _halvings(span: int) -> list[int]:
    """span // 2, span // 4, ... down to 1 (grid steps)."""
    steps = []
    while (span := span // 2) >= 1:
        steps.append(span)
    return steps


def _model_based_rule(scenario: Scenario, model_loop: ModelLoop | None,
                      weights: ArmWeights | None = None) -> LearningRule | None:
    """A model-based rule (checked); None where only its settings are checked."""
    settings = scenario.learning
    if not (math.isfinite(settings.lifted_node_step) and settings.lifted_node_step > 0):
        raise ValueError(f"lifted_node_step must be > 0, got {settings.lifted_node_step}")
    if settings.rule is LearningKind.NEWTON:
        check_newton_step(settings.newton_step)
        if scenario.motion.trajectory_duration > 0:
            raise ScenarioError("learning 'newton' is for regulation (it moves the table's "
                                "constant part against the final error); track with "
                                "'norm_optimal' or 'tracking'")
    else:
        check_norm_optimal_weights(settings.norm_position_weight,
                                   settings.norm_velocity_weight, settings.norm_input_weight)
    if model_loop is None:
        return None
    nodes = model_loop.nodes(settings.lifted_node_step)
    linearize = functools.partial(model_loop.linearize, node_step=settings.lifted_node_step)
    if settings.rule is LearningKind.NEWTON:
        return NewtonRule(linearize, nodes, settings.newton_step)
    return NormOptimalRule(linearize, model_loop.grid, nodes,
                           hold=model_loop.hold, tracking=model_loop.tracking,
                           position_weight=settings.norm_position_weight,
                           velocity_weight=settings.norm_velocity_weight,
                           input_weight=settings.norm_input_weight,
                           input_scale=(1.0 if weights is None else
                                        1.0 / np.diag(weights.position_gain) ** 2))


def learning_rule(scenario: Scenario, desired_torque: np.ndarray | None = None,
                  size: int = 3, model_loop: ModelLoop | None = None,
                  weights: ArmWeights | None = None) -> LearningRule | None:
    """The scenario's learning rule (checked).

    Args:
        scenario: the settings.
        desired_torque: S_d on the grid (N x K), for the tracking rule.
        size: N.
        model_loop: the model loop, for the model-based rules (without it their settings
            are checked and None is returned).
        weights: the weights sized to the arm, or None: with them norm_input_weight is
            relative, R_i = norm_input_weight / (omega^2 N_ii)^2 (docs/method.md §16).
    """
    settings = scenario.learning
    try:
        if settings.rule in MODEL_BASED_RULES:
            return _model_based_rule(scenario, model_loop, weights)
        if settings.rule is LearningKind.REGULATION:
            return RegulationRule(settings.beta_R, settings.alpha_L,
                                  settings.position_only_correction)
        if settings.rule is LearningKind.NONE:
            return NoLearning()
        if settings.rule is LearningKind.PD_TYPE:
            # A table indexed by sample has the mean interval for its step.
            step = (scenario.bench.mean_interval if scenario.bench.irregular_sampling
                    else scenario.grid_step)
            return PDTypeRule(_matrix(settings, "ilc_gain_P", size),
                              _matrix(settings, "ilc_gain_D", size),
                              grid_step=step,
                              lookahead=settings.lookahead_samples,
                              cutoff_hz=settings.q_filter_cutoff)
        if desired_torque is None:
            raise ScenarioError("learning 'tracking' needs a trajectory "
                                "(trajectory_duration > 0)")
        return TrackingRule(settings.beta_T, desired_torque)
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _inertia_overrides(scenario: Scenario):
    model = scenario.model
    if model.literal_inertias and model.pendulum_com_distance is not None:
        raise ScenarioError("model.literal_inertias (the arm) and model.pendulum_com_distance "
                            "exclude each other")
    if model.literal_inertias:
        return literal_spherical_arm_inertias()
    if model.pendulum_com_distance is not None:
        try:
            return vp_pendulum_inertia(model.pendulum_com_distance,
                                       upright=_pendulum_is_upright(model.source()))
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    return None


def _pendulum_is_upright(source) -> bool:
    """Whether the model file's ``pendulum`` body has its CoM above the pivot (the inverted VP
    pendulum), so that a changed r_c keeps the CoM on its side."""
    plant = MultibodyPlant(time_step=0.0)
    try:
        parse_model_file(source, plant)
    except ModelError as error:
        raise ScenarioError(str(error)) from None
    plant.Finalize()
    if not plant.HasBodyNamed("pendulum"):
        raise ScenarioError("model.pendulum_com_distance needs a body named 'pendulum'")
    return bool(plant.GetBodyByName("pendulum").default_com()[2] > 0)


def _pd_parameters(scenario: Scenario, size: int) -> PDParameters:
    try:
        return PDParameters(_matrix(scenario.controller, "Kp", size),
                            _matrix(scenario.controller, "Kd", size))
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _controller(scenario: Scenario, model: ManipulatorModel,
                weights: ArmWeights | None = None,
                trajectory: JointTrajectory | None = None):
    """The scenario's feedback controller: the SDDRE, the PD, or Drake's inverse dynamics
    controller at the sized weights' omega (kp = omega^2, kd = 2 zeta omega; with the
    trajectory's q''_d where there is one)."""
    size = model.num_coordinates
    sample_period = scenario.controller.sample_period or scenario.model.plant_time_step
    if scenario.controller.kind is ControllerKind.INVERSE_DYNAMICS:
        if weights is None:
            raise ScenarioError(_INVERSE_DYNAMICS_NEEDS_BANDWIDTH)
        acceleration = (None if trajectory is None else PiecewisePolynomial.FirstOrderHold(
            trajectory.times, trajectory.acceleration))
        try:
            return InverseDynamicsBaseline(
                model, np.full(size, weights.omega ** 2),
                np.full(size, 2 * weights.damping_ratio * weights.omega), acceleration)
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    if scenario.controller.kind is ControllerKind.SDDRE:
        try:
            tick = scenario.bench.sample_tick if scenario.bench.irregular_sampling else 0.0
            return SDDREController(model, sddre_parameters(scenario, size),
                                   sample_period=sample_period,
                                   factor_rate=scenario.controller.factor_rate,
                                   sample_tick=tick,
                                   warm_start=scenario.controller.warm_start)
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    return PDController(_pd_parameters(scenario, size), sample_period=sample_period)


def _controller_model(scenario: Scenario) -> ManipulatorModel:
    """The controller's model: its own plant, payload and damping (docs/method.md §1)."""
    try:
        return ManipulatorModel.from_file(scenario.model.controller_source(),
                                          scenario.mismatch.controller_payload_mass,
                                          end_effector=scenario.model.end_effector,
                                          inertia_overrides=_inertia_overrides(scenario),
                                          damping=scenario.mismatch.controller_damping,
                                          robot=scenario.model.controller_robot())
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _scaling_limit(scenario: Scenario) -> float | None:
    """r_max of a saturating r law (its first saturation is recorded), else None."""
    if (scenario.controller.kind is ControllerKind.SDDRE
            and scenario.r_law.law is RLaw.SATURATION):
        return scenario.r_law.r_max_over_r0 * scenario.controller.resolved_r0()
    return None


def check_scenario(scenario: Scenario) -> None:
    """Checks every setting that needs the model, without building a diagram.

    Loads the controller's model (strict parsing), the joint targets and the controller's
    tunables and learning constants; raises ScenarioError on the first bad one.
    """
    model = _controller_model(scenario)
    size = model.num_coordinates
    grid = _grid(scenario, size)
    motion = scenario.motion
    if motion.trajectory_duration == 0:
        initial, target = _joint_targets(scenario, model)
        path, step = _sizing_path(initial, target), initial - target
    else:
        trajectory = _tracking_trajectory(scenario, model, grid[::50])
        path, step = trajectory.position.T, np.zeros(size)
    scenario = sized_to_model(scenario, model, path, step)
    if scenario.controller.kind is ControllerKind.SDDRE:
        sddre_parameters(scenario, size)
    elif scenario.controller.kind is ControllerKind.PD:
        _pd_parameters(scenario, size)
    elif scenario.controller.bandwidth == 0:
        raise ScenarioError(_INVERSE_DYNAMICS_NEEDS_BANDWIDTH)
    if scenario.learning.rule is not LearningKind.TRACKING:
        learning_rule(scenario, None, size)
    try:
        scenario.bench.effects().check_robot(model.actuation_matrix)
    except ValueError as error:
        raise ScenarioError(f"bench.actuator: {error}") from None


@dataclasses.dataclass
class Experiment:
    """A scenario with its built diagram, trial runner and learning rule.

    Attributes:
        trajectory: the desired joint trajectory on the grid (tracking), or None.
        sizing: the poses and the initial error the weights are sized from.
        arm_weights: the weights sized to the arm under controller.bandwidth, or None.
    """

    scenario: Scenario
    controlled: ControlledPlant
    runner: TrialRunner
    rule: LearningRule
    trajectory: JointTrajectory | None = None
    model_loop: ModelLoop | None = None
    loop_inputs: tuple = ()  # build_model_loop's grid, x(0) and desired-state keyword
    sizing: tuple = ()
    arm_weights: ArmWeights | None = None

    def run(self, progress=None, *, resumed: TrialHistory | None = None,
            on_trial: TrialSink | None = None) -> TrialHistory:
        """Runs the scenario's trials (``TrialRunner.run``: ``resumed`` carries on an
        interrupted run, ``on_trial`` stores each trial as it ends)."""
        return self.runner.run(self.scenario.trials, self.rule, progress=progress,
                               resumed=resumed, on_trial=on_trial)

    def results_bytes(self, kept: KeptLogs = KeptLogs.ALL) -> int:
        """``results_bytes`` for this scenario's trials."""
        return results_bytes(self.scenario.trials, self.runner.size, self.runner.grid.size,
                             kept)

    def can_retune(self, scenario: Scenario) -> bool:
        """Whether ``scenario`` differs from this one in tunable settings only
        (``drake_sdre.experiments.scenario.tunable_settings``). Drake's inverse dynamics
        controller holds its gains from build, so under it the bandwidth and damping ratio
        are structural."""
        mine, theirs = self.scenario.settings(), scenario.settings()
        tunable = tunable_settings() | {"name", "description"}
        if isinstance(self.controlled.controller, InverseDynamicsBaseline):
            tunable -= {"controller.bandwidth", "controller.damping_ratio"}
        return all(mine[key] == theirs[key] for key in mine if key not in tunable)

    def retune(self, scenario: Scenario) -> None:
        """Switches this built diagram to ``scenario`` by writing its tunables into the
        Context (docs/method.md §6): no diagram is rebuilt (Python systems are never freed in
        drake 1.51). The results equal those of a freshly built experiment.

        Raises:
            ScenarioError: a structural setting differs, or a tunable is bad.
        """
        model = self.controlled.controller_model
        size = model.num_coordinates
        scenario, weights = _sized(scenario, model, *self.sizing)
        if not self.can_retune(scenario):
            raise ScenarioError("only tunable settings may differ on a built experiment")
        desired_torque = (self.trajectory.desired_torque(self.controlled.controller_model)
                          if self.trajectory is not None
                          and scenario.learning.rule is LearningKind.TRACKING
                          else None)
        self.model_loop = _model_loop_for(scenario, size, self.model_loop, lambda: (
            build_model_loop(scenario, self.controlled.controller_model, *self.loop_inputs,
                             self.trajectory is not None)))
        rule = learning_rule(scenario, desired_torque, size, self.model_loop, weights)
        _write_tunables(self.controlled.controller, self.runner.simulator.get_mutable_context(),
                        scenario, size)
        if self.model_loop is not None and isinstance(self.model_loop.linearizer,
                                                      ModelLoopLinearizer):
            loop = self.model_loop.linearizer
            _write_tunables(loop.controller, loop.root_context, scenario, size)
        self.runner.scaling_limit = _scaling_limit(scenario)
        self.runner.bounds = scenario.divergence.bounds()
        self.runner.sample_timing = scenario.bench.timing()
        self.rule = rule
        self.scenario = scenario
        self.arm_weights = weights


def _write_tunables(controller, root_context, scenario: Scenario, size: int) -> None:
    """Writes the scenario's controller tunables into ``controller``'s Context."""
    if isinstance(controller, InverseDynamicsBaseline):
        return  # its gains follow the sized weights, fixed at build
    context = controller.GetMyMutableContextFromRoot(root_context)
    if isinstance(controller, SDDREController):
        controller.SetParameters(context, sddre_parameters(scenario, size))
    else:
        controller.SetParameters(context, _pd_parameters(scenario, size))


def build_experiment(scenario: Scenario, meshcat=None) -> Experiment:
    """Builds everything a scenario needs; every bad setting raises ScenarioError first.

    The controller's model and the simulated plant are separate plants from the same
    model file, each with its own payload mass and damping (docs/method.md §1).

    Args:
        scenario: the settings.
        meshcat: a Meshcat instance, or None (no visualizer).
    """
    model_file = scenario.model.source()
    overrides = _inertia_overrides(scenario)
    side = _controller_side(scenario)
    scenario, model, grid, timing = side.scenario, side.model, side.grid, side.timing
    try:
        controlled = build_controlled_plant(
            model_file, model, side.controller, grid, plant_inertia_overrides=overrides,
            plant_payload_mass=scenario.mismatch.plant_payload_mass,
            plant_damping=scenario.mismatch.plant_damping,
            plant_time_step=scenario.model.plant_time_step,
            bench=scenario.bench.effects(), zero_order_hold_feedforward=timing is not None,
            robot=scenario.model.robot, meshcat=meshcat, **side.desired)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    # Under irregular sampling each trial has its own instants and the table is indexed
    # by sample (docs/method.md §10).
    span = {"sample_timing": timing} if timing is not None else {
        "t_final": scenario.t_final, "grid": grid}
    try:
        runner = TrialRunner(controlled, side.initial_state,
                             simulator_config=copy.deepcopy(scenario.simulator),
                             bounds=scenario.divergence.bounds(),
                             tracking=side.trajectory is not None,
                             scaling_limit=_scaling_limit(scenario), **span)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    return Experiment(scenario, controlled, runner, side.rule, side.trajectory,
                      side.model_loop, (side.grid, side.initial_state, side.desired),
                      side.sizing, side.weights)


@dataclasses.dataclass
class WireExperiment:
    """A scenario's controller for a robot on the wire (``drake-sdre serve``).

    Attributes:
        scenario: the settings (a continuous controller sampled at wire.status_period).
        control: the control diagram.
        model: the controller's model.
        initial_state: each trial's start x(0) = [q; v].
        grid: the table grid: times (s), or sample numbers under a SampleTiming.
        rule: the learning rule.
        sample_period: h (s).
        sample_timing: the bench's irregular sampling, or None.
        tracking: whether the trials track a trajectory.
        scaling_limit: r_max of a saturating r law, or None.
    """

    scenario: Scenario
    control: ControlDiagram
    model: ManipulatorModel
    initial_state: np.ndarray
    grid: np.ndarray
    rule: LearningRule
    sample_period: float
    sample_timing: SampleTiming | None
    tracking: bool
    scaling_limit: float | None


def _sampled_on_the_wire(scenario: Scenario) -> Scenario:
    """``scenario`` with a continuous controller sampled at wire.status_period."""
    if scenario.controller.sample_period > 0:
        return scenario
    return dataclasses.replace(scenario, controller=dataclasses.replace(
        scenario.controller, sample_period=scenario.wire.status_period))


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


@dataclasses.dataclass
class _ControllerSide:
    """What both builders make of a scenario before the diagram: the scenario sized to
    the model, the controller's model, the table grid (s), x(0), the desired-state keyword,
    the trajectory (or None), the learning rule, the named controller, the bench's timing."""

    scenario: Scenario
    model: ManipulatorModel
    grid: np.ndarray
    initial_state: np.ndarray
    desired: dict
    trajectory: JointTrajectory | None
    rule: LearningRule
    controller: object
    timing: SampleTiming | None
    model_loop: ModelLoop | None
    sizing: tuple[np.ndarray, np.ndarray]
    weights: ArmWeights | None


def build_model_loop(scenario: Scenario, model: ManipulatorModel, grid: np.ndarray,
                     initial_state: np.ndarray, desired: dict, tracking: bool) -> ModelLoop:
    """The model loop of the model-based rules (docs/method.md §15): the diagram around the
    controller's model (its payload, damping and inertias; no bench) with the scenario's
    controller made continuous, the table on the grid in time (under a SampleTiming the
    nominal clock k h, held between samples); under ``lifted_linearization: frozen_gains``
    no diagram, the controller's model linearised along each measured trial instead."""
    timing = scenario.bench.timing()
    spacing = scenario.controller.sample_period if timing is not None else scenario.grid_step
    table_grid = grid if timing is None else np.arange(timing.samples + 1, dtype=float)
    times = table_grid * spacing if timing is not None else table_grid
    if scenario.learning.lifted_linearization is LiftedLinearization.FROZEN_GAINS:
        computed_torque = scenario.controller.kind is ControllerKind.INVERSE_DYNAMICS
        return ModelLoop(FrozenGainLinearizer(model, times, hold=timing is not None,
                                              computed_torque=computed_torque),
                         table_grid, spacing, timing is not None, tracking)
    continuous = dataclasses.replace(
        scenario, controller=dataclasses.replace(scenario.controller, sample_period=0.0),
        model=dataclasses.replace(scenario.model, plant_time_step=0.0),
        bench=dataclasses.replace(scenario.bench, irregular_sampling=False))
    if scenario.controller.kind is ControllerKind.INVERSE_DYNAMICS:
        raise ScenarioError("controller inverse_dynamics learns model-based with "
                            "learning.lifted_linearization: frozen_gains")
    controller = _controller(continuous, model)
    try:
        loop = build_controlled_plant(
            scenario.model.controller_source(), model, controller, times,
            plant_inertia_overrides=_inertia_overrides(scenario),
            plant_payload_mass=scenario.mismatch.controller_payload_mass,
            plant_damping=scenario.mismatch.controller_damping,
            zero_order_hold_feedforward=timing is not None,
            robot=scenario.model.controller_robot(), **desired)
        linearizer = ModelLoopLinearizer(loop, initial_state, times, hold=timing is not None,
                                         simulator_config=copy.deepcopy(scenario.simulator))
    except ValueError as error:
        raise ScenarioError(f"learning {scenario.learning.rule}: {error}") from None
    return ModelLoop(linearizer, table_grid, spacing, timing is not None, tracking)


def _model_loop_for(scenario: Scenario, size: int, built: ModelLoop | None,
                    build: Callable[[], ModelLoop]) -> ModelLoop | None:
    """The model loop a model-based rule needs: ``built`` if there is one of the asked
    linearisation, else ``build()``, the rule's settings checked first (the loop costs a
    diagram); ``built`` as it is for any other rule."""
    if scenario.learning.rule not in MODEL_BASED_RULES:
        return built
    learning_rule(scenario, None, size)
    frozen = scenario.learning.lifted_linearization is LiftedLinearization.FROZEN_GAINS
    if built is not None and isinstance(built.linearizer, FrozenGainLinearizer) == frozen:
        return built
    return build()


def _controller_side(scenario: Scenario) -> _ControllerSide:
    model = _controller_model(scenario)
    size = model.num_coordinates
    grid = _grid(scenario, size)
    initial, desired, trajectory, desired_torque = _desired_motion(scenario, model, grid)
    sizing = _motion_sizing(model, initial, desired, trajectory)
    scenario, weights = _sized(scenario, model, *sizing)
    model_loop = _model_loop_for(scenario, size, None, lambda: build_model_loop(
        scenario, model, grid, initial, desired, trajectory is not None))
    rule = learning_rule(scenario, desired_torque, size, model_loop, weights)
    controller = _controller(scenario, model, weights, trajectory)
    controller.set_name("controller")
    return _ControllerSide(scenario, model, grid, initial, desired, trajectory, rule,
                           controller, scenario.bench.timing(), model_loop, sizing, weights)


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


def build_wire_experiment(scenario: Scenario) -> WireExperiment:
    """Builds the controller's side of a scenario for the wire; every bad setting raises
    ScenarioError first. A continuous controller is sampled at wire.status_period."""
    side = _controller_side(_sampled_on_the_wire(scenario))
    scenario, timing = side.scenario, side.timing
    try:
        control = build_control_diagram(side.model, side.controller, side.grid,
                                        zero_order_hold_feedforward=timing is not None,
                                        **side.desired)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    grid = side.grid if timing is None else np.arange(timing.samples + 1, dtype=float)
    return WireExperiment(scenario, control, side.model, side.initial_state, grid, side.rule,
                          scenario.controller.sample_period, timing,
                          side.trajectory is not None, _scaling_limit(scenario))


def build_simulated_robot(scenario: Scenario) -> tuple[RobotPlant, np.ndarray]:
    """The scenario's simulated robot (``drake-sdre sim-robot``) and its x(0); every bad
    setting raises ScenarioError first."""
    model = _controller_model(scenario)
    initial, _, _, _ = _desired_motion(scenario, model, _grid(scenario,
                                                               model.num_coordinates))
    try:
        robot = build_robot_plant(scenario.model.source(), model,
                                  plant_inertia_overrides=_inertia_overrides(scenario),
                                  plant_payload_mass=scenario.mismatch.plant_payload_mass,
                                  plant_damping=scenario.mismatch.plant_damping,
                                  plant_time_step=scenario.model.plant_time_step,
                                  bench=scenario.bench.effects(), robot=scenario.model.robot)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    return robot, initial
