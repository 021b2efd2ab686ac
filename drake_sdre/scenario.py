"""Scenarios: typed settings loaded from the YAML files in drake_sdre/scenarios/.

A scenario file holds settings of ``Scenario`` (loaded with pydrake's yaml_load_typed),
optionally on top of another scenario named by ``base``. A *series* file instead names a
scenario (``series``) and a list of variants, each a set of overrides; ``run`` executes
them one after another. ``--set KEY=VALUE`` overrides take YAML values; a matrix may be
given as a flat list (its diagonal), a scalar (times the identity) or nested lists.
"""


import dataclasses
import math
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from drake_sdre.errors import ScenarioError
from drake_sdre.model_files import MODELS_DIRECTORY

__all__ = [
    "MATRIX_KEYS",
    "SCENARIO_DIRECTORY",
    "Scenario",
    "ScenarioError",
    "Variant",
    "load_scenario",
    "load_series",
    "load_series_layout",
    "parse_override",
    "scenario_names",
    "series_parameter",
]

SCENARIO_DIRECTORY = Path(str(resources.files("drake_sdre") / "scenarios"))
MATRIX_KEYS = ("Q", "F", "R0", "Kp", "Kd", "ilc_gain_P", "ilc_gain_D")


@dataclasses.dataclass
class Scenario:
    """Every setting of a run; SI units. Names follow docs/method.md §12.

    Matrices are nested lists (flat lists are expanded to diagonals on loading).
    ``F`` None means F = F_over_Q * Q; ``r0`` None means 1.1 ||R0||_2; ``rho2_bar`` None
    means (27/4) r0^2 (the source's suggestion). ``trajectory_duration`` > 0 makes the
    desired state the Cartesian line from ``start`` to ``target`` in that time (tracking);
    0 a constant target (regulation).
    """

    name: str = ""
    description: str = ""
    urdf: str = "spherical_3dof.urdf"
    literal_inertias: bool = True
    trials: int = 30
    t_final: float = 4.0
    grid_step: float = 1e-3
    start: list[float] = dataclasses.field(default_factory=list)
    target: list[float] = dataclasses.field(default_factory=list)
    initial_position: list[float] = dataclasses.field(default_factory=list)
    target_position: list[float] = dataclasses.field(default_factory=list)
    elbow: str = "elbow_up"
    trajectory_duration: float = 0.0
    pendulum_com_distance: float | None = None
    controller: str = "sddre"
    gain_mode: str = "sddre"
    Q: list[list[float]] = dataclasses.field(default_factory=list)
    F: list[list[float]] | None = None
    F_over_Q: float = 5.0
    R0: list[list[float]] = dataclasses.field(default_factory=list)
    r0: float | None = None
    rho1: float = 1.5
    rho2_bar: float | None = None
    r_law: str = "saturation"
    r_max_over_r0: float = 2.0
    eigenvalue_floor: float = 1e-2
    time_to_go_floor: float = 0.2
    norm: str = "spectral"
    riccati_weight: str = "current"
    derivative_time_constant: float = 5e-3
    Kp: list[list[float]] = dataclasses.field(default_factory=list)
    Kd: list[list[float]] = dataclasses.field(default_factory=list)
    learning: str = "regulation"
    beta_R: float = 0.3
    alpha_L: float = 0.01
    beta_T: float = 0.5
    position_only_correction: bool = False
    ilc_gain_P: list[list[float]] = dataclasses.field(default_factory=list)
    ilc_gain_D: list[list[float]] = dataclasses.field(default_factory=list)
    lookahead_samples: int = 0
    q_filter_cutoff: float = 0.0
    plant_payload_mass: float | None = None
    controller_payload_mass: float | None = None
    plant_damping: float | None = None
    controller_damping: float | None = None
    sample_period: float = 0.0
    accuracy: float = 1e-4
    max_abs_velocity: float = 100.0
    max_abs_torque: float = 1e4
    max_scaling: float = 1e6

    def urdf_path(self) -> Path:
        """The URDF: ``urdf`` itself if that file exists, else the shipped model of that name."""
        path = Path(self.urdf)
        return path if path.is_file() else MODELS_DIRECTORY / self.urdf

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

    def as_config(self) -> dict:
        """Every resolved setting, JSON-ready (for summary.json)."""
        config = dataclasses.asdict(self)
        config.update(r0=self.resolved_r0(), rho2_bar=self.resolved_rho2_bar(),
                      F=self.resolved_final_weight().tolist())
        return config


@dataclasses.dataclass
class Variant:
    """One run of a series: a label, its base scenario and the overrides it applies."""

    label: str
    base: str
    overrides: dict


def scenario_names() -> list[str]:
    """The shipped scenarios and series."""
    return sorted(path.stem for path in SCENARIO_DIRECTORY.glob("*.yaml"))


def _read(name: str) -> dict:
    path = SCENARIO_DIRECTORY / f"{name}.yaml"
    if not path.is_file():
        raise ScenarioError(f"unknown scenario {name!r}; known: {', '.join(scenario_names())}")
    try:
        data = yaml_load(filename=str(path))
    except RuntimeError as error:
        raise ScenarioError(f"scenario file {path} is not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file {path} must hold a mapping")
    return data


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


def _normalize(data: dict) -> dict:
    data = dict(data)
    for key in MATRIX_KEYS:
        if key in data:
            try:
                data[key] = _as_matrix_setting(key, data[key])
            except (TypeError, ValueError) as error:
                raise ScenarioError(f"bad value for {key}: {error}") from None
    return data


def _merged_settings(name: str, depth: int = 0) -> dict:
    if depth > 10:
        raise ScenarioError(f"scenario {name!r}: 'base' chain too deep")
    data = _read(name)
    if "series" in data:
        raise ScenarioError(f"{name!r} is a series; it has no settings of its own")
    base = data.pop("base", None)
    merged = _merged_settings(base, depth + 1) if base is not None else {}
    merged.update(data)
    merged["name"] = name
    return merged


def parse_override(text: str) -> tuple[str, object]:
    """Parses one ``KEY=VALUE`` (VALUE in YAML syntax)."""
    key, separator, value = text.partition("=")
    key = key.strip()
    if not separator or not key:
        raise ScenarioError(f"--set takes KEY=VALUE, got {text!r}")
    known = {field.name for field in dataclasses.fields(Scenario)}
    if key not in known:
        raise ScenarioError(f"unknown setting {key!r}")
    try:
        return key, yaml_load(data=f"value: {value}")["value"]
    except Exception as error:  # the YAML parser's own error types
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ScenarioError(f"bad YAML value for {key}: {value!r} ({reason})") from None


def load_scenario(name: str, overrides: dict | None = None) -> Scenario:
    """Loads a shipped scenario with ``overrides`` (setting -> value) applied and checked.

    Raises:
        ScenarioError: an unknown scenario or setting, or a value of the wrong type.
    """
    data = _merged_settings(name)
    data.update(overrides or {})
    data = _normalize(data)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=yaml_dump(data))
    except (RuntimeError, ValueError, TypeError) as error:
        message = str(error).splitlines()[0]
        raise ScenarioError(f"scenario {name!r}: {message}") from None
    _check(scenario)
    return scenario


def _check(scenario: Scenario) -> None:
    if scenario.trials < 1:
        raise ScenarioError(f"trials must be >= 1, got {scenario.trials}")
    for key in ("t_final", "grid_step", "accuracy", "max_abs_velocity", "max_abs_torque",
                "max_scaling"):
        value = getattr(scenario, key)
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{key} must be > 0, got {value}")
    if not scenario.urdf_path().is_file():
        raise ScenarioError(f"URDF not found: {scenario.urdf} (neither a file nor a model in "
                            f"{MODELS_DIRECTORY})")
    if scenario.grid_step > scenario.t_final:
        raise ScenarioError("grid_step must not exceed t_final")
    for key in ("sample_period", "trajectory_duration"):
        value = getattr(scenario, key)
        if not (math.isfinite(value) and value >= 0):
            raise ScenarioError(f"{key} must be >= 0, got {value}")
    if scenario.trajectory_duration > scenario.t_final:
        raise ScenarioError("trajectory_duration must not exceed t_final")
    choices = {"controller": ("sddre", "pd"), "gain_mode": ("sddre", "sdre"),
               "learning": ("regulation", "tracking", "pd_type", "none"),
               "elbow": ("elbow_up", "elbow_down")}
    for key, allowed in choices.items():
        if getattr(scenario, key) not in allowed:
            raise ScenarioError(f"{key} must be one of {allowed}, got {getattr(scenario, key)!r}")


def series_parameter(name: str) -> tuple[str, list] | None:
    """(setting, values) of a one-parameter series (``parameter`` and ``values``), else None."""
    data = _read(name)
    if "series" not in data or "parameter" not in data:
        return None
    key, _ = parse_override(f"{data['parameter']}=0")
    return key, list(data["values"])


def load_series_layout(name: str) -> str:
    """The table layout a series asks for: "trials" (default) or "first_last"."""
    layout = _read(name).get("table", "trials")
    if layout not in ("trials", "first_last"):
        raise ScenarioError(f"series {name!r}: table must be 'trials' or 'first_last'")
    return layout


def load_series(name: str) -> tuple[str, list[Variant]] | None:
    """Returns (default base scenario, variants) if ``name`` is a series, else None.

    A variant may name its own ``base`` scenario (a comparison across scenarios).
    """
    data = _read(name)
    if "series" not in data:
        return None
    base = data["series"]
    if "variants" in data:
        variants = [Variant(str(item["label"]), str(item.get("base", base)),
                            dict(item.get("set", {}))) for item in data["variants"]]
    else:
        parameter = data["parameter"]
        variants = [Variant(f"{parameter}={value}", base, {parameter: value})
                    for value in data["values"]]
    return base, variants
