"""A fuzzer over the command line: random settings and argv, never a traceback.

Every example runs ``drake-sdre run`` (or ``sweep``) in this process on the VP pendulum
with one trial of 0.125 s, after random ``--set KEY=VALUE`` for settings drawn from the
whole Scenario schema (wrong types, huge, tiny, zero, negative, NaN, inf, empty, lists,
nested lists, strings) and random extra argv tokens. It must exit 0, 1 (a trial that
failed, named in the last line and stored as failed) or 2, print no traceback, and on exit
2 write nothing. The seed and the example counts are fixed
(``derandomize``), so CI runs the same examples every time.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_sdre.apps.cli import main
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.settings import setting_aliases
from drake_sdre.results.store import stored_failures

SETTINGS = sorted(set(setting_aliases().values()))
SHORT_RUN = ["--set", "trials=1", "--set", "t_final=0.125", "--quiet"]

NUMBERS = st.sampled_from(["0", "-1", "1", "2", "0.5", "-0.5", "1e-300", "1e300", "-1e300",
                           "1e9", "1e-9", ".nan", ".inf", "-.inf", "3", "27", "0.0263671875"])
SCALARS = NUMBERS | st.sampled_from(["", "null", "true", "false", "abc", "'x'", "{}", "[]",
                                     "regulation", "sddre", "pd", "saturation", "literal",
                                     "package://drake_sdre/vp_pendulum.urdf", "/tmp",
                                     "[[1, 2], [3]]", "{a: 1}", "'[1'"])
VALUES = SCALARS | st.lists(NUMBERS, min_size=1, max_size=4).map(
    lambda items: "[" + ", ".join(items) + "]") | st.lists(
    st.lists(NUMBERS, min_size=1, max_size=2), min_size=1, max_size=2).map(
    lambda rows: "[" + ", ".join("[" + ", ".join(row) + "]" for row in rows) + "]")
DEFAULTS = load_scenario("vp_pendulum").settings()
FACTORS = st.sampled_from([0.0, -1.0, 1e-9, 1e-3, 0.5, 1.0, 2.0, 10.0, 1e3, 1e9])


def scaled(value, factor: float):
    """A setting's default, scaled (lists entry by entry), as YAML text."""
    if isinstance(value, bool) or not isinstance(value, int | float | list):
        return None
    if isinstance(value, list):
        return "[" + ", ".join(str(scaled(item, factor)) for item in value) + "]"
    result = value * factor
    return str(int(result)) if isinstance(value, int) and abs(result) < 1e12 else repr(
        float(result))


@st.composite
def setting_and_value(draw):
    """A setting and a value: its default scaled (most often), or any YAML value."""
    key = draw(st.sampled_from(SETTINGS))
    near = scaled(DEFAULTS.get(key), draw(FACTORS))
    if near is not None and draw(st.booleans()):
        return key, near
    return key, draw(VALUES)


EXTRA = st.lists(st.sampled_from(["--trials", "0", "-3", "x", "--logs", "bogus", "--bogus",
                                  "--set", "=", "KEY=", "--quiet", "--trials=2",
                                  "--logs=none"]), max_size=3)


def run_cli(argv: list[str]) -> tuple[int, str]:
    """Runs the command line in this process; returns (exit code, stdout + stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exit_:  # argparse's usage errors
            code = exit_.code
    return code, out.getvalue() + err.getvalue()


def check(argv_tail: list[str], command: list[str]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "out"
        code, output = run_cli([*command, *argv_tail, "--out", str(target)])
        assert code in (0, 1, 2), (code, output)
        assert "Traceback" not in output, output
        if code == 1:
            failures = stored_failures(target)
            assert failures and output.strip().splitlines()[-1].startswith(
                f"drake-sdre: {failures[0]}"), output
        if code == 2:
            assert not target.exists() or not any(target.iterdir()), (
                f"exit 2 wrote {sorted(p.name for p in target.iterdir())}")
            assert len(output.strip().splitlines()) == 1, output


def overrides(pairs) -> list[str]:
    return [token for key, value in pairs for token in ("--set", f"{key}={value}")]


@settings(max_examples=200, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(pairs=st.lists(setting_and_value(), min_size=1, max_size=3), extra=EXTRA)
def test_run_never_prints_a_traceback(pairs, extra):
    # The random settings come first, the short run last, so that it wins.
    check([*overrides(pairs), *extra, *SHORT_RUN], ["run", "vp_pendulum"])


@settings(max_examples=40, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(first=setting_and_value(), second=setting_and_value(),
       pairs=st.lists(setting_and_value(), max_size=2))
def test_sweep_never_prints_a_traceback(first, second, pairs):
    key, value = first
    check(["--param", f"{key}={value},{second[1]}", *overrides(pairs), *SHORT_RUN],
          ["sweep", "vp_pendulum"])
