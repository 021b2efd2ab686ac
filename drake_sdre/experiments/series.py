"""Series files: a scenario (``series``) and its variants, each a set of overrides that
``run`` executes one after another, or one parameter and its values; and the folder each
variant's results go to.
"""

import json
import re

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.scenario_checks import _shown
from drake_sdre.experiments.scenario_loading import _read, parse_override
from drake_sdre.experiments.settings import Variant

__all__ = [
    "folder_name",
    "load_series",
    "load_series_layout",
    "series_parameter",
]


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
    or "comparison" (``drake_sdre.results.tables.markdown_table``)."""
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
