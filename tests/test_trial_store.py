"""Every finished trial on disk as it finishes (drake_sdre.results.trial_store): the store itself,
a run resumed in the process, and ``drake-sdre run --resume`` after a SIGKILL, as a user
would meet it."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_sdre.core.errors import ScenarioError, StoreError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.trial_grid import results_bytes
from drake_sdre.results.trial_store import TrialStore

COMMAND = [sys.executable, "-m", "drake_sdre.apps.cli"]
SHORT_REGULATION = {"controller.sample_period": 0.002, "t_final": 0.2, "trials": 1}
TIMINGS = ("wall_time_s", "update_time_s")  # the machine's, not the run's numbers


def _numbers(record: dict) -> dict:
    """A trial's record without the seconds it took."""
    return {key: value for key, value in record.items() if key not in TIMINGS}


def _cli(*arguments: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([*COMMAND, *arguments], capture_output=True, text=True,
                          timeout=timeout)


def _one_line(stderr: str) -> str:
    """The refusal: one line of ours, after the scenario's own notes (the literal inertia
    table's), no traceback."""
    lines = [line for line in stderr.strip().splitlines()
             if "non-physical spatial inertias" not in line]
    assert len(lines) == 1 and lines[0].startswith("drake-sdre: "), stderr
    return lines[0]


def test_the_store_keeps_a_trial_and_refuses_what_it_cannot_carry_on(tmp_path):
    scenario = load_scenario("regulation", SHORT_REGULATION)
    experiment = build_experiment(scenario)
    history = experiment.run()
    store = TrialStore(tmp_path, "serve")
    grid = experiment.runner.grid
    assert not store.is_unfinished()
    assert store.begin(scenario, grid, resume=False).records == []
    assert store.is_unfinished()  # the plan alone: a crash in trial 1
    table = history.tables[0]
    store.save_trial(history.records[0], table, history.data[0], 2 * table,
                     {"latency_s": np.array([1e-4, 2e-4])})
    with pytest.raises(ScenarioError, match=re.escape(
            f"{tmp_path} holds an unfinished serve run (1 trial finished); give --resume")):
        store.begin(scenario, grid, resume=False)
    resumed_store = TrialStore(tmp_path, "serve")
    resumed = resumed_store.begin(scenario, grid, resume=True)
    assert [r.as_summary() for r in resumed.records] == [history.records[0].as_summary()]
    for name, value in history.data[0].arrays().items():
        np.testing.assert_array_equal(resumed.data[0].arrays()[name], value)
    np.testing.assert_array_equal(resumed.tables[0], table)
    np.testing.assert_array_equal(resumed.last_good_table, 2 * table)
    np.testing.assert_array_equal(resumed_store.cycles[0]["latency_s"], [1e-4, 2e-4])
    other = load_scenario("regulation", {**SHORT_REGULATION, "rho1": 2.0})
    with pytest.raises(ScenarioError, match=re.escape(
            "--resume: the stored run has controller.rho1 = 1.5, this one 2.0; resume with "
            "the same settings")):
        store.begin(other, grid, resume=True)
    more_trials = load_scenario("regulation", {**SHORT_REGULATION, "trials": 5})
    assert len(store.begin(more_trials, grid, resume=True).records) == 1
    plan = json.loads((tmp_path / ".serve" / "plan.json").read_text())
    assert (plan["command"], plan["scenario"]) == ("serve", "regulation")
    assert "trials" not in plan["settings"]
    store.finish()
    assert not (tmp_path / ".serve").exists()
    with pytest.raises(ScenarioError, match=re.escape(
            f"nothing to resume in {tmp_path} (no unfinished serve run); run without "
            "--resume")):
        store.begin(scenario, grid, resume=True)


def test_a_trial_of_no_rule_keeps_the_table_before_it(tmp_path):
    """A trial stored without a learned table (a robot's reflex): the run carries on with
    the last good table, the one before."""
    scenario = load_scenario("regulation", SHORT_REGULATION)
    experiment = build_experiment(scenario)
    history = experiment.run()
    store = TrialStore(tmp_path)
    store.begin(scenario, experiment.runner.grid, resume=False)
    first = history.records[0]
    store.save_trial(first, history.tables[0], history.data[0], 3 * history.tables[0] + 1)
    second = type(first).from_summary({**first.as_summary(), "trial": 2})
    store.save_trial(second, history.tables[0], history.data[0], None)
    resumed = TrialStore(tmp_path).begin(scenario, experiment.runner.grid, resume=True)
    assert [record.trial for record in resumed.records] == [1, 2]
    np.testing.assert_array_equal(resumed.last_good_table, 3 * history.tables[0] + 1)


def test_a_stored_trial_out_of_order_or_damaged_is_named(tmp_path):
    scenario = load_scenario("regulation", SHORT_REGULATION)
    experiment = build_experiment(scenario)
    history = experiment.run()
    grid = experiment.runner.grid
    store = TrialStore(tmp_path)
    store.begin(scenario, grid, resume=False)
    second = type(history.records[0]).from_summary({**history.records[0].as_summary(),
                                                     "trial": 2})
    store.save_trial(second, history.tables[0], history.data[0], history.tables[0])
    path = tmp_path / ".run" / "trial-0002.npz"
    with pytest.raises(StoreError, match=re.escape(
            f"{path}: holds trial 2 where trial 1 belongs; the stored run is incomplete")):
        TrialStore(tmp_path).begin(scenario, grid, resume=True)
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(StoreError, match=re.escape(f"{path}: not a readable trial (")) as raised:
        TrialStore(tmp_path).begin(scenario, grid, resume=True)
    assert str(raised.value).endswith("; remove it and the trials after it to resume from the "
                                      "one before")
    (tmp_path / ".run" / "plan.json").write_text("[1, 2]")
    with pytest.raises(StoreError, match=re.escape(
            f"{tmp_path / '.run' / 'plan.json'}: not a readable plan (")):
        TrialStore(tmp_path).begin(scenario, grid, resume=True)


RULES = {"E31": {},
         "pd_type": {"learning.rule": "pd_type", "learning.ilc_gain_P": [5, 5, 5],
                     "learning.ilc_gain_D": [1, 1, 1], "learning.q_filter_cutoff": 5.0},
         "norm_optimal": {"learning.rule": "norm_optimal"},
         "newton": {"learning.rule": "newton"}}


@pytest.mark.parametrize("rule", RULES)
def test_a_run_resumed_after_any_trial_equals_the_run_uninterrupted(tmp_path, rule):
    """Stopped after trial k (the store as a crash leaves it), resumed from the store in a
    new experiment: every trial's record (but its seconds), data and table equal the
    uninterrupted run's to 1e-12, whatever the rule (none keeps a memory of its own)."""
    settings = {**SHORT_REGULATION, **RULES[rule]}
    scenario = load_scenario("regulation", {**settings, "trials": 4})
    whole = build_experiment(scenario).run()
    for stopped_after in (1, 3):
        out = tmp_path / f"after-{stopped_after}"
        out.mkdir()
        first = build_experiment(load_scenario(
            "regulation", {**settings, "trials": stopped_after}))
        store = TrialStore(out)
        first.run(resumed=store.begin(first.scenario, first.runner.grid, resume=False),
                  on_trial=store.save_trial)
        assert len(store.trial_files()) == stopped_after
        again = build_experiment(scenario)
        store = TrialStore(out)
        resumed = again.run(resumed=store.begin(scenario, again.runner.grid, resume=True),
                            on_trial=store.save_trial)
        assert len(store.trial_files()) == 4
        assert ([_numbers(record.as_summary()) for record in resumed.records]
                == [_numbers(record.as_summary()) for record in whole.records])
        for ours, theirs in zip(resumed.tables, whole.tables, strict=True):
            np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(resumed.last_good_table, whole.last_good_table,
                                   rtol=1e-12, atol=1e-12)
        for ours, theirs in zip(resumed.data, whole.data, strict=True):
            for name, value in theirs.arrays().items():
                np.testing.assert_allclose(ours.arrays()[name], value, rtol=1e-12,
                                           atol=1e-12, err_msg=name)


def test_the_space_a_run_asks_for_covers_its_stored_trials():
    """Each stored trial holds its data (7 + 9 N + 2 N^2 signals), the table it ran with
    and the learned one, on every grid point, in float64."""
    trials, size, points = 30, 3, 101
    stored = trials * 8 * points * (7 + 9 * size + 2 * size * size + size)
    logged = trials * 8 * points * (7 + 9 * size + 2 * size * size)
    assert results_bytes(trials, size, points) == stored + logged + 16_000_000


def _stored_trials(out) -> int:
    return len(list((out / ".run").glob("trial-*.npz")))


def _kill_once_stored(arguments: list[str], folder, count: int) -> None:
    """Runs the command and SIGKILLs it (the OOM killer, a power cut) once ``folder``'s
    store holds ``count`` trials."""
    process = subprocess.Popen([*COMMAND, *arguments], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while _stored_trials(folder) < count:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()


def test_a_run_killed_mid_way_and_resumed_equals_the_run_uninterrupted(tmp_path):
    """SIGKILL (the OOM killer, a power cut) once trial 2 of 4 is stored: the folder keeps
    the finished trials, a new run there is refused, ``--resume`` with other settings is
    refused, and ``--resume`` ends in the uninterrupted run's summary and history."""
    settings = ["--set", "controller.sample_period=0.002", "--set", "t_final=0.5",
                "--trials", "4", "--quiet"]
    whole = tmp_path / "whole"
    result = _cli("run", "regulation", *settings, "--out", str(whole))
    assert result.returncode == 0, result.stderr
    out = tmp_path / "killed"
    _kill_once_stored(["run", "regulation", *settings, "--out", str(out)], out, 2)
    assert 2 <= _stored_trials(out) < 4 and not (out / "summary.json").exists()
    kept = _stored_trials(out)

    again = _cli("run", "regulation", *settings, "--out", str(out))
    assert again.returncode == 2
    assert _one_line(again.stderr) == (
        f"drake-sdre: {out} holds an unfinished run ({kept} trials finished); give "
        "--resume to carry on, or choose another --out")
    other = _cli("run", "regulation", *settings, "--set", "rho1=2.0", "--resume", "--out",
                 str(out))
    assert other.returncode == 2
    assert _one_line(other.stderr) == (
        "drake-sdre: --resume: the stored run has controller.rho1 = 1.5, this one 2.0; "
        "resume with the same settings")
    assert _stored_trials(out) == kept

    resumed = _cli("run", "regulation", *settings, "--resume", "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert not (out / ".run").exists()
    ours = json.loads((out / "summary.json").read_text())
    theirs = json.loads((whole / "summary.json").read_text())
    assert ([_numbers(trial) for trial in ours["trials"]]
            == [_numbers(trial) for trial in theirs["trials"]])
    with np.load(out / "history.npz") as mine, np.load(whole / "history.npz") as reference:
        assert sorted(mine.files) == sorted(reference.files)
        for name in reference.files:
            if reference[name].dtype.kind == "f":
                np.testing.assert_allclose(mine[name], reference[name], rtol=1e-12,
                                           atol=1e-12, err_msg=name)
    nothing = _cli("run", "regulation", *settings, "--resume", "--out", str(out))
    assert nothing.returncode == 2
    assert _one_line(nothing.stderr) == (
        f"drake-sdre: nothing to resume in {out} (no unfinished run); run without --resume")


SERIES = """series: regulation
variants:
  - {label: "first", set: {controller.sample_period: 0.002, t_final: 0.5, trials: 3}}
  - {label: "second", set: {controller.sample_period: 0.002, t_final: 0.5, trials: 3,
                            rho1: 2.0}}
  - {label: "third", set: {controller.sample_period: 0.002, t_final: 0.5, trials: 2,
                           rho1: 1.0}}
"""
LABELS = ("first", "second", "third")


def test_a_series_killed_in_its_second_variant_resumes_there(tmp_path):
    """The finished variant is kept as it is (not run again), the unfinished one carries on
    from its stored trials and the one not begun runs afresh: all end as in the series
    uninterrupted."""
    from drake_sdre.experiments.series import folder_name

    series = tmp_path / "two.yaml"
    series.write_text(SERIES)
    whole = tmp_path / "whole"
    result = _cli("run", str(series), "--quiet", "--out", str(whole))
    assert result.returncode == 0, result.stderr
    out = tmp_path / "killed"
    first, second = out / folder_name("first"), out / folder_name("second")
    _kill_once_stored(["run", str(series), "--quiet", "--out", str(out)], second, 1)
    finished = (first / "summary.json").read_bytes()
    assert not (second / "summary.json").exists()
    again = _cli("run", str(series), "--quiet", "--out", str(out))
    assert again.returncode == 2
    assert "holds an unfinished run" in _one_line(again.stderr)

    resumed = _cli("run", str(series), "--quiet", "--resume", "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    assert (first / "summary.json").read_bytes() == finished
    for label in LABELS:
        ours = json.loads((out / folder_name(label) / "summary.json").read_text())
        theirs = json.loads((whole / folder_name(label) / "summary.json").read_text())
        assert ([_numbers(trial) for trial in ours["trials"]]
                == [_numbers(trial) for trial in theirs["trials"]]), label
    rows = json.loads((out / "series.json").read_text())["rows"]
    assert [row["label"] for row in rows] == list(LABELS)
    assert ([row["final_ee_error_m"] for row in rows] == [
        row["final_ee_error_m"] for row in json.loads((whole / "series.json").read_text())["rows"]])


def _stored_run(out, trials: int, last_status: str | None = None):
    """``trials`` trials of the short regulation stored in ``out`` as a crash before the
    results leaves them (the last one's status replaced with ``last_status``)."""
    experiment = build_experiment(load_scenario("regulation", {**SHORT_REGULATION,
                                                               "trials": trials}))
    store = TrialStore(out)
    history = experiment.run(resumed=store.begin(experiment.scenario, experiment.runner.grid,
                                                 resume=False))
    for number, record in enumerate(history.records, 1):
        if number == trials and last_status is not None:
            record.status = last_status
        learned = None if record.status != "ok" else history.tables[min(number, trials - 1)]
        store.save_trial(record, history.tables[number - 1], history.data[number - 1],
                         learned)
    return history


@pytest.mark.parametrize(("stored", "asked", "last_status"), [
    (2, 2, None),  # every trial ended, the results not written
    (2, 4, "diverged at t = 0.1000 s: |v| exceeded 100"),  # the run ended at a failure
])
def test_a_resumed_run_whose_trials_all_ended_only_writes_them(tmp_path, stored, asked,
                                                               last_status):
    from drake_sdre.apps import study
    from drake_sdre.results.store import read_summary

    out = tmp_path / "run"
    out.mkdir()
    history = _stored_run(out, stored, last_status)
    study.run_named("regulation", {**SHORT_REGULATION, "trials": asked}, out, quiet=True,
                    resume=True)
    trials = read_summary(out)["trials"]
    assert [trial for trial in trials] == [record.as_summary() for record in history.records]
    assert not (out / ".run").exists()


def test_a_resumed_run_asking_fewer_trials_than_stored_is_refused(tmp_path):
    from drake_sdre.apps import study

    out = tmp_path / "run"
    out.mkdir()
    _stored_run(out, 2)
    with pytest.raises(ScenarioError) as raised:
        study.run_named("regulation", {**SHORT_REGULATION, "trials": 1}, out, quiet=True,
                        resume=True)
    assert str(raised.value) == (f"{out}: the stored run has 2 trials, more than the 1 asked "
                                 "for; resume with --trials 2 or more")
    assert len(TrialStore(out).trial_files()) == 2


def test_what_a_stopped_command_kept_is_counted_in_its_variants_folders_too(tmp_path):
    from drake_sdre.apps.cli import _kept_trials

    out = tmp_path / "out"
    assert _kept_trials(out, "run") == f"no trial finished; {out} is as it was"
    for folder, names in ((out / ".run", ["trial-0001.npz"]),
                          (out / "b" / ".run", ["trial-0001.npz", "trial-0002.npz"]),
                          (out / "c" / ".serve", ["trial-0001.npz"])):
        folder.mkdir(parents=True)
        for name in names:
            (folder / name).write_bytes(b"")
    assert _kept_trials(out, "run") == (f"{out} keeps the 3 finished trials; --resume "
                                        "carries on")
    assert _kept_trials(out, "serve") == (f"{out} keeps the 1 finished trial; --resume "
                                          "carries on")
