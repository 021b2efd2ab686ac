"""Scenario YAML read as settings (drake_sdre.experiments.yaml_reading), each rule at its edge: what
it lets through exactly, and the one line of what it refuses."""

from __future__ import annotations

import re

import pytest

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.yaml_reading import (
    MAX_BYTES,
    MAX_NODES,
    parse_yaml_value,
    read_yaml_mapping,
)


def _refusal(path) -> str:
    """The one line ``read_yaml_mapping`` refuses ``path`` with."""
    with pytest.raises(ScenarioError) as raised:
        read_yaml_mapping(path)
    return str(raised.value)


def _file(tmp_path, content: str | bytes):
    path = tmp_path / "mine.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


def test_a_mapping_of_names_is_read_as_it_is_and_root_underscores_dropped(tmp_path):
    path = _file(tmp_path, "_defaults: &d {rho1: 2.0}\nbase: vp_pendulum\n"
                           "controller: {<<: *d, Q: [1, 2]}\nnested: {_kept: 1}\n")
    assert read_yaml_mapping(path) == {"base": "vp_pendulum",
                                       "controller": {"rho1": 2.0, "Q": [1, 2]},
                                       "nested": {"_kept": 1}}


@pytest.mark.parametrize(("content", "message"), [
    ("a: 1\na: 2\n", "the key 'a' is given twice, line 2, column 1"),
    ("a: {b: 1, b: 2}\n", "the key 'b' is given twice, line 1, column 11"),
    ("1: 2\n", "a key must be a name, got '1', line 1, column 1"),
    ("null: 2\n", "a key must be a name, got 'null', line 1, column 1"),
    ("? [a]\n: 1\n", "a key must be a name, got a list, line 1, column 3"),
    ("? {a: 1}\n: 1\n", "a key must be a name, got a mapping, line 1, column 3"),
    ("a: [1\n", "expected ',' or ']', but got '<stream end>', line 2, column 1"),
    (f"{'9' * 50}: 1\n", f"a key must be a name, got '{'9' * 40}', line 1, column 1"),
    ("a: \x07\n", "unacceptable character #x0007: special characters are not allowed"),
])
def test_a_document_that_is_not_settings_is_refused_with_its_place(tmp_path, content, message):
    path = _file(tmp_path, content)
    assert _refusal(path) == f"scenario file {path} is not valid YAML ({message})"


def test_a_key_merged_in_and_given_again_is_the_one_given(tmp_path):
    """YAML's merge: the keys given beside ``<<`` win; that is no key given twice."""
    path = _file(tmp_path, "_d: &d {a: 1, b: 2}\nm: {<<: *d, a: 3}\n")
    assert read_yaml_mapping(path) == {"m": {"a": 3, "b": 2}}


def _aliases(values: int) -> str:
    """A document of exactly ``values`` values with aliases expanded: the root mapping (1),
    an anchored list of ten (11), a list of its aliases (1 + 11 each) and a list of zeros
    (1 + 1 each)."""
    tens, ones = divmod(values - 14, 11)
    return ("_t: &t [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\nv: [" + ", ".join(["*t"] * tens)
            + "]\nw: [" + ", ".join(["0"] * ones) + "]\n")


def test_a_document_of_the_most_values_is_read_and_one_more_refused(tmp_path):
    """The count is of every value once the aliases are expanded, the root mapping and the
    root "_" keys among them (they are dropped after)."""
    loaded = read_yaml_mapping(_file(tmp_path, _aliases(MAX_NODES)))
    assert 14 + 11 * len(loaded["v"]) + len(loaded["w"]) == MAX_NODES
    with pytest.raises(ScenarioError, match=re.escape(
            f"holds more than {MAX_NODES:,} values once its aliases are expanded")):
        read_yaml_mapping(_file(tmp_path, _aliases(MAX_NODES + 1)))


def test_a_file_of_the_most_bytes_is_read_and_one_more_refused(tmp_path):
    head = "a: "
    path = _file(tmp_path, head + "x" * (MAX_BYTES - len(head)))
    assert len(read_yaml_mapping(path)["a"]) == MAX_BYTES - len(head)
    path = _file(tmp_path, head + "x" * (MAX_BYTES - len(head) + 1))
    assert _refusal(path) == (f"scenario file {path} is longer than 16 MiB; a scenario "
                              "holds settings, not data")


@pytest.mark.parametrize(("content", "message"), [
    (b"a: 1\nb: \xc3\x28\n", "is not UTF-8 text (byte 0xc3 at offset 8)"),
    (b"\xff", "is not UTF-8 text (byte 0xff at offset 0)"),
    (b"[" * 5000 + b"]" * 5000, "is nested too deep to read"),
    (b"- 1\n", "must hold a mapping"),
    (b"", "must hold a mapping"),
    (b"~\n", "must hold a mapping"),
])
def test_bytes_that_are_not_a_mapping_are_refused_by_name(tmp_path, content, message):
    path = _file(tmp_path, content)
    assert _refusal(path) == f"scenario file {path} {message}"


def test_a_file_that_cannot_be_read_is_named(tmp_path):
    assert _refusal(tmp_path) == f"scenario file {tmp_path} cannot be read (Is a directory)"


def test_a_value_is_read_as_a_files_is_without_a_place():
    assert parse_yaml_value("[1, 2.5, {a: b}]", "--set x") == [1, 2.5, {"a": "b"}]
    assert parse_yaml_value("", "--set x") is None
    with pytest.raises(ScenarioError) as raised:
        parse_yaml_value("{a: 1, a: 2}", "--set x")
    assert str(raised.value) == "--set x is not valid YAML (the key 'a' is given twice)"
    with pytest.raises(ScenarioError, match=re.escape("--set x holds more than")):
        parse_yaml_value("[" + ", ".join(["&a [" + "1, " * 999 + "1]"] + ["*a"] * 1000) + "]",
                         "--set x")
