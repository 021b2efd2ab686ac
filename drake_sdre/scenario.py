"""Scenarios: typed, nested settings loaded from the YAML files in drake_sdre/scenarios/.

A ``Scenario`` holds a few top-level settings (trials, t_final, the table grid) and one
group per concern: ``model``, ``motion``, ``controller``, ``r_law``, ``learning``,
``mismatch``, ``bench``, ``simulator`` (Drake's own SimulatorConfig), ``divergence`` and
``wire`` (``serve`` and ``sim-robot``, docs/method.md §14). Where a
setting is also a library parameter (rho1, the r law, the divergence bounds, the
integrator), its default is the library's, read from there. Choices are the library's
enums; pydrake's yaml has no enum type, so they are checked and converted here and every
other setting is loaded by pydrake's ``yaml_load_typed`` on top of the defaults.

A setting is named by its dotted path (``controller.rho1``, ``simulator.accuracy``). Every
name of a setting that appears once in the schema is also an alias for its path (``rho1``),
and a group's name stands for its choice (``controller: pd`` is ``controller.kind: pd``;
``learning`` is ``learning.rule``, ``r_law`` is ``r_law.law``). Scenario files, a series'
variants, ``--set KEY=VALUE`` and ``--param`` accept either form; a group may also be
given as a mapping. A scenario file may name another one as its ``base``. A *series* file
instead names a scenario (``series``) and its variants, each a set of overrides; ``run``
executes them one after another. Values are YAML; a matrix may be given as a flat list
(its diagonal) or nested lists.
"""


import dataclasses
import enum
import functools
import inspect
import json
import math
import os
import re
import typing
from dataclasses import field
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load_typed
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_sdre import _validation
from drake_sdre.cartesian_path import PathKind
from drake_sdre.errors import ScenarioError
from drake_sdre.kinematics import Elbow
from drake_sdre.learning import PDTypeRule
from drake_sdre.model_loading import Actuation, ModelSource
from drake_sdre.riccati import RiccatiForm
from drake_sdre.sample_timing import SampleTiming
from drake_sdre.scaling_law import NormOption, RiccatiWeight, RLaw, RLawOptions
from drake_sdre.sddre_parameters import FactorRate, GainMode, SDDREParameters
from drake_sdre.trials import DivergenceBounds
from drake_sdre.vp_hardware import BenchEffects, PivotFriction, RotorActuator
from drake_sdre.yaml_reading import parse_yaml_value, read_yaml_mapping

__all__ = [
    "MATRIX_SETTINGS",
    "SCENARIO_DIRECTORY",
    "BenchSettings",
    "ControllerKind",
    "ControllerSettings",
    "DivergenceSettings",
    "LearningKind",
    "LearningSettings",
    "LiftedLinearization",
    "MismatchSettings",
    "ModelSettings",
    "MotionSettings",
    "RLawSettings",
    "Scenario",
    "ScenarioError",
    "Variant",
    "WireSettings",
    "folder_name",
    "is_scenario_file",
    "load_scenario",
    "load_series",
    "load_series_layout",
    "parse_override",
    "resolve_setting",
    "scenario_label",
    "scenario_names",
    "series_parameter",
    "setting_aliases",
    "tunable_settings",
]

SCENARIO_DIRECTORY = Path(str(resources.files("drake_sdre") / "scenarios"))

_TUNABLE = {"tunable": True}  # held in the controller's Context or in the learning rule
_CHOICE = {"choice": True}  # the group's choice: the group's name is its alias


class ControllerKind(enum.StrEnum):
    """The feedback controller of a scenario."""

    SDDRE = "sddre"  # the PD-type SDDRE (or SDRE) of docs/method.md §3-§6
    PD = "pd"  # u_S = -Kp e - Kd e' with gravity compensation (docs/method.md §10)
    INVERSE_DYNAMICS = "inverse_dynamics"  # Drake's computed torque at the bandwidth (§16)


class LearningKind(enum.StrEnum):
    """The learning rule between trials (docs/method.md §7)."""

    REGULATION = "regulation"  # [E30-E31]
    TRACKING = "tracking"  # [E32-E33]
    PD_TYPE = "pd_type"  # the error-driven PD-type (Arimoto) ILC
    NORM_OPTIMAL = "norm_optimal"  # norm-optimal ILC on the lifted model (§15)
    NEWTON = "newton"  # the model-based update of the table's constant part (§15)
    NONE = "none"  # the table stays zero


class LiftedLinearization(enum.StrEnum):
    """How the model-based rules linearise the loop (docs/method.md §15)."""

    MODEL_LOOP = "model_loop"  # the model loop simulated with the last table, differenced
    FROZEN_GAINS = "frozen_gains"  # along the measured trial, its gains held (§15 e)


# The controller's defaults, written in SDDREParameters (an r law's in RLawOptions, the
# divergence bounds' in DivergenceBounds, the integrator's in Drake's SimulatorConfig).
_SDDRE = {item.name: item.default for item in dataclasses.fields(SDDREParameters)}


@dataclasses.dataclass
class ModelSettings:
    """The model file that both the controller's model and the simulated plant load, and
    how to load it (``drake_sdre.model_loading.ModelSource``).

    Attributes:
        file: the simulated plant's model file (URDF, SDFormat, MJCF or model directives),
            a ``package://`` URL, or the name of a model shipped in drake_sdre/models
            (``drake_sdre.model_files``).
        packages: ROS package name -> folder, for the ``package://`` URIs the file names
            (``ROS_PACKAGE_PATH`` is read too).
        strict: Drake's strict parsing (its warnings become errors).
        weld: the link welded to the world (None: the root link, when it is the model's
            only floating body).
        actuate: ``transmissions`` (the description's) or ``all`` (every moving joint).
        locked_joints: joint -> position held fixed (a gripper's fingers).
        contact: keep the robot's collision geometry in the simulated plant.
        end_effector: the body whose origin is the end effector (None: the last body).
        robot: the robot's model instance in ``file`` when it holds other models too (a
            world), or None.
        controller_file: the controller's model file, the robot alone (Drake's
            controller-plant pattern); None: the robot in ``file``.
        literal_inertias: apply the source's inertia table to the 3-DoF arm (§10).
        pendulum_com_distance: r_c of the VP pendulum (m), or None for the URDF's.
        plant_time_step: the simulated plant's time step (s): 0 a continuous plant, > 0 a
            discrete one, beside which a continuous controller is sampled at this period
            (a ``controller.sample_period`` > 0 keeps its own).
    """

    file: str = "package://drake_sdre/spherical_3dof.urdf"
    packages: dict[str, str] = field(default_factory=dict)
    strict: bool = False
    weld: str | None = None
    actuate: Actuation = Actuation.TRANSMISSIONS
    locked_joints: dict[str, float] = field(default_factory=dict)
    contact: bool = False
    end_effector: str | None = None
    robot: str | None = None
    controller_file: str | None = None
    literal_inertias: bool = True
    pendulum_com_distance: float | None = None
    plant_time_step: float = 0.0

    def source(self) -> ModelSource:
        """The simulated plant's ModelSource (checked).

        Raises:
            ScenarioError: no such file, an unmapped package or a bad option.
        """
        return self._source(self.file)

    def controller_source(self) -> ModelSource:
        """The controller's ModelSource: ``controller_file``, else ``file``, with the same
        loading options."""
        return self._source(self.controller_file or self.file)

    def _source(self, file: str) -> ModelSource:
        try:
            source = ModelSource(file, dict(self.packages), self.strict, self.weld,
                                 self.actuate, dict(self.locked_joints), self.contact)
            source.path()
        except ValueError as error:
            raise ScenarioError(str(error)) from None
        return source

    def path(self) -> Path:
        """The model file ``file`` names."""
        return self.source().path()

    def controller_robot(self) -> str | None:
        """The robot's instance in the controller's model file (None: the file is the
        robot alone)."""
        return None if self.controller_file else self.robot


@dataclasses.dataclass
class MotionSettings:
    """Where the arm starts and where it goes.

    Either Cartesian ``start`` and ``target`` (m, the 3-DoF arm; joints by IK on ``elbow``)
    or joint-space ``initial_position`` and ``target_position``. ``trajectory_duration``
    > 0 makes the desired state the Cartesian line from start to target in that time
    (tracking); 0 a constant target (regulation).

    ``path`` (``line``, ``circle`` or ``waypoints``) tracks an end-effector path on any arm
    (``drake_sdre.cartesian_path``; joints by Drake's InverseKinematics at knots
    ``path_knot_step`` apart, each the closest to the one before): a line from ``start``
    to ``target``, a circle of ``circle_radius`` in the plane normal to
    ``circle_normal`` starting at ``start``, or segments through ``waypoints`` (from
    ``start`` where it is given). A ``start`` left empty is the end effector at the
    default motion's target pose (the default pose plus its step), where the trial begins.
    """

    start: list[float] = field(default_factory=list)
    target: list[float] = field(default_factory=list)
    initial_position: list[float] = field(default_factory=list)
    target_position: list[float] = field(default_factory=list)
    elbow: Elbow = Elbow.UP
    trajectory_duration: float = 0.0
    path: str = ""
    circle_radius: float = 0.05
    circle_normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    waypoints: list[list[float]] = field(default_factory=list)
    path_knot_step: float = 0.01


@dataclasses.dataclass
class ControllerSettings:
    """The feedback controller (docs/method.md §3-§6); matrices as nested lists.

    ``F`` None means F = F_over_Q * Q; ``r0`` None means 1.1 ||R0||_2; ``rho2_bar`` None
    means (27/4) r0^2 (the source's suggestion). ``Kp`` and ``Kd`` are the PD controller's.
    ``sample_period`` > 0 samples the controller with that period (zero-order hold).
    ``factor_rate`` is the continuous controller's G' estimate (docs/method.md §11 c).
    ``warm_start`` starts a sampled controller's Riccati solve from the previous sample's
    (docs/method.md §3, "Warm start").
    ``bandwidth`` > 0 (Hz) sizes Q, R0 and F to the arm instead (docs/method.md §16): the
    undamped joints' natural frequency, lowered where the effort limits or the speed bound
    of the sample period (or of tau_d) ask it, with the damping ratio ``damping_ratio``;
    Q, R0 and F are then left unset.
    """

    kind: ControllerKind = field(default=ControllerKind.SDDRE, metadata=_CHOICE)
    gain_mode: GainMode = field(default=_SDDRE["gain_mode"], metadata=_TUNABLE)
    Q: list[list[float]] = field(default_factory=list, metadata=_TUNABLE)
    F: list[list[float]] | None = field(default=None, metadata=_TUNABLE)
    F_over_Q: float = field(default=5.0, metadata=_TUNABLE)
    R0: list[list[float]] = field(default_factory=list, metadata=_TUNABLE)
    r0: float | None = field(default=None, metadata=_TUNABLE)
    rho1: float = field(default=_SDDRE["rho1"], metadata=_TUNABLE)
    rho2_bar: float | None = field(default=None, metadata=_TUNABLE)
    riccati_weight: RiccatiWeight = field(default=_SDDRE["riccati_weight"],
                                                    metadata=_TUNABLE)
    derivative_time_constant: float = field(default=_SDDRE["derivative_time_constant"],
                                            metadata=_TUNABLE)
    riccati_form: RiccatiForm = field(default=_SDDRE["riccati_form"], metadata=_TUNABLE)
    Kp: list[list[float]] = field(default_factory=list, metadata=_TUNABLE)
    Kd: list[list[float]] = field(default_factory=list, metadata=_TUNABLE)
    sample_period: float = 0.0
    factor_rate: FactorRate = FactorRate.FILTER
    warm_start: bool = False
    bandwidth: float = field(default=0.0, metadata=_TUNABLE)
    damping_ratio: float = field(default=0.9, metadata=_TUNABLE)

    def resolved_r0(self) -> float:
        """r0, or 1.1 ||R0||_2 when unset."""
        if self.r0 is not None:
            return float(self.r0)
        return 1.1 * float(np.linalg.norm(np.asarray(self.R0, dtype=float), 2))

    def resolved_rho2_bar(self) -> float:
        """rho2_bar, or (27/4) r0^2 when unset."""
        return (27.0 / 4.0) * self.resolved_r0() ** 2 if self.rho2_bar is None else self.rho2_bar

    def resolved_final_weight(self) -> np.ndarray:
        """F, or F_over_Q * Q when unset."""
        if self.F is not None:
            return np.asarray(self.F, dtype=float)
        return self.F_over_Q * np.asarray(self.Q, dtype=float)


_R_LAW = RLawOptions()


@dataclasses.dataclass
class RLawSettings:
    """The scaling-factor law (docs/method.md §11 b, f); the fields of RLawOptions."""

    law: RLaw = field(default=_R_LAW.law, metadata=_CHOICE)
    norm: NormOption = _R_LAW.norm
    r_max_over_r0: float = _R_LAW.r_max_over_r0
    eigenvalue_floor: float = _R_LAW.eigenvalue_floor
    time_to_go_floor: float = _R_LAW.time_to_go_floor

    def options(self) -> RLawOptions:
        """The library's RLawOptions (checked)."""
        return RLawOptions(**dataclasses.asdict(self))


_PD_TYPE = inspect.signature(PDTypeRule).parameters


@dataclasses.dataclass
class LearningSettings:
    """The learning rule and its constants (docs/method.md §7).

    ``beta_R``, ``alpha_L`` and ``position_only_correction`` are the regulation rule's,
    ``beta_T`` the tracking rule's, ``ilc_gain_P`` to ``q_filter_cutoff`` the PD-type
    rule's (gains as matrices, ``lookahead_samples`` grid steps, ``q_filter_cutoff`` Hz; 0
    means no Q-filter). The model-based rules (docs/method.md §15) linearise the model
    loop at nodes ``lifted_node_step`` apart (s, rounded to whole grid steps), the model
    loop simulated or the measured trial with its gains held (``lifted_linearization``); the
    norm-optimal rule weighs the error's position and velocity parts and the table's
    change with ``norm_position_weight``, ``norm_velocity_weight`` and
    ``norm_input_weight`` (relative under weights sized to the arm, docs/method.md §16:
    R_i = norm_input_weight / (omega^2 N_ii)^2); the newton rule's step factor is
    ``newton_step``.
    """

    rule: LearningKind = field(default=LearningKind.REGULATION, metadata=_CHOICE)
    beta_R: float = 0.3
    alpha_L: float = 0.01
    beta_T: float = 0.5
    position_only_correction: bool = False
    ilc_gain_P: list[list[float]] = field(default_factory=list)
    ilc_gain_D: list[list[float]] = field(default_factory=list)
    lookahead_samples: int = _PD_TYPE["lookahead"].default
    q_filter_cutoff: float = _PD_TYPE["cutoff_hz"].default
    lifted_node_step: float = 0.04
    lifted_linearization: LiftedLinearization = LiftedLinearization.MODEL_LOOP
    norm_position_weight: float = 1.0
    norm_velocity_weight: float = 0.01
    norm_input_weight: float = 1e-6
    newton_step: float = 0.8


@dataclasses.dataclass
class MismatchSettings:
    """Model mismatch (docs/method.md §1): None keeps the URDF's payload mass or damping."""

    plant_payload_mass: float | None = None
    controller_payload_mass: float | None = None
    plant_damping: float | None = None
    controller_damping: float | None = None


_ROTOR = RotorActuator()
_FRICTION = PivotFriction()
_TIMING = SampleTiming()


@dataclasses.dataclass
class BenchSettings:
    """The simulated bench's imperfections (docs/method.md §10, vp_experiment), each off by
    default; all off is the ideal plant exactly. Only the simulated plant has them.

    ``actuator`` puts the rotor (RotorActuator, the fields from ``lift_constant`` to
    ``zero_pitch_offset``; angles in rad) between the torque and the plant;
    ``coulomb_torque`` > 0 adds pivot friction; ``encoder_counts`` > 0 makes the controller
    read encoders; ``irregular_sampling`` draws each trial's sample instants (SampleTiming:
    ``samples``, ``mean_interval`` and the rest, on a ``sample_tick`` clock, from ``seed``).
    The distribution and the seed are tunable (a batch over seeds reuses one diagram);
    ``samples`` and the clock are not.
    """

    actuator: bool = False
    lift_constant: float = _ROTOR.lift_constant
    full_power_speed: float = _ROTOR.full_power_speed
    pwm_fraction: float = _ROTOR.pwm_fraction
    reference_pitch: float = _ROTOR.reference_pitch
    lever_arm: float = _ROTOR.lever_arm
    pitch_limit: float = _ROTOR.pitch_limit
    servo_time_constant: float = _ROTOR.servo_time_constant
    servo_rate_limit: float = _ROTOR.servo_rate_limit
    negative_pitch_ratio: float = _ROTOR.negative_pitch_ratio
    zero_pitch_offset: float = _ROTOR.zero_pitch_offset
    coulomb_torque: float = 0.0
    friction_smoothing_velocity: float = _FRICTION.smoothing_velocity
    encoder_counts: int = 0
    irregular_sampling: bool = False
    samples: int = _TIMING.samples
    mean_interval: float = field(default=_TIMING.mean, metadata=_TUNABLE)
    trial_spread: float = field(default=_TIMING.trial_spread, metadata=_TUNABLE)
    step_spread: float = field(default=_TIMING.step_spread, metadata=_TUNABLE)
    min_interval: float = field(default=_TIMING.min_interval, metadata=_TUNABLE)
    max_interval: float = field(default=_TIMING.max_interval, metadata=_TUNABLE)
    sample_tick: float = _TIMING.tick
    seed: int = field(default=_TIMING.seed, metadata=_TUNABLE)

    def effects(self) -> BenchEffects:
        """The library's BenchEffects (checked)."""
        actuator = None
        if self.actuator:
            names = [item.name for item in dataclasses.fields(RotorActuator)]
            actuator = RotorActuator(**{name: getattr(self, name) for name in names})
        friction = (PivotFriction(self.coulomb_torque, self.friction_smoothing_velocity)
                    if self.coulomb_torque != 0 else None)
        if self.encoder_counts < 0:
            raise ValueError(f"bench.encoder_counts must be >= 0, got {self.encoder_counts}")
        return BenchEffects(actuator, friction, self.encoder_counts or None)

    def timing(self) -> SampleTiming | None:
        """The SampleTiming under ``irregular_sampling`` (checked), else None."""
        if not self.irregular_sampling:
            return None
        return SampleTiming(self.samples, self.mean_interval, self.trial_spread,
                            self.step_spread, self.min_interval, self.max_interval,
                            self.sample_tick, self.seed)


_BOUNDS = DivergenceBounds()


@dataclasses.dataclass
class DivergenceSettings:
    """The bounds beyond which a trial stops as diverged; the fields of DivergenceBounds."""

    max_abs_velocity: float = _BOUNDS.max_abs_velocity
    max_abs_torque: float = _BOUNDS.max_abs_torque
    max_scaling: float = _BOUNDS.max_scaling

    def bounds(self) -> DivergenceBounds:
        """The library's DivergenceBounds."""
        return DivergenceBounds(**dataclasses.asdict(self))


@dataclasses.dataclass
class WireSettings:
    """The controller and the robot on LCM (``drake-sdre serve`` and ``sim-robot``,
    docs/method.md §14); times in s, tolerances in the joints' units (rad, m).

    ``status_period`` is the robot's period where the controller is continuous (a sampled
    controller's period, or the bench's irregular instants, take its place). Before each
    trial the controller's return move takes the robot to the trial's start (a quintic
    path of ``return_duration``, PD with gravity compensation at ``return_bandwidth`` Hz)
    and waits until every joint is within ``rest_position_tolerance`` of it and slower than
    ``rest_velocity_tolerance`` for ``rest_time``, at most ``return_timeout`` in all; its
    gains take each joint's inertia as at least ``return_inertia_floor`` (kg m^2: an arm
    whose description leaves out its rotor inertias, as Franka's does, is far heavier at
    the wrist than its model, 0.074 against 1.2e-4 kg m^2 on the FR3's joint 7, and the
    return's integral needs the true inertia below 9 times the one it is tuned for). The
    controller gives up when no status comes for ``status_timeout``; the simulated robot
    brakes (holds its joints) when no command comes for ``watchdog_time``, and applies each
    command ``latency`` plus a uniform draw in [0, ``latency_jitter``] after it arrives.
    """

    status_period: float = 0.001
    status_channel: str = "PANDA_STATUS"
    command_channel: str = "PANDA_COMMAND"
    return_duration: float = 2.0
    return_bandwidth: float = 1.0
    rest_position_tolerance: float = 1e-3
    rest_velocity_tolerance: float = 0.05
    rest_time: float = 0.2
    return_timeout: float = 30.0
    return_inertia_floor: float = 0.0
    status_timeout: float = 0.5
    watchdog_time: float = 0.1
    latency: float = 0.0
    latency_jitter: float = 0.0


@dataclasses.dataclass
class Scenario:
    """Every setting of a run; SI units. ``simulator`` is Drake's SimulatorConfig with its
    own defaults (error-controlled RK3 at accuracy 1e-4, docs/method.md §11 e)."""

    name: str = ""
    description: str = ""
    trials: int = field(default=30, metadata=_TUNABLE)
    t_final: float = _SDDRE["t_final"]
    grid_step: float = 1e-3
    model: ModelSettings = field(default_factory=ModelSettings)
    motion: MotionSettings = field(default_factory=MotionSettings)
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    r_law: RLawSettings = field(default_factory=RLawSettings, metadata=_TUNABLE)
    learning: LearningSettings = field(default_factory=LearningSettings, metadata=_TUNABLE)
    mismatch: MismatchSettings = field(default_factory=MismatchSettings)
    bench: BenchSettings = field(default_factory=BenchSettings)
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    divergence: DivergenceSettings = field(default_factory=DivergenceSettings, metadata=_TUNABLE)
    wire: WireSettings = field(default_factory=WireSettings)

    def settings(self) -> dict[str, object]:
        """Every setting by its dotted path (enums as their values, matrices as lists)."""
        return _flatten_plain(_plain(self))

    def setting(self, key: str):
        """The value of one setting, by dotted path or alias."""
        return self.settings()[resolve_setting(key)]

    def as_config(self) -> dict:
        """Every resolved setting, nested like the schema and JSON-ready (summary.json)."""
        config = _plain(self)
        config["controller"].update(r0=self.controller.resolved_r0(),
                                    rho2_bar=self.controller.resolved_rho2_bar(),
                                    F=self.controller.resolved_final_weight().tolist())
        return config


@dataclasses.dataclass
class Variant:
    """One run of a series: a label, its base scenario and the overrides it applies."""

    label: str
    base: str
    overrides: dict


# The schema, read once: the groups, every setting's path and type, the aliases.

def _field_types(schema) -> dict[str, object]:
    if dataclasses.is_dataclass(schema):
        return {item.name: item.type for item in dataclasses.fields(schema)}
    return {item.name: item.type for item in schema.__fields__}  # a bound Drake config


def _is_group(kind) -> bool:
    return typing.get_origin(kind) is None and isinstance(kind, type) and (
        dataclasses.is_dataclass(kind) or hasattr(kind, "__fields__"))


@functools.cache
def _schema() -> tuple[dict[str, object], dict[str, bool], dict[str, str]]:
    """(type of every setting's path, whether each is tunable, the choice of each group)."""
    types, tunable, choices = {}, {}, {}
    for outer in dataclasses.fields(Scenario):
        if not _is_group(outer.type):
            types[outer.name] = outer.type
            tunable[outer.name] = bool(outer.metadata.get("tunable"))
            continue
        inner_fields = (dataclasses.fields(outer.type) if dataclasses.is_dataclass(outer.type)
                        else ())
        metadata = {item.name: item.metadata for item in inner_fields}
        for name, kind in _field_types(outer.type).items():
            path = f"{outer.name}.{name}"
            types[path] = kind
            inner = metadata.get(name, {})
            tunable[path] = bool(outer.metadata.get("tunable") or inner.get("tunable"))
            if inner.get("choice"):
                choices[outer.name] = path
    return types, tunable, choices


@functools.cache
def setting_aliases() -> dict[str, str]:
    """Every short name and the dotted path it stands for (a group's name: its choice)."""
    types, _, choices = _schema()
    leaves = [path.rpartition(".")[2] for path in types if "." in path]
    aliases = {path: path for path in types if "." not in path}
    for path in types:
        group, _, leaf = path.rpartition(".")
        if group and leaves.count(leaf) == 1 and path not in choices.values():
            aliases[leaf] = path
    aliases.update(choices)
    return aliases


def tunable_settings() -> frozenset[str]:
    """The paths of the settings a built experiment can switch without a rebuild: those held
    in the controller's Context or the learning rule (docs/method.md §6)."""
    _, tunable, _ = _schema()
    return frozenset(path for path, is_tunable in tunable.items() if is_tunable)


MATRIX_SETTINGS = tuple(path for path, kind in _schema()[0].items()
                        if kind in (list[list[float]], list[list[float]] | None))


def resolve_setting(key: str) -> str:
    """The dotted path of setting ``key`` (a path or an alias).

    Raises:
        ScenarioError: no such setting.
    """
    types = _schema()[0]
    path = key if key in types else setting_aliases().get(key)
    if path is None:
        raise ScenarioError(f"unknown setting {key!r}")
    return path


@functools.cache
def _groups() -> frozenset[str]:
    return frozenset({path.partition(".")[0] for path in _schema()[0] if "." in path})


def _flatten(data: dict, where: str) -> dict[str, object]:
    """The settings of a mapping (paths, aliases or whole groups) by their dotted paths."""
    flat = {}
    for key, value in data.items():
        if key in _groups() and isinstance(value, dict):
            for inner, inner_value in value.items():
                path = f"{key}.{inner}"
                if path not in _schema()[0]:
                    raise ScenarioError(f"{where}: unknown setting {path!r}")
                flat[path] = inner_value
            continue
        try:
            flat[resolve_setting(key)] = value
        except ScenarioError as error:
            raise ScenarioError(f"{where}: {error}") from None
    return flat


def _plain(value):
    """``value`` as JSON-ready data: groups as dicts, enums as their values."""
    if dataclasses.is_dataclass(value):
        return {item.name: _plain(getattr(value, item.name))
                for item in dataclasses.fields(value)}
    if isinstance(value, SimulatorConfig):
        return {item.name: getattr(value, item.name) for item in value.__fields__}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, list):
        return [_plain(item) for item in value]
    return value


def _flatten_plain(config: dict) -> dict[str, object]:
    flat = {}
    for key, value in config.items():
        if key in _groups():
            flat.update({f"{key}.{inner}": item for inner, item in value.items()})
        else:
            flat[key] = value
    return flat


# Reading scenario and series files.

def scenario_names() -> list[str]:
    """The shipped scenarios and series."""
    return sorted(path.stem for path in SCENARIO_DIRECTORY.glob("*.yaml"))


def is_scenario_file(name: str) -> bool:
    """Whether ``name`` names a scenario file of the user's (a .yaml path), not a shipped
    scenario."""
    return name.endswith((".yaml", ".yml")) or "/" in name or os.sep in name


def scenario_label(name: str) -> str:
    """The scenario's name: a shipped one's, or a scenario file's stem."""
    return Path(name).stem if is_scenario_file(name) else name


def _scenario_path(name: str) -> Path:
    if is_scenario_file(name):
        path = Path(name)
        if not path.is_file():
            raise ScenarioError(f"scenario file {name} not found")
        return path
    path = SCENARIO_DIRECTORY / f"{name}.yaml"
    if not path.is_file():
        raise ScenarioError(f"unknown scenario {name!r}; known: {', '.join(scenario_names())} "
                            "(or give a scenario file, NAME.yaml)")
    return path


def _read(name: str) -> dict:
    return read_yaml_mapping(_scenario_path(name))


def _as_matrix_setting(key: str, value):
    if value is None:
        return None
    array = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if array is None or array.ndim > 2:
        raise ScenarioError(f"{key} must be a number, a list (the diagonal) or nested lists")
    if array.ndim == 0:
        raise ScenarioError(f"{key} as a scalar needs a size; give its diagonal as a list")
    if array.ndim == 1:
        array = np.diag(array)
    return array.tolist()


def _merged_settings(name: str, depth: int = 0) -> dict[str, object]:
    """The settings of scenario ``name`` over those of its ``base`` chain, by path."""
    if depth > 10:
        raise ScenarioError(f"scenario {name!r}: 'base' chain too deep")
    data = _read(name)
    if "series" in data:
        raise ScenarioError(f"{name!r} is a series; it has no settings of its own")
    base = data.pop("base", None)
    if base is not None and not isinstance(base, str):
        raise ScenarioError(f"scenario {name!r}: base must name a scenario or a scenario "
                            f"file, got {_shown(base)}")
    if base is not None and is_scenario_file(str(base)) and is_scenario_file(name):
        base = str(Path(name).parent / base)  # a file's base file: beside it
    merged = _merged_settings(str(base), depth + 1) if base is not None else {}
    merged.update(_flatten(data, f"scenario {name!r}"))
    merged["name"] = scenario_label(name)
    return merged


def parse_override(text: str) -> tuple[str, object]:
    """Parses one ``KEY=VALUE`` (KEY a dotted path or an alias, VALUE in YAML syntax).

    Returns:
        (KEY as given, the value).
    """
    key, separator, value = text.partition("=")
    key = key.strip()
    if not separator or not key:
        raise ScenarioError(f"--set takes KEY=VALUE, got {text!r}")
    if key not in _groups():
        resolve_setting(key)
    return key, parse_yaml_value(value, f"--set {key}={value[:80]}")


def _nested(flat: dict[str, object]) -> dict:
    nested = {}
    for path, value in flat.items():
        group, _, leaf = path.rpartition(".")
        (nested.setdefault(group, {}) if group else nested)[leaf] = value
    return nested


def load_scenario(name: str, overrides: dict | None = None) -> Scenario:
    """Loads a shipped scenario with ``overrides`` (setting -> value) applied and checked.

    Raises:
        ScenarioError: an unknown scenario or setting, or a value of the wrong type.
    """
    flat = _merged_settings(name)
    flat.update(_flatten(overrides or {}, "override"))
    types = _schema()[0]
    choices = {}
    for path in list(flat):
        kind = types[path]
        if typing.get_origin(kind) is dict and not isinstance(flat[path], dict):
            raise ScenarioError(f"{path} must be a mapping (KEY: VALUE, ...), got "
                                f"{flat[path]!r}")
        if path in MATRIX_SETTINGS:
            try:
                flat[path] = _as_matrix_setting(path, flat[path])
            except (TypeError, ValueError) as error:
                raise ScenarioError(f"bad value for {path}: {error}") from None
        elif isinstance(kind, type) and issubclass(kind, enum.Enum):
            try:
                choices[path] = _validation.choice(path, kind, flat.pop(path))
            except ValueError as error:
                raise ScenarioError(str(error)) from None
        elif kind in _SCALAR_WORDS and not _is_scalar(flat[path], kind):
            raise ScenarioError(f"{path} must be {_SCALAR_WORDS[kind]}, got "
                                f"{_shown(flat[path])}")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=yaml_dump(_nested(flat)))
    except (RuntimeError, ValueError, TypeError) as error:
        message = str(error).splitlines()[0]
        raise ScenarioError(f"scenario {name!r}: {message}") from None
    for path, member in choices.items():
        group, _, leaf = path.rpartition(".")
        setattr(getattr(scenario, group) if group else scenario, leaf, member)
    _check(scenario)
    return scenario


_SCALAR_WORDS = {int: "a whole number", float: "a number", bool: "true or false",
                 str: "text"}


def _is_scalar(value, kind: type) -> bool:
    """Whether ``value`` (as YAML gave it) is a ``kind`` setting's value: a bool is no
    number, a whole number is a number, and a number may come as text that reads as one
    (YAML 1.1 reads ``1e-9`` as text; Drake's typed loader reads it as the number)."""
    if kind is bool or isinstance(value, bool):
        return kind is bool and isinstance(value, bool)
    if kind is str:
        return isinstance(value, str)
    if isinstance(value, str):
        try:
            kind(value)
        except ValueError:
            return False
        return True
    return isinstance(value, int) if kind is int else isinstance(value, int | float)


def _shown(value) -> str:
    """A value as the user gave it, at most 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _non_finite(value) -> bool:
    if isinstance(value, list):
        return any(_non_finite(item) for item in value)
    return isinstance(value, float) and not math.isfinite(value)


def _check(scenario: Scenario) -> None:
    for key, value in scenario.settings().items():
        if _non_finite(value):  # summary.json, like any JSON, cannot hold them either
            raise ScenarioError(f"{key} must be finite, got {value}")
    if scenario.trials < 1:
        raise ScenarioError(f"trials must be >= 1, got {scenario.trials}")
    positive = {"t_final": scenario.t_final, "grid_step": scenario.grid_step,
                "simulator.accuracy": scenario.simulator.accuracy,
                "simulator.max_step_size": scenario.simulator.max_step_size,
                **{f"divergence.{key}": value
                   for key, value in dataclasses.asdict(scenario.divergence).items()}}
    for key, value in positive.items():
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{key} must be > 0, got {value}")
    if scenario.simulator.integration_scheme not in GetIntegrationSchemes():
        raise ScenarioError(f"simulator.integration_scheme must be one of "
                            f"{', '.join(GetIntegrationSchemes())}; got "
                            f"{scenario.simulator.integration_scheme!r}")
    scenario.model.source()
    scenario.model.controller_source()
    if scenario.grid_step > scenario.t_final:
        raise ScenarioError("grid_step must not exceed t_final")
    for key, value in (("controller.sample_period", scenario.controller.sample_period),
                       ("model.plant_time_step", scenario.model.plant_time_step),
                       ("motion.trajectory_duration", scenario.motion.trajectory_duration)):
        if not (math.isfinite(value) and value >= 0):
            raise ScenarioError(f"{key} must be >= 0, got {value}")
    if scenario.motion.trajectory_duration > scenario.t_final:
        raise ScenarioError("motion.trajectory_duration must not exceed t_final")
    _check_path(scenario.motion)
    _check_bench(scenario)
    _check_warm_start(scenario.controller)
    _check_step_counts(scenario)
    _check_wire(scenario.wire)


def _check_path(motion: MotionSettings) -> None:
    if not motion.path:
        return
    kinds = [kind.value for kind in PathKind]
    if motion.path not in kinds:
        raise ScenarioError(f"motion.path must be one of {', '.join(kinds)} (or empty), got "
                            f"{motion.path!r}")
    if motion.trajectory_duration <= 0:
        raise ScenarioError("motion.path needs motion.trajectory_duration > 0 (the time to "
                            "run it)")
    if not (math.isfinite(motion.path_knot_step) and motion.path_knot_step > 0):
        raise ScenarioError(f"motion.path_knot_step must be > 0, got {motion.path_knot_step}")
    if motion.path == PathKind.LINE and len(motion.target) != 3:
        raise ScenarioError("motion.path line needs motion.target (x, y, z)")
    if motion.path == PathKind.WAYPOINTS and not motion.waypoints:
        raise ScenarioError("motion.path waypoints needs motion.waypoints (points x, y, z)")


def _check_wire(wire: WireSettings) -> None:
    positive = ("status_period", "return_duration", "return_bandwidth",
                "rest_position_tolerance", "rest_velocity_tolerance", "return_timeout",
                "status_timeout", "watchdog_time")
    for key in positive:
        value = getattr(wire, key)
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"wire.{key} must be > 0, got {value}")
    for key in ("rest_time", "latency", "latency_jitter", "return_inertia_floor"):
        value = getattr(wire, key)
        if not (math.isfinite(value) and value >= 0):
            raise ScenarioError(f"wire.{key} must be >= 0, got {value}")
    for key in ("status_channel", "command_channel"):
        if not getattr(wire, key).strip():
            raise ScenarioError(f"wire.{key} must name a channel")
    if wire.status_channel == wire.command_channel:
        raise ScenarioError("wire.status_channel and wire.command_channel must differ")


# The most steps a trial may take at a fixed period or step bound: beyond it a trial runs
# for hours (a mistyped period), which a batch cannot tell from a hang.
MAX_STEPS_PER_TRIAL = 10**7
MIN_ACCURACY = 1e-12  # below it the integrator's steps shrink to rounding
MIN_REALTIME_RATE = 1e-3  # a paced trial slower than this takes hours to days


def _check_step_counts(scenario: Scenario) -> None:
    periods = {"controller.sample_period": scenario.controller.sample_period,
               "model.plant_time_step": scenario.model.plant_time_step,
               "simulator.max_step_size": scenario.simulator.max_step_size}
    if scenario.bench.irregular_sampling:
        periods["bench.sample_tick"] = scenario.bench.sample_tick
    for key, period in periods.items():
        if period > 0 and scenario.t_final / period > MAX_STEPS_PER_TRIAL:
            raise ScenarioError(
                f"{key} = {period:g} s gives {scenario.t_final / period:.3g} steps per "
                f"{scenario.t_final:g} s trial, more than {MAX_STEPS_PER_TRIAL:.0e}; "
                "raise it or shorten t_final")
    if scenario.simulator.accuracy < MIN_ACCURACY:
        raise ScenarioError(f"simulator.accuracy must be >= {MIN_ACCURACY:g}, got "
                            f"{scenario.simulator.accuracy:g}")
    rate = scenario.simulator.target_realtime_rate
    if rate != 0 and not rate >= MIN_REALTIME_RATE:
        raise ScenarioError(f"simulator.target_realtime_rate must be 0 (as fast as it can) "
                            f"or >= {MIN_REALTIME_RATE:g}, got {rate:g} (a trial of "
                            f"{scenario.t_final:g} s would take {scenario.t_final / rate:.3g} s)"
                            if rate > 0 else
                            f"simulator.target_realtime_rate must be 0 (as fast as it can) or "
                            f">= {MIN_REALTIME_RATE:g}, got {rate:g}")


def _check_warm_start(controller: ControllerSettings) -> None:
    if controller.warm_start and controller.kind is not ControllerKind.SDDRE:
        raise ScenarioError(f"controller.warm_start is the SDDRE controller's Riccati solve; "
                            f"controller.kind is {str(controller.kind)!r}")


def _check_bench(scenario: Scenario) -> None:
    bench, controller = scenario.bench, scenario.controller
    try:
        bench.effects()
        timing = bench.timing()
    except ValueError as error:
        raise ScenarioError(f"bench: {error}") from None
    if (bench.encoder_counts or timing is not None) and controller.sample_period == 0:
        raise ScenarioError("bench.encoder_counts and bench.irregular_sampling need a sampled "
                            "controller (controller.sample_period > 0)")
    if timing is None:
        return
    if controller.kind is not ControllerKind.SDDRE:
        raise ScenarioError("bench.irregular_sampling needs the SDDRE controller")
    nominal = timing.samples * controller.sample_period
    if abs(nominal - scenario.t_final) > 1e-9 * scenario.t_final:
        raise ScenarioError(f"under bench.irregular_sampling t_final must be samples x "
                            f"controller.sample_period = {nominal:g} s (the controller's "
                            f"nominal clock), got {scenario.t_final:g}")
    ticks = controller.sample_period / timing.tick
    if abs(ticks - round(ticks)) > 1e-9 * ticks:
        raise ScenarioError(f"controller.sample_period {controller.sample_period} is not a "
                            f"whole number of bench.sample_tick {timing.tick}")


def folder_name(label: str) -> str:
    """A variant's or a sweep point's label as a folder name (letters, digits, '.', '=',
    '-', '_')."""
    return re.sub(r"[^A-Za-z0-9.=_-]+", "_", label).strip("_")


_SERIES_KEYS = {"series", "description", "table", "variants", "parameter", "values"}
_VARIANT_KEYS = {"label", "base", "set"}


def _series(name: str) -> dict | None:
    """The series document ``name`` holds, checked (None if it is a scenario).

    Raises:
        ScenarioError: a series that is not one: unknown keys, no variants or values or
            both, a variant that is not a mapping with a label, labels that share a folder.
    """
    data = _read(name)
    if "series" not in data:
        return None
    where = f"series {name!r}"
    unknown = sorted(set(data) - _SERIES_KEYS)
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r} (a series has "
                            f"{', '.join(sorted(_SERIES_KEYS))})")
    if not isinstance(data["series"], str):
        raise ScenarioError(f"{where}: series must name the base scenario, got "
                            f"{_shown(data['series'])}")
    if ("variants" in data) == ("parameter" in data or "values" in data):
        raise ScenarioError(f"{where}: give either variants, or parameter and values")
    if "variants" in data:
        _check_variants(data["variants"], where)
    else:
        _check_values(data, where)
    return data


def _check_variants(variants, where: str) -> None:
    if not isinstance(variants, list) or not variants:
        raise ScenarioError(f"{where}: variants must be a list of at least one variant")
    folders = {}
    for number, item in enumerate(variants, 1):
        if not isinstance(item, dict):
            raise ScenarioError(f"{where}: variant {number} must be a mapping (label, base, "
                                f"set), got {_shown(item)}")
        unknown = sorted(set(item) - _VARIANT_KEYS)
        if unknown:
            raise ScenarioError(f"{where}: variant {number} has unknown key {unknown[0]!r} "
                                "(a variant has label, base, set)")
        label = item.get("label")
        if not isinstance(label, str) or not label.strip():
            raise ScenarioError(f"{where}: variant {number} needs a label (text)")
        if not isinstance(item.get("base", ""), str):
            raise ScenarioError(f"{where}: variant {label!r}: base must name a scenario")
        if not isinstance(item.get("set", {}), dict):
            raise ScenarioError(f"{where}: variant {label!r}: set must be a mapping of "
                                "settings")
        folder = folder_name(label)
        if folder in folders:
            raise ScenarioError(f"{where}: variants {folders[folder]!r} and {label!r} would "
                                f"share the folder {folder!r}; give them distinct labels")
        folders[folder] = label


def _check_values(data: dict, where: str) -> None:
    if not isinstance(data.get("parameter"), str):
        raise ScenarioError(f"{where}: parameter must name a setting")
    values = data.get("values")
    if not isinstance(values, list) or not values:
        raise ScenarioError(f"{where}: values must be a list of at least one value")
    if len({json.dumps(value, sort_keys=True) for value in values}) < len(values):
        raise ScenarioError(f"{where}: values repeat a value")


def series_parameter(name: str) -> tuple[str, list] | None:
    """(setting, values) of a one-parameter series (``parameter`` and ``values``), else None."""
    data = _series(name)
    if data is None or "parameter" not in data:
        return None
    key, _ = parse_override(f"{data['parameter']}=0")
    return key, list(data["values"])


def load_series_layout(name: str) -> str:
    """The table layout a series asks for: "trials" (default), "first_last", "learning"
    or "comparison" (``drake_sdre.results.markdown_table``)."""
    layout = (_series(name) or {}).get("table", "trials")
    if layout not in ("trials", "first_last", "learning", "comparison"):
        raise ScenarioError(f"series {name!r}: table must be 'trials', 'first_last', "
                            "'learning' or 'comparison'")
    return layout


def load_series(name: str) -> tuple[str, list[Variant]] | None:
    """Returns (default base scenario, variants) if ``name`` is a series, else None.

    A variant may name its own ``base`` scenario (a comparison across scenarios).

    Raises:
        ScenarioError: a series that is not one (``_series``).
    """
    data = _series(name)
    if data is None:
        return None
    base = data["series"]
    if "variants" in data:
        variants = [Variant(item["label"], item.get("base", base), dict(item.get("set", {})))
                    for item in data["variants"]]
    else:
        parameter = data["parameter"]
        variants = [Variant(f"{parameter}={value}", base, {parameter: value})
                    for value in data["values"]]
    return base, variants
