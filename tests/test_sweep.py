"""Sweeps: planning, the retuned diagram, the results store, and faults with real processes."""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
from child_signals import with_ctrl_c

from drake_sdre.apps import sweep
from drake_sdre.apps.bench import batch_growth
from drake_sdre.apps.sweep import SweepPoint, parse_param, plan, run_point, run_sweep
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.trials import KeptLogs, TrialHistory
from drake_sdre.model.model_files import model_path


def test_parse_param_and_plan():
    assert parse_param("rho2_bar=0,0.5,8.16") == ("rho2_bar", [0, 0.5, 8.16])
    assert parse_param("Q=[1,2,3,4,5,6],[6,5,4,3,2,1]")[1] == [[1, 2, 3, 4, 5, 6],
                                                               [6, 5, 4, 3, 2, 1]]
    points = plan([("rho1", [0, 1.5]), ("t_final", [2, 4])])
    assert [p.point_id for p in points] == ["rho1=0__t_final=2", "rho1=0__t_final=4",
                                            "rho1=1.5__t_final=2", "rho1=1.5__t_final=4"]
    for text, message in (("rho1=", "empty value list"), ("rho1=1,,2", "empty value"),
                          ("rho1", "KEY=V1,V2"), ("gain=1,2", "unknown setting 'gain'")):
        with pytest.raises(ScenarioError, match=message):
            parse_param(text)
    with pytest.raises(ScenarioError, match="given twice"):
        plan([("rho1", [0]), ("rho1", [1])])


def test_a_retuned_diagram_gives_the_numbers_of_a_fresh_one():
    experiment = build_experiment(load_scenario("vp_pendulum", {"trials": 2, "rho1": 0.0}))
    experiment.run()
    tuned = load_scenario("vp_pendulum", {"trials": 2, "rho1": 1.5, "rho2_bar": 3.0,
                                          "beta_R": 0.2})
    assert experiment.can_retune(tuned)
    experiment.retune(tuned)
    retuned = experiment.run()
    fresh = build_experiment(tuned).run()
    for a, b in zip(retuned.data, fresh.data, strict=True):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.scaling, b.scaling)
    assert not experiment.can_retune(load_scenario("vp_pendulum", {"sample_period": 0.0}))


def floating_pendulum(folder: Path) -> Path:
    """The pendulum with its base let loose beside a second loose link: two floating
    bodies, which the loader does not weld (it welds a model's only floating root)."""
    text = model_path("vp_pendulum.urdf").read_text()
    start = text.index('<joint name="world_to_base"')
    loose = ('<link name="loose"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" '
             'ixy="0" ixz="0" iyz="0"/></inertial></link>')
    path = folder / "floating.urdf"
    path.write_text(text[:start] + loose + text[text.index("</joint>", start) + 8:])
    return path


def test_sweep_resumes_and_records_divergence(tmp_path):
    out = tmp_path / "store"
    params = [("max_abs_torque", [1.0, 1e4])]
    table = run_sweep("vp_pendulum", params, {"trials": 2}, out, quiet=True)
    diverged, good = table.splitlines()[2:]
    assert good.endswith("| ok |")
    assert "diverged at t = " in diverged and "|u| exceeded 1" in diverged
    finished = {name: (out / name / "history.npz").read_bytes()
                for name in finished_points(out)}
    assert len(finished) == 2  # a diverged trial is a result, recorded with its reason
    run_sweep("vp_pendulum", params, {"trials": 2}, out, quiet=True)  # resume: skip them
    for name, data in finished.items():
        assert (out / name / "history.npz").read_bytes() == data
    with pytest.raises(ScenarioError, match="holds another sweep"):
        run_sweep("vp_pendulum", params, {"trials": 3}, out, quiet=True)


def test_a_bad_point_is_refused_before_anything_runs(tmp_path):
    params = [("file", ["vp_pendulum.urdf", str(floating_pendulum(tmp_path))])]
    with pytest.raises(ScenarioError, match="floating base"):
        run_sweep("vp_pendulum", params, {"trials": 1}, tmp_path / "store", quiet=True)
    assert not (tmp_path / "store").exists()


@pytest.mark.parametrize("where", ["local", "dask"])
def test_a_point_that_raises_is_retried_then_recorded_as_failed(tmp_path, where):
    """The store's failure path, driven past the up-front checks (a point that raises
    while it runs: here the model fails to load in the worker)."""
    out = tmp_path / "store"
    points = [SweepPoint("bad", {"file": str(floating_pendulum(tmp_path))}),
              SweepPoint("good", {"trials": 1})]
    reports = []

    def report(point, status):
        reports.append((point.point_id, status))

    if where == "local":
        sweep._run_local("vp_pendulum", points, {"trials": 1}, out, report, KeptLogs.ALL)
    else:
        sweep._run_dask("vp_pendulum", points, {"trials": 1}, out, report, 1, None,
                        KeptLogs.ALL)
    statuses = dict(reports)
    assert len(reports) == 2  # one report a point: the retry's, not the first attempt's
    assert statuses["good"] == "ok" and statuses["bad"].startswith("failed: ScenarioError")
    assert "floating base" in json.loads((out / "bad" / "failed.json").read_text())["reason"]
    assert finished_points(out) == ["good"]


def test_a_point_that_fails_once_is_retried_and_ends_ok(tmp_path, monkeypatch):
    """A transient failure (the first attempt raises, the retry runs): the point ends
    finished with one "ok" report and no failure record."""
    attempts = []

    def flaky(*arguments, **options):
        attempts.append(1)
        if len(attempts) == 1:
            raise OSError("transient")
        return run_point(*arguments, **options)

    monkeypatch.setattr(sweep, "run_point", flaky)
    reports = []
    out = tmp_path / "store"
    sweep._run_local("vp_pendulum", [SweepPoint("flaky", {})], {"trials": 1}, out,
                     lambda point, status: reports.append((point.point_id, status)),
                     KeptLogs.NONE)
    assert reports == [("flaky", "ok")] and len(attempts) == 2
    assert finished_points(out) == ["flaky"] and not (out / "flaky" / "failed.json").exists()


def test_a_sweeps_plot_shows_millimetres_and_gaps():
    assert sweep._millimetre_value(2.5e-3) == pytest.approx(2.5)
    assert math.isnan(sweep._millimetre_value(None))


def sweep_command(out: Path, workers: int, values: str = "0,0.5,1,1.5,2,2.5"):
    return [sys.executable, "-m", "drake_sdre.apps.cli", "sweep", "vp_pendulum",
            "--param", f"rho1={values}", "--set", "trials=10", "--workers", str(workers),
            "--out", str(out)]


def wait_for_line(process: subprocess.Popen, needle: str, timeout: float = 240) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if needle in line:
            return
        if not line and process.poll() is not None:
            break
    raise AssertionError(f"no {needle!r} from the sweep")


def finished_points(out: Path) -> list[str]:
    return sorted(folder.name for folder in out.iterdir() if (folder / "summary.json").is_file())


@contextlib.contextmanager
def running(command):
    """A sweep in its own process, killed if the test leaves it running."""
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True,
                               stdout=subprocess.PIPE, preexec_fn=with_ctrl_c)
    try:
        yield process
    finally:
        if process.poll() is None:
            process.kill()


def test_killing_a_dask_worker_mid_sweep_loses_no_point(tmp_path):
    out = tmp_path / "store"
    with running(sweep_command(out, 2)) as process:
        wait_for_line(process, "[1/6]")
        workers = [child for child in psutil.Process(process.pid).children(recursive=True)
                   if "spawn" in " ".join(child.cmdline()) or "forkserver" in
                   " ".join(child.cmdline())]
        workers = [w for w in workers if "resource_tracker" not in " ".join(w.cmdline())]
        assert workers, "no worker process found"
        os.kill(workers[0].pid, signal.SIGKILL)
        assert process.wait(timeout=600) == 0, process.stderr.read()
    assert len(finished_points(out)) == 6


def test_an_interrupted_sweep_resumes_with_finished_points_untouched(tmp_path):
    out = tmp_path / "store"
    with running(sweep_command(out, 1)) as process:
        wait_for_line(process, "[2/6]")
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=120) == 130
    before = {name: ((out / name / "summary.json").read_bytes(),
                     (out / name / "history.npz").read_bytes())
              for name in finished_points(out)}
    assert 2 <= len(before) < 6
    result = subprocess.run(sweep_command(out, 1), capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert len(finished_points(out)) == 6
    for name, (summary, history) in before.items():
        assert (out / name / "summary.json").read_bytes() == summary
        assert (out / name / "history.npz").read_bytes() == history


def test_a_100_trial_batch_keeps_memory_flat():
    growth = batch_growth(100, "vp_pendulum")
    assert growth["rss_growth_mb"] < 50, growth


def test_a_sweep_on_an_existing_dask_cluster(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        table = run_sweep("vp_pendulum", [("rho1", [0.0, 1.5])], {"trials": 2},
                          tmp_path / "store", scheduler=cluster.scheduler_address, quiet=True)
        prefixes = cluster.scheduler.task_prefixes
        computed = prefixes["run_point"].all_durations["compute"] if "run_point" in prefixes else 0
    assert computed > 0  # the points ran on the cluster, not here (workers is 1)
    assert table.count("| ok |") == 2
    assert finished_points(tmp_path / "store") == ["rho1=0.0", "rho1=1.5"]


def test_a_dask_sweep_warns_of_the_literal_inertias_once_and_keeps_no_logs(tmp_path):
    out = tmp_path / "store"
    result = subprocess.run(
        [sys.executable, "-m", "drake_sdre.apps.cli", "sweep", "regulation", "--param",
         "rho1=1,2", "--set", "trials=2", "--set", "t_final=1", "--workers", "2",
         "--logs", "none", "--quiet", "--out", str(out)],
        capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stderr.count("non-physical spatial inertias") == 1
    for point in finished_points(out):
        history = TrialHistory.load(out / point / "history.npz")
        assert len(history.records) == 2 and history.trials_with_logs() == []


def free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_scheduler_lost_mid_sweep_ends_in_one_line_and_the_sweep_resumes(tmp_path):
    address = f"tcp://127.0.0.1:{free_port()}"
    module = [sys.executable, "-m"]
    scheduler = subprocess.Popen([*module, "distributed.cli.dask_scheduler", "--host",
                                  "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                                  "--no-dashboard"], stderr=subprocess.DEVNULL)
    worker = None
    try:
        time.sleep(3)
        worker = subprocess.Popen([*module, "distributed.cli.dask_worker", address,
                                   "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                  stderr=subprocess.DEVNULL,
                                  env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
        out = tmp_path / "store"
        command = [sys.executable, "-m", "drake_sdre.apps.cli", "sweep", "regulation", "--param",
                   "rho1=0,0.5,1,1.5,2,2.5", "--set", "trials=3", "--out", str(out)]
        with running([*command, "--scheduler", address]) as process:
            deadline = time.monotonic() + 240
            while len(finished_points(out) if out.is_dir() else []) < 1:
                assert process.poll() is None and time.monotonic() < deadline
                time.sleep(0.2)
            scheduler.kill()
            lost = time.monotonic()
            _, stderr = process.communicate(timeout=120)
        assert time.monotonic() - lost < 60
        assert process.returncode == 2, stderr
        assert "Traceback" not in stderr
        assert "lost the Dask scheduler" in stderr and "rerun the same command" in stderr
        kept = finished_points(out)
        assert 1 <= len(kept) < 6
        assert not any((out / point / "failed.json").exists() for point in os.listdir(out)
                       if (out / point).is_dir())
        resumed = subprocess.run(command, capture_output=True, text=True, timeout=600)
        assert resumed.returncode == 0, resumed.stderr
        assert len(finished_points(out)) == 6
    finally:
        for child in (scheduler, worker):
            if child is not None and child.poll() is None:
                for descendant in psutil.Process(child.pid).children(recursive=True):
                    descendant.kill()
                child.kill()
