"""Scenario YAML read as settings, whatever the file holds (docs/method.md §10).

PyYAML's safe loader, stricter: keys are names (no number, bool, null or list as a key),
a key given twice in one mapping is refused, a document is at most ``MAX_BYTES`` long,
UTF-8, and at most ``MAX_NODES`` values with every alias expanded (an alias "bomb" of a
few lines would otherwise stand for 10^9 values), nested no deeper than Python reads.
Root keys that begin with "_" are dropped, as pydrake's ``yaml_load`` does, so that they
can hold anchors for the rest of the file. Every refusal is a ``ScenarioError`` of one
line that names the file and, where the parser gives it, the line and column.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from drake_sdre.core.errors import ScenarioError

__all__ = [
    "MAX_BYTES",
    "MAX_NODES",
    "parse_yaml_value",
    "read_yaml_mapping",
]

MAX_BYTES = 16 * 1024 * 1024  # settings, not data
MAX_NODES = 1_000_000  # values, aliases expanded


class _SettingsLoader(yaml.SafeLoader):
    """SafeLoader that refuses keys that are not names and keys given twice."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key, _ in node.value:
            if key.tag == "tag:yaml.org,2002:merge":  # "<<: *defaults"
                continue
            if not (isinstance(key, yaml.ScalarNode) and key.tag == "tag:yaml.org,2002:str"):
                raise yaml.constructor.ConstructorError(
                    None, None, f"a key must be a name, got {_shown(key)}", key.start_mark)
            if key.value in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"the key {key.value!r} is given twice", key.start_mark)
            seen.add(key.value)
        return super().construct_mapping(node, deep)


def _shown(node: yaml.Node) -> str:
    """A key node, as the user wrote it (short)."""
    if isinstance(node, yaml.ScalarNode):
        return repr(node.value[:40])
    return "a list" if isinstance(node, yaml.SequenceNode) else "a mapping"


def _problem(error: yaml.YAMLError, place: bool) -> str:
    """PyYAML's error in one line: what is wrong and, with ``place``, where."""
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    mark = getattr(error, "problem_mark", None)
    if not place or mark is None:
        return problem
    return f"{problem}, line {mark.line + 1}, column {mark.column + 1}"


def _check_size(value: object, where: str) -> None:
    """Refuses a value of more than MAX_NODES values, aliases expanded (counted up to the
    limit, so that the count itself stays cheap)."""
    pending, count = [value], 0
    while pending:
        item = pending.pop()
        count += 1
        if count > MAX_NODES:
            raise ScenarioError(f"{where} holds more than {MAX_NODES:,} values once its "
                                "aliases are expanded; a scenario holds settings, not data")
        if isinstance(item, dict):
            pending.extend(item.values())
        elif isinstance(item, list):
            pending.extend(item)


def _load(text: str, where: str, place: bool) -> object:
    """The document ``text`` of ``where``; ``place``: the refusal gives line and column."""
    try:
        value = yaml.load(text, Loader=_SettingsLoader)
    except yaml.YAMLError as error:
        raise ScenarioError(f"{where} is not valid YAML ({_problem(error, place)})") from None
    except RecursionError:
        raise ScenarioError(f"{where} is nested too deep to read") from None
    _check_size(value, where)
    return value


def read_yaml_mapping(path: Path) -> dict:
    """The mapping a scenario file holds (its root "_" keys dropped).

    Raises:
        ScenarioError: the file cannot be read, is too long, not UTF-8, not YAML, holds
            something else than a mapping of names, or too many values.
    """
    where = f"scenario file {path}"
    try:
        with open(path, "rb") as file:
            data = file.read(MAX_BYTES + 1)
    except OSError as error:
        raise ScenarioError(f"{where} cannot be read ({error.strerror})") from None
    if len(data) > MAX_BYTES:
        raise ScenarioError(f"{where} is longer than {MAX_BYTES // 2**20} MiB; a scenario "
                            "holds settings, not data")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioError(f"{where} is not UTF-8 text (byte 0x{data[error.start]:02x} at "
                            f"offset {error.start})") from None
    value = _load(text, where, place=True)
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} must hold a mapping")
    return {key: item for key, item in value.items() if not key.startswith("_")}


def parse_yaml_value(text: str, where: str) -> object:
    """One value in YAML syntax (``--set KEY=VALUE``'s), read as a scenario file's.

    Raises:
        ScenarioError: it is not valid YAML, or too large once its aliases are expanded.
    """
    return _load(f"value: {text}", where, place=False)["value"]
