"""Scenarios loaded from the YAML files in drake_sdre/scenarios/ (or a path).

pydrake's yaml has no enum type, so choices are checked and converted here and every other
setting is loaded by pydrake's ``yaml_load_typed`` on top of the defaults. Scenario files,
``--set KEY=VALUE`` and ``--param`` accept a setting's path or its alias; a group may also
be given as a mapping. A scenario file may name another one as its ``base``. Values are
YAML; a matrix may be given as a flat list (its diagonal) or nested lists.
"""

import enum
import os
import typing
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load_typed

from drake_sdre.core import _validation
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.scenario_checks import _SCALAR_WORDS, _check, _is_scalar, _shown
from drake_sdre.experiments.settings import (
    MATRIX_SETTINGS,
    Scenario,
    _flatten,
    _groups,
    _schema,
    resolve_setting,
)
from drake_sdre.experiments.yaml_reading import parse_yaml_value, read_yaml_mapping

__all__ = [
    "SCENARIO_DIRECTORY",
    "is_scenario_file",
    "load_scenario",
    "parse_override",
    "scenario_label",
    "scenario_names",
]


SCENARIO_DIRECTORY = Path(str(resources.files("drake_sdre") / "scenarios"))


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
