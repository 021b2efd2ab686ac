"""A fuzzer of file-system and process faults under ``drake-sdre run``: a signal at a random
moment, a file system that fills at a random size, the output folder removed or made
read-only at a random moment, a file where the folder should be; into an empty place or
over a finished run.

Each example ends in one line (or none, on success) and loses nothing: the command
finishes its run, or it leaves the run before finished and untouched (or nothing, where
there was none), no staging folder and no temporary file (but the empty staging folder a
read-only folder refuses to give up, which the line names). The seed is fixed
(``derandomize``), so CI runs the same examples every time.

The read-only folder needs a command that honours permission bits
(``permissions.honouring_permissions``); where none is to be had, that fault is left out.
"""

from __future__ import annotations

import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from child_signals import with_ctrl_c
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from permissions import honouring_permissions

from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.results.store import stored_run_problem
from drake_sdre.results.trial_store import TrialStore

COMMAND = [sys.executable, "-m", "drake_sdre.apps.cli", "run", "vp_pendulum", "--trials", "2",
           "--quiet"]



AS_A_USER = honouring_permissions()

FAULTS = st.one_of(
    st.tuples(st.just("signal"), st.sampled_from([signal.SIGINT, signal.SIGTERM,
                                                  signal.SIGHUP]),
              st.floats(0.0, 4.0)),
    st.tuples(st.just("file size"), st.integers(20_000, 3_000_000)),
    st.tuples(st.just("vanish"), st.floats(0.0, 4.0)),
    st.tuples(st.just("file for folder"), st.sampled_from(["itself", "its parent"])),
    *([st.tuples(st.just("read-only"), st.floats(0.0, 5.0))] if AS_A_USER is not None
      else []),
)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    """A finished run of the same command, to be overwritten."""
    folder = tmp_path_factory.mktemp("before") / "run"
    result = subprocess.run([*COMMAND, "--out", str(folder)], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return folder


def _contents(folder: Path, left: tuple[str, ...] = ()) -> dict[str, bytes]:
    """The folder's files by name (but ``left``, the lock a read-only folder keeps, and the
    finished trials' store)."""
    return {path.name: path.read_bytes() for path in folder.iterdir()
            if path.name not in (*left, ".drake-sdre.lock", ".run")}


def _check_kept_trials(out: Path, line: str) -> None:
    """The finished trials a stopped run keeps load, one per trial in order, and the line
    says how many (or that there are none)."""
    store = TrialStore(out)
    files = store.trial_files()
    if files:
        assert f"keeps the {len(files)} finished trial" in line, line
        history = store.begin(load_scenario("vp_pendulum", {"trials": 2}),
                              np.zeros(1), resume=True)
        assert [record.trial for record in history.records] == list(
            range(1, len(files) + 1))
    else:
        assert "keeps the" not in line, line


def _wait_for_folder(process: subprocess.Popen, folder: Path) -> None:
    """Until the command has checked its input and made the folder (its handlers are set)."""
    deadline = time.monotonic() + 120
    while not (folder / ".drake-sdre.lock").exists() and process.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.02)


def _run_with(fault: tuple, out: Path) -> subprocess.CompletedProcess:
    kind = fault[0]
    if kind == "file for folder":
        out.parent.mkdir(parents=True, exist_ok=True)
        blocker = out.parent / "blocker"
        blocker.write_text("a file")
        target = blocker if fault[1] == "itself" else blocker / "run"
        return subprocess.run([*COMMAND, "--out", str(target)], capture_output=True,
                              text=True, timeout=300)
    if kind == "file size":
        def limit() -> None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fault[1], fault[1]))
        return subprocess.run([*COMMAND, "--out", str(out)], capture_output=True, text=True,
                              timeout=300, preexec_fn=limit)
    prefix = AS_A_USER if kind == "read-only" else []
    process = subprocess.Popen([*prefix, *COMMAND, "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=with_ctrl_c)
    try:
        _wait_for_folder(process, out)
        time.sleep(fault[-1])
        if process.poll() is None:
            if kind == "signal":
                process.send_signal(fault[1])
            elif kind == "read-only":
                out.chmod(0o555)
            else:
                shutil.rmtree(out, ignore_errors=True)
        stdout, stderr = process.communicate(timeout=300)
    finally:
        if process.poll() is None:
            process.kill()
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


EXPECTED = {"signal": "interrupted (SIG", "file size": "cannot write the results to",
            "vanish": "cannot write the results to",
            "read-only": "cannot write the results to",
            ("file for folder", "itself"): "it is an existing file; choose another --out",
            ("file for folder", "its parent"): "cannot create the output folder"}


@settings(max_examples=16, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(fault=FAULTS, over_a_finished_run=st.booleans())
def test_a_fault_ends_in_one_line_and_loses_nothing(fault, over_a_finished_run, finished_run):
    with tempfile.TemporaryDirectory() as place:
        out = Path(place) / "run"
        if over_a_finished_run:
            shutil.copytree(finished_run, out)
        before = _contents(out) if out.exists() else None
        try:
            result = _run_with(fault, out)
            _check_outcome(fault, out, before, result)
        finally:
            if out.is_dir():
                out.chmod(0o755)  # the clean-up of a read-only folder


def _check_outcome(fault: tuple, out: Path, before: dict[str, bytes] | None,
                   result: subprocess.CompletedProcess) -> None:
    lines = result.stderr.strip().splitlines()
    event(f"{fault[0]}, exit {result.returncode}")
    assert "Traceback" not in result.stderr, result.stderr
    assert all(line.startswith("drake-sdre: ") for line in lines), result.stderr
    kind = fault[0]
    finished = "results written to" in result.stdout
    if kind == "signal" and finished:  # the signal came as the finished command exited
        assert result.returncode in (0, 128 + fault[1], -fault[1]), result.stderr
        assert stored_run_problem(out) is None
        return
    if result.returncode == 0:
        assert kind != "file for folder"
        if kind == "vanish" and not (out / "summary.json").exists():
            return  # the fault removed the finished run after the command wrote it
        assert stored_run_problem(out) is None
        return
    allowed = {128 + fault[1]} if kind == "signal" else {
        "file size": {1}, "vanish": {1}, "read-only": {1}, "file for folder": {2}}[kind]
    assert result.returncode in allowed, result.stderr
    expected = EXPECTED[tuple(fault)] if kind == "file for folder" else EXPECTED[kind]
    assert len(lines) == 1 and expected in lines[0], result.stderr
    if not out.exists():
        assert kind == "vanish" or before is None
        return
    _check_kept_trials(out, lines[0])
    leftovers = tuple(path.name for path in out.iterdir()
                      if path.name.startswith(".incoming-") or ".tmp" in path.name)
    for name in leftovers:  # only a read-only folder's empty staging, named in the line
        assert kind == "read-only" and name in lines[0], result.stderr
        assert not any((out / name).iterdir())
    if before is not None and kind != "vanish":
        assert _contents(out, leftovers) == before  # the run before, untouched
    else:  # nothing of this run: no summary.json (the fault removed any run before)
        assert not (out / "summary.json").exists()
