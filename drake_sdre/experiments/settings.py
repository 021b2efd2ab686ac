"""The settings of a scenario: its typed groups, the choices, and the schema that names them.

A ``Scenario`` holds a few top-level settings (trials, t_final, the table grid) and one
group per concern: ``model``, ``motion``, ``controller``, ``r_law``, ``learning``,
``mismatch``, ``bench``, ``simulator`` (Drake's own SimulatorConfig), ``divergence`` and
``wire`` (``serve`` and ``sim-robot``, docs/method.md §14). Where a setting is also a
library parameter (rho1, the r law, the divergence bounds, the integrator), its default is
the library's, read from there. Choices are the library's enums.

A setting is named by its dotted path (``controller.rho1``, ``simulator.accuracy``). Every
name of a setting that appears once in the schema is also an alias for its path (``rho1``),
and a group's name stands for its choice (``controller: pd`` is ``controller.kind: pd``;
``learning`` is ``learning.rule``, ``r_law`` is ``r_law.law``).
"""

import dataclasses
import enum
import functools
import inspect
import typing
from dataclasses import field
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from drake_sdre.control.riccati import RiccatiForm
from drake_sdre.control.scaling_law import NormOption, RiccatiWeight, RLaw, RLawOptions
from drake_sdre.control.sddre_parameters import FactorRate, GainMode, SDDREParameters
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.trials import DivergenceBounds
from drake_sdre.learning.rules import PDTypeRule
from drake_sdre.model.kinematics import Elbow
from drake_sdre.model.model_loading import Actuation, ModelSource
from drake_sdre.model.sample_timing import SampleTiming
from drake_sdre.model.vp_hardware import BenchEffects, PivotFriction, RotorActuator

__all__ = [
    "MATRIX_SETTINGS",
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
    "Variant",
    "WireSettings",
    "resolve_setting",
    "setting_aliases",
    "tunable_settings",
]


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
    how to load it (``drake_sdre.model.model_loading.ModelSource``).

    Attributes:
        file: the simulated plant's model file (URDF, SDFormat, MJCF or model directives),
            a ``package://`` URL, or the name of a model shipped in drake_sdre/models
            (``drake_sdre.model.model_files``).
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
    (``drake_sdre.model.cartesian_path``; joints by Drake's InverseKinematics at knots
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
