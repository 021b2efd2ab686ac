"""What the command line does when something goes wrong: exit codes that tell the truth,
signals, a write that fails, a disk too small, two commands on one folder, damaged results.
Each runs the real command in a subprocess, as a user or a script would."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from child_signals import assert_keeps_the_finished_trials
from permissions import honouring_permissions, in_a_read_only_mount

from drake_sdre.core.errors import ScenarioError, StoreError
from drake_sdre.experiments.trials import KeptLogs, TrialHistory
from drake_sdre.results.store import output_lock, stored_failures

COMMAND = [sys.executable, "-m", "drake_sdre.apps.cli"]
OVERFLOWING_Q = "Q=[1e300,1e300,1e300,1e300,1e300,1e300]"  # no stabilizing Riccati solution


def cli(*arguments: str, timeout: float = 300, **options) -> subprocess.CompletedProcess:
    return subprocess.run([*COMMAND, *arguments], capture_output=True, text=True,
                          timeout=timeout, **options)


def assert_one_line_each(stderr: str) -> None:
    """Every line ours (``drake-sdre: ...``): no traceback, no Python warning."""
    lines = stderr.strip().splitlines()
    assert lines and all(line.startswith("drake-sdre: ") for line in lines), stderr
    assert "Traceback" not in stderr and "Warning:" not in stderr, stderr


def wait_for(condition, process: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_a_run_whose_trial_fails_exits_1_and_names_the_trial_and_its_record(tmp_path):
    out = tmp_path / "run"
    result = cli("run", "regulation", "--trials", "2", "--set", OVERFLOWING_Q, "--out",
                 str(out), "--quiet")
    assert result.returncode == 1, result.stderr
    assert_one_line_each(result.stderr)
    last = result.stderr.strip().splitlines()[-1]
    assert "trial 1: failed: SDDRE gain failed" in last
    assert str(out / "summary.json") in last
    trials = json.loads((out / "summary.json").read_text())["trials"]
    assert [trial["status"][:6] for trial in trials] == ["failed"]
    assert stored_failures(out) == [last.removeprefix("drake-sdre: ")]


def test_a_run_whose_trials_all_finish_exits_0(tmp_path):
    result = cli("run", "vp_pendulum", "--trials", "1", "--out", str(tmp_path / "run"),
                 "--quiet")
    assert result.returncode == 0, result.stderr
    assert stored_failures(tmp_path / "run") == []


@pytest.mark.parametrize(("number", "code"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_are_handled_like_ctrl_c(tmp_path, number, code):
    """No lock, no half-written file: the finished trials' store alone, named."""
    out = tmp_path / "run"
    process = subprocess.Popen([*COMMAND, "run", "regulation", "--trials", "30", "--out",
                                str(out), "--quiet"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    wait_for((out / ".run" / "trial-0001.npz").is_file, process)  # trial 1 of 30 stored
    process.send_signal(number)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == code, stderr
    assert f"interrupted ({signal.Signals(number).name})" in stderr
    assert_one_line_each(stderr)
    assert_keeps_the_finished_trials(out, stderr, at_least=1)


_SIGNAL_IN_A_FINALIZER = """
import os, signal, sys, weakref
from drake_sdre.apps import cli
from drake_sdre.results import plots
drawn = plots.write_trial_plots
class Thing:
    pass
def finalizer(reference):
    os.kill(os.getpid(), signal.SIGHUP)  # its handler runs here, inside the callback
    for _ in range(10000):
        pass
def draw_with_a_finalizer_running(*arguments, **options):
    thing = Thing()
    reference = weakref.ref(thing, finalizer)
    del thing
    drawn(*arguments, **options)
plots.write_trial_plots = draw_with_a_finalizer_running
sys.exit(cli.main(["run", "vp_pendulum", "--trials", "1", "--quiet", "--out", sys.argv[1]]))
"""


def test_a_signal_that_lands_in_a_finalizer_still_interrupts(tmp_path):
    """Python swallows an exception raised inside a weakref callback ("Exception ignored
    in ..."): a signal handled there would be lost and the run go on. It is sent again and
    interrupts the command as any other: exit 129, one line, its one trial kept."""
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-c", _SIGNAL_IN_A_FINALIZER, str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 128 + signal.SIGHUP, result.stderr
    assert_one_line_each(result.stderr)
    assert "interrupted (SIGHUP)" in result.stderr
    assert_keeps_the_finished_trials(out, result.stderr)
    assert len(list((out / ".run").glob("trial-*.npz"))) == 1  # stopped in its plots


def test_a_second_command_on_the_same_folder_refuses_naming_the_holder(tmp_path):
    out = tmp_path / "run"
    first = subprocess.Popen([*COMMAND, "run", "regulation", "--trials", "30", "--out",
                              str(out), "--quiet"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        wait_for((out / ".drake-sdre.lock").is_file, first)
        for second in (("run", "vp_pendulum", "--trials", "1"),
                       ("sweep", "vp_pendulum", "--param", "rho1=0,1", "--set", "trials=1")):
            result = cli(*second, "--out", str(out), timeout=120)
            assert result.returncode == 2, result.stderr
            assert_one_line_each(result.stderr)
            assert f"in use by another drake-sdre command (process {first.pid})" in \
                result.stderr
    finally:
        first.kill()  # SIGKILL: no clean-up runs, and the lock dies with the process
        first.communicate()
    with output_lock(out):
        pass
    assert not (out / ".drake-sdre.lock").exists()


def test_the_lock_refuses_in_the_same_process_too(tmp_path):
    with (output_lock(tmp_path),
          pytest.raises(ScenarioError, match=f"process {os.getpid()}"),
          output_lock(tmp_path)):
        pass


def _limit_file_size() -> None:
    """A file system that fills: any write past 64 kB fails (EFBIG; Python ignores
    SIGXFSZ)."""
    resource.setrlimit(resource.RLIMIT_FSIZE, (64_000, 64_000))


def test_a_write_that_fails_exits_1_and_leaves_nothing_half_written(tmp_path):
    out = tmp_path / "run"
    result = cli("run", "vp_pendulum", "--trials", "1", "--out", str(out), "--quiet",
                 preexec_fn=_limit_file_size)
    assert result.returncode == 1, result.stderr
    assert_one_line_each(result.stderr)
    assert f"cannot write the results to {out}" in result.stderr
    assert "File too large" in result.stderr
    assert sorted(path.name for path in out.iterdir()) == []


AS_A_USER = honouring_permissions()
needs_permissions = pytest.mark.skipif(
    AS_A_USER is None, reason="root that cannot drop CAP_DAC_OVERRIDE (no setpriv)")


@needs_permissions
def test_a_read_only_folder_is_refused_before_anything_runs(tmp_path):
    out = tmp_path / "run"
    out.mkdir(mode=0o555)
    try:
        result = subprocess.run([*AS_A_USER, *COMMAND, "run", "vp_pendulum", "--trials", "1",
                                 "--out", str(out)], capture_output=True, text=True,
                                timeout=300)
    finally:
        out.chmod(0o755)
    assert result.returncode == 2, result.stderr
    assert_one_line_each(result.stderr)
    assert f"the output folder {out} is not writable" in result.stderr
    assert "trial 1/1" not in result.stderr and list(out.iterdir()) == []  # no trial ran


def test_a_read_only_file_system_is_refused_before_anything_runs(tmp_path):
    mount = tmp_path / "mount"
    mount.mkdir()
    prefix = in_a_read_only_mount(str(mount))
    if prefix is None:
        pytest.skip("no private mount namespace here (unshare --mount refused)")
    result = subprocess.run([*prefix, *COMMAND, "run", "vp_pendulum", "--trials", "1",
                             "--out", str(mount / "run")], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 2, result.stderr
    assert_one_line_each(result.stderr)
    assert (f"cannot write results to {mount / 'run'}: {mount} is on a read-only file "
            "system") in result.stderr
    assert "trial 1/1" not in result.stderr  # no trial ran (no progress bar)


_TURNS_READ_ONLY = """
import os, sys
from drake_sdre.apps import cli
from drake_sdre.results import plots
drawn = plots.write_trial_plots
def draw_then_lock_the_folder(*arguments, **options):
    drawn(*arguments, **options)
    os.chmod(sys.argv[1], 0o555)  # as a remount read-only would, between plots and move
plots.write_trial_plots = draw_then_lock_the_folder
sys.exit(cli.main(["run", "vp_pendulum", "--trials", "1", "--quiet", "--out", sys.argv[1]]))
"""


@needs_permissions
def test_a_folder_that_turns_read_only_mid_write_keeps_the_run_before(tmp_path):
    out = tmp_path / "run"
    first = cli("run", "vp_pendulum", "--trials", "1", "--quiet", "--out", str(out))
    assert first.returncode == 0, first.stderr
    before = {path.name: path.read_bytes() for path in out.iterdir()}
    try:
        result = subprocess.run([*AS_A_USER, sys.executable, "-c", _TURNS_READ_ONLY,
                                 str(out)], capture_output=True, text=True, timeout=300)
        assert result.returncode == 1, result.stderr
        assert_one_line_each(result.stderr)
        assert f"cannot write the results to {out}" in result.stderr
        assert "Permission denied" in result.stderr
        left = [path for path in out.iterdir() if path.name.startswith(".incoming-")]
        assert len(left) == 1 and not any(left[0].iterdir())  # empty: its files removed
        assert f"refused the removal of the empty {left[0].name}" in result.stderr
        after = {path.name: path.read_bytes() for path in out.iterdir()
                 if path.is_file() and path.name != ".drake-sdre.lock"}
        assert after == before  # the run before, finished and untouched
    finally:
        out.chmod(0o755)


def test_a_run_that_will_not_fit_is_refused_before_its_folder_is_made(tmp_path):
    """Against the real file system's free space: one byte more than it has."""
    import shutil

    from drake_sdre.results.store import check_free_space

    out = tmp_path / "new" / "run"
    check_free_space(out, 1_000_000)
    with pytest.raises(ScenarioError, match="MB free and the run's results need up to"):
        check_free_space(out, shutil.disk_usage(tmp_path).free + 10**9)
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("kept", ["all", "first_last", "none"])
def test_the_space_a_run_asks_for_bounds_what_it_writes(tmp_path, kept):
    from drake_sdre.experiments.build import build_experiment
    from drake_sdre.experiments.scenario_loading import load_scenario
    from drake_sdre.results.store import write_results
    from drake_sdre.results.trial_store import TrialStore

    experiment = build_experiment(load_scenario("vp_pendulum", {"trials": 3}))
    store = TrialStore(tmp_path / "run")  # its trials stay on disk till the results are in
    history = experiment.run(resumed=store.begin(experiment.scenario, experiment.runner.grid,
                                                 resume=False), on_trial=store.save_trial)
    out = write_results(tmp_path / "run", experiment.scenario, history, kept=kept)
    written = sum(path.stat().st_size for path in out.rglob("*") if path.is_file())
    assert len(store.trial_files()) == 3
    stored = sum(path.stat().st_size for path in store.trial_files())
    assert stored <= experiment.results_bytes(KeptLogs.NONE) - 16_000_000
    assert written <= experiment.results_bytes(kept)
    history = (out / "history.npz").stat().st_size
    assert history <= experiment.results_bytes(kept) - 16_000_000 or kept == "none"


def _sweep(out, *extra: str) -> subprocess.CompletedProcess:
    return cli("sweep", "vp_pendulum", "--param", "rho1=0,1.5,3", "--set", "trials=1",
               "--out", str(out), "--quiet", *extra)


def test_a_resumed_sweep_reruns_damaged_half_written_and_failed_points(tmp_path):
    out = tmp_path / "store"
    assert _sweep(out).returncode == 0
    damaged, cut, failed = (out / name for name in ("rho1=0", "rho1=1.5", "rho1=3"))
    (damaged / "summary.json").write_text('{"trials": [')  # cut mid-write
    (cut / "summary.json").unlink()  # the run stopped between history.npz and summary.json
    (failed / "summary.json").unlink()
    (failed / "history.npz").unlink()
    (failed / "failed.json").write_text(json.dumps({"reason": "RiccatiError: earlier"}))
    untouched = {path: path.stat().st_mtime_ns for path in out.glob("*/*")}
    result = _sweep(out)
    assert result.returncode == 0, result.stderr
    assert_one_line_each(result.stderr)
    assert "point rho1=0: its stored results do not load" in result.stderr
    assert result.stderr.count("running it again") == 1
    for folder in (damaged, cut, failed):
        trials = json.loads((folder / "summary.json").read_text())["trials"]
        assert TrialHistory.load(folder / "history.npz").records[0].trial == trials[0]["trial"]
        assert not (folder / "failed.json").exists()
        assert (folder / "summary.json").stat().st_mtime_ns != untouched.get(
            folder / "summary.json")


def test_a_damaged_sweep_plan_is_refused_in_one_line(tmp_path):
    out = tmp_path / "store"
    out.mkdir()
    (out / "sweep.json").write_text("{not json")
    result = _sweep(out)
    assert result.returncode == 2, result.stderr
    assert_one_line_each(result.stderr)
    assert f"{out / 'sweep.json'}: does not load" in result.stderr


@pytest.mark.parametrize("damage", ["truncated", "empty", "not an archive", "missing"])
def test_loading_a_damaged_history_raises_one_error_naming_the_file(tmp_path, damage):
    path = tmp_path / "history.npz"
    history = TrialHistory(grid=np.linspace(0.0, 1.0, 5))
    history.save(path)
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "not an archive":
        path.write_text('{"trials": []}')
    else:
        path.unlink()
    with pytest.raises(StoreError, match=f"{path}: not a readable history"):
        TrialHistory.load(path)


def test_the_free_space_refusal_gives_its_figures_in_megabytes(tmp_path, monkeypatch):
    import shutil

    from drake_sdre.results import store as results

    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(results.shutil, "disk_usage",
                        lambda _: usage._replace(free=5_400_000))
    results.check_free_space(tmp_path / "run", 5_400_000)  # just fits
    with pytest.raises(ScenarioError) as refused:
        results.check_free_space(tmp_path / "run", 12_000_000)
    assert str(refused.value) == (f"{tmp_path / 'run'} has 5 MB free and the run's results "
                                  "need up to 12 MB; free some space or choose another --out")


def test_a_lock_file_replaced_as_it_is_opened_is_taken_anew(tmp_path, monkeypatch):
    """Its holder removed it and another made a new one between our open and our check:
    the descriptor kept is the new file's, and it holds the lock."""
    import fcntl
    import os

    from drake_sdre.results import store as results

    path = tmp_path / ".drake-sdre.lock"
    inodes, holders, real_open = [], [], os.open

    def open_then_replaced(name, flags, mode=0o777):
        descriptor = real_open(name, flags, mode)
        inodes.append(os.fstat(descriptor).st_ino)
        if len(inodes) == 1:
            os.unlink(name)
            holders.append(real_open(name, os.O_RDWR | os.O_CREAT, 0o644))  # a new file
        return descriptor

    monkeypatch.setattr(results.os, "open", open_then_replaced)
    descriptor = results._acquire(path, tmp_path)
    try:
        assert len(inodes) == 2 and inodes[0] != inodes[1]
        assert os.fstat(descriptor).st_ino == inodes[1] == os.stat(path).st_ino
        with pytest.raises(BlockingIOError):  # held: another descriptor cannot lock it
            fcntl.flock(holders[0], fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        os.close(descriptor)
        os.close(holders[0])


def test_a_store_error_met_while_the_exit_code_is_decided_is_one_line_and_exit_2(
        monkeypatch, capsys):
    from drake_sdre.apps import cli
    from drake_sdre.core.errors import StoreError

    def damaged(_):
        raise StoreError("out/summary.json: does not load (Expecting value)\nmore")

    monkeypatch.setattr(cli, "_report_failures", damaged)
    monkeypatch.setattr(cli, "_run", lambda arguments: cli._report_failures("out"))
    code = cli._command(cli._build_parser().parse_args(["run", "regulation"]))
    assert code == 2
    assert capsys.readouterr().err == ("drake-sdre: out/summary.json: does not load "
                                       "(Expecting value)\n")
