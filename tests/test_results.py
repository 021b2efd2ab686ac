"""The results tables: small errors keep their digits, convergence is judged as §11 f says."""

from __future__ import annotations

import io
import json
import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from drake_sdre.apps.progress import ProgressBar
from drake_sdre.core.errors import StoreError
from drake_sdre.experiments.trials import TrialHistory, TrialRecord
from drake_sdre.results.store import (
    atomic_write,
    is_finished,
    read_failure,
    read_summary,
    read_sweep_plan,
    store_failure,
    store_run,
    stored_failures,
    stored_run_problem,
)
from drake_sdre.results.tables import falls_every_trial, markdown_table, millimetres, table_row


@pytest.mark.parametrize(("metres", "text"), [
    (0.02382002, "23.820"), (0.001, "1.000"), (2.77e-4, "0.277"), (5.387e-6, "0.00539"),
    (5.0e-6, "0.00500"), (2.7e-16, "2.70e-13"), (None, "—"), (math.nan, "—"),
    (math.inf, "—")])
def test_millimetres(metres, text):
    assert millimetres(metres) == text


def _history(errors: list[float], statuses: list[str] | None = None) -> TrialHistory:
    statuses = statuses or ["ok"] * len(errors)
    records = [TrialRecord(trial=i + 1, status=status, final_ee_error_m=error,
                           final_joint_error=error, final_velocity_error=0.0,
                           rms_ee_error_m=None, max_ee_error_m=None, max_abs_torque=[1.0],
                           max_scaling=2.2, scaling_saturation_time_s=1.866 if i == 0 else 2.0,
                           evaluations=None, wall_time_s=1.0)
               for i, (error, status) in enumerate(zip(errors, statuses, strict=True))]
    return TrialHistory(grid=np.linspace(0, 1, 3), records=records)


@pytest.mark.parametrize(("errors", "statuses", "falls"), [
    ([3e-3, 2e-3, 1e-3], None, True),
    ([3e-3, 2e-3, 2e-3], None, False),  # not strictly below: a stall is not convergence
    ([3e-3, 4e-3, 1e-3], None, False),
    ([3e-3, 2e-3], ["ok", "diverged at t = 1 s"], False),
    ([3e-3], None, None)])
def test_falls_every_trial(errors, statuses, falls):
    assert falls_every_trial(statuses or ["ok"] * len(errors), errors) is falls


def test_trials_table_shows_convergence_and_first_saturation():
    row = table_row("saturation 2 r0", _history([3e-3, 2e-3, 5.4e-6]))
    line = markdown_table([row]).splitlines()[2]
    cells = [cell.strip() for cell in line.strip("|").split("|")]
    assert cells[0] == "saturation 2 r0"
    assert cells[1:4] == ["3.000", "2.000", "—"]  # trials 1, 2; trial 5 did not run
    assert cells[7:9] == ["yes", "1.866"]


def _record(trial: int, status: str, error: float, rms: float | None, max_r: float,
            wall: float, saturation: float | None = None) -> TrialRecord:
    return TrialRecord(trial=trial, status=status, final_ee_error_m=error,
                       final_joint_error=error, final_velocity_error=0.0, rms_ee_error_m=rms,
                       max_ee_error_m=rms, max_abs_torque=[1.0], max_scaling=max_r,
                       scaling_saturation_time_s=saturation, evaluations=None,
                       wall_time_s=wall)


def test_a_table_row_holds_its_trials_figures():
    records = [_record(1, "ok", 3e-3, 4e-3, 2.2, 1.0, saturation=1.5),
               _record(2, "diverged at t = 1 s", 2e-3, 5e-3, 3.1, 2.0),
               _record(3, "failed: RiccatiError", 1e-3, 6e-3, 2.5, 6.0)]
    row = table_row("x", TrialHistory(grid=np.linspace(0, 1, 3), records=records))
    assert row["final_ee_error_m"] == {"1": 3e-3, "2": None, "5": None, "10": None,
                                       "20": None, "30": None}  # a failed trial has none
    assert (row["first_final_ee_error_m"], row["last_final_ee_error_m"]) == (3e-3, None)
    assert (row["first_rms_ee_error_m"], row["last_rms_ee_error_m"]) == (4e-3, 6e-3)
    assert row["first_saturation_time_s"] == 1.5 and row["max_scaling"] == 3.1
    assert row["wall_time_per_trial_s"] == pytest.approx(3.0)
    assert (row["trials_run"], row["status"]) == (3, "diverged at t = 1 s")
    assert row["falls_every_trial"] is False


def test_a_pd_row_has_no_r():
    """A PD run's records carry no r (summary.json writes NaN as null)."""
    trials = [_record(t, "ok", e, None, math.nan, 1.0).as_summary()
              for t, e in ((1, 3e-3), (2, 1e-3))]
    row = table_row("pd", trials)
    assert row["max_scaling"] is None and row["falls_every_trial"] is True
    cells = [cell.strip() for cell in markdown_table([row]).splitlines()[2].strip("|").split("|")]
    assert cells[-3:] == ["—", "1.00", "ok"]  # max r, s/trial, status


def test_a_sweep_table_puts_the_swept_settings_first_and_shows_unfinished_points():
    row = {**table_row("rho2_bar=0", _history([3e-3, 1e-3])), "rho2_bar": 0}
    missing = {"label": "rho2_bar=50", "status": "failed: ValueError: bad", "rho2_bar": 50}
    lines = markdown_table([row, missing], "first_last", keys=["rho2_bar"]).splitlines()
    assert lines[0].startswith("| rho2_bar | trials | final, first | final, last |")
    assert lines[2].startswith("| 0 | 2 | 3.000 | 1.000 |")
    assert lines[3] == "| 50 | " + "— | " * 8 + "failed: ValueError: bad |"


def test_the_learning_table_reads_each_runs_measure_and_its_first_learned_trial():
    """Regulation is judged by its final error, tracking by its largest error over the
    trial; the first trial below 0.01 mm (a bench: below one encoder count, 0.63 mrad for
    10000 counts), the mean seconds an update took."""
    regulation = _history([3e-3, 2e-5, 9e-6, 1e-6])
    for record, seconds in zip(regulation.records, (4.0, 2.0, 3.0, None), strict=True):
        record.update_time_s = seconds
    tracking = [_record(t, "ok", 1e-7, rms, 0.2, 6.0).as_summary() for t, rms in
                ((1, 8e-3), (2, 2e-4), (3, 1.5e-5), (4, 2e-5))]
    bench = _history([1.6e-3, 5e-4, 2e-4])
    for record, angle in zip(bench.records, (5.6e-3, 7e-4, 5e-4), strict=True):
        record.final_joint_error = angle
    rows = [table_row("regulation", regulation), table_row("tracking", tracking),
            table_row("bench", bench, encoder_counts=10000)]
    assert [row["first_learned_trial"] for row in rows] == [3, None, 3]
    assert rows[0]["update_time_s"] == pytest.approx(3.0) and rows[1]["update_time_s"] is None
    assert rows[1]["learning_errors_m"]["3"] == 1.5e-5  # max over the trial, not final
    assert rows[1]["learning_falls_every_trial"] is False and rows[1]["falls_every_trial"] is False
    assert [row["learning_first_rise"] for row in rows] == [None, 4, None]
    lines = markdown_table(rows, "learning").splitlines()
    cells = [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]
    assert cells[0][:8] == ["variant", "error", "trial 1", "trial 2", "trial 3", "trial 5",
                            "trial 10", "first below"]
    assert cells[2][1:11] == ["final", "3.000", "0.0200", "0.00900", "—", "—", "3", "yes",
                              "3.00", "1.00"]
    assert cells[3][1:2] + cells[3][7:10] == ["max", "> 4", "no: 4", "—"]


@pytest.mark.parametrize(("layout", "keys"), [("trials", ()), ("first_last", ("rho1", "Q")),
                                              ("learning", ())])
def test_every_table_row_has_the_headers_columns(layout, keys):
    row = {**table_row("x", _history([3e-3, 1e-3])), "rho1": 1.5, "Q": [1, 2]}
    missing = {"label": "y", "status": "not run", "rho1": 3.0, "Q": [1, 2]}
    lines = markdown_table([row, missing], layout, keys=keys).splitlines()
    columns = [line.count("|") - 1 for line in lines]
    assert columns == [columns[0]] * 4 and set(lines[1]) == {"|", "-"}


def test_atomic_write_flushes_the_file_and_then_its_folder_to_the_disk(tmp_path, monkeypatch):
    path = tmp_path / "record.json"
    path.write_bytes(b"old")
    synced = []
    real_fsync = os.fsync

    def recording_fsync(descriptor):
        status = os.fstat(descriptor)
        synced.append(("folder" if stat.S_ISDIR(status.st_mode) else "file",
                       status.st_size, status.st_ino))
        real_fsync(descriptor)

    monkeypatch.setattr(os, "fsync", recording_fsync)
    atomic_write(path, b"new bytes")
    assert path.read_bytes() == b"new bytes"
    # the file's bytes first (the inode that now holds the name), then the rename's folder
    assert synced == [("file", 9, path.stat().st_ino),
                      ("folder", tmp_path.stat().st_size, tmp_path.stat().st_ino)]
    assert sorted(item.name for item in tmp_path.iterdir()) == ["record.json"]


def test_atomic_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "record.json"
    path.write_bytes(b"old")

    def failing_fsync(descriptor):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="Input/output error"):
        atomic_write(path, b"new bytes")
    assert path.read_bytes() == b"old"
    assert sorted(item.name for item in tmp_path.iterdir()) == ["record.json"]


def test_store_run_writes_the_summary_last_and_atomically(tmp_path):
    folder = tmp_path / "point"
    store_failure(folder, "earlier failure")
    store_run(folder, {"trials": []}, b"history bytes")
    assert is_finished(folder) and not (folder / "failed.json").exists()
    assert (folder / "history.npz").read_bytes() == b"history bytes"
    assert sorted(path.name for path in folder.iterdir()) == ["history.npz", "summary.json"]


def test_progress_bar_lines():
    stream = io.StringIO()
    bar = ProgressBar("sweep regulation", stream=stream, width=4)
    bar.step(1, 2, "[1/2] rho2_bar=0: ok", keep=True)
    bar.step(2, 2, "[2/2] rho2_bar=50: ok")
    assert stream.getvalue().splitlines() == [
        "sweep regulation [##..] [1/2] rho2_bar=0: ok",
        "sweep regulation [####] [2/2] rho2_bar=50: ok"]


def test_progress_bar_reports_a_trials_error_with_its_digits_and_its_update_time():
    stream = io.StringIO()
    record = _record(2, "ok", 2.2e-7, None, 2.2, 3.14)
    record.update_time_s = 4.25
    ProgressBar("regulation", stream=stream, width=2)(record, 5)
    assert stream.getvalue() == ("regulation [#.] trial 2/5 final error 0.000220 mm 3.14 s "
                                 "update 4.25 s\n")


# --- the store's readers --------------------------------------------------------------------

def _write(folder, name: str, text: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(text)


@pytest.mark.parametrize(("text", "problem"), [
    (None, "does not load (No such file or directory)"),
    ("{", "does not load (Expecting property name"),
    ("[]", "not a drake-sdre summary"),
    ('{"trials": null}', "not a drake-sdre summary"),
    ('{"trials": {"status": "ok"}}', "not a drake-sdre summary"),
    ('{"trials": [1]}', "not a drake-sdre summary"),
    ('{"trials": [{"trial": 1}]}', "not a drake-sdre summary"),
    ('{"trials": [{"status": "ok"}, 2]}', "not a drake-sdre summary")])
def test_a_summary_that_is_not_one_is_refused_naming_the_file(tmp_path, text, problem):
    if text is not None:
        _write(tmp_path, "summary.json", text)
    with pytest.raises(StoreError) as raised:
        read_summary(tmp_path)
    assert str(raised.value).startswith(f"{tmp_path / 'summary.json'}: {problem}")


def test_a_summary_of_trial_records_is_read(tmp_path):
    document = {"trials": [{"trial": 1, "status": "ok"}], "scenario": "regulation"}
    _write(tmp_path, "summary.json", json.dumps(document))
    assert read_summary(tmp_path) == document


def test_a_failure_record_is_read_or_refused(tmp_path):
    assert read_failure(tmp_path) is None
    _write(tmp_path, "failed.json", '{"reason": "RiccatiError: no solution"}')
    assert read_failure(tmp_path) == "RiccatiError: no solution"
    for text in ('{"reason": 3}', "[]", '{"why": "x"}'):
        _write(tmp_path, "failed.json", text)
        with pytest.raises(StoreError, match="not a drake-sdre failure record"):
            read_failure(tmp_path)


def test_a_sweep_plan_is_read_or_refused(tmp_path):
    _write(tmp_path, "sweep.json", '{"scenario": "regulation", "points": []}')
    assert read_sweep_plan(tmp_path) == {"scenario": "regulation", "points": []}
    for text in ('{"points": {}}', "[]", '{"scenario": "regulation"}'):
        _write(tmp_path, "sweep.json", text)
        with pytest.raises(StoreError, match="not a drake-sdre sweep plan"):
            read_sweep_plan(tmp_path)


def test_a_stored_run_loads_only_with_a_history_of_its_trials(tmp_path):
    _write(tmp_path, "summary.json", '{"trials": [{"trial": 1, "status": "ok"}, '
                                     '{"trial": 2, "status": "ok"}]}')
    assert stored_run_problem(tmp_path).startswith(f"{tmp_path / 'history.npz'}: does not load")

    def history(trials: list[int]) -> None:
        np.savez(tmp_path / "history.npz",
                 records=np.array(json.dumps([{"trial": trial} for trial in trials])))

    history([1])
    assert stored_run_problem(tmp_path) == (f"{tmp_path / 'history.npz'}: its trials are "
                                            "not summary.json's")
    history([1, 2])
    assert stored_run_problem(tmp_path) is None
    (tmp_path / "summary.json").write_text("{")
    assert stored_run_problem(tmp_path).startswith(f"{tmp_path / 'summary.json'}: does not load")


def _summary(folder, statuses: list[str]) -> None:
    _write(folder, "summary.json", json.dumps(
        {"trials": [{"trial": index + 1, "status": status}
                    for index, status in enumerate(statuses)]}))


def test_the_failures_stored_in_a_run_a_series_and_a_sweep_are_named_with_their_record(
        tmp_path):
    run = tmp_path / "run"
    _summary(run, ["ok", "diverged at t = 1 s"])
    assert stored_failures(run) == [
        f"trial 2: diverged at t = 1 s (record: {run / 'summary.json'})"]
    _summary(run, ["ok", "ok"])
    assert stored_failures(run) == []

    series = tmp_path / "series"
    _summary(series / "a", ["ok"])
    _summary(series / "b", ["ok", "failed: RiccatiError"])
    (series / "notes").mkdir()  # no summary.json: not one of the series' runs
    assert stored_failures(series) == [
        f"run b, trial 2: failed: RiccatiError (record: {series / 'b' / 'summary.json'})"]

    sweep = tmp_path / "sweep"
    _write(sweep, "sweep.json", json.dumps({"points": [
        {"point_id": "rho1=1"}, {"point_id": "rho1=2"}, {"point_id": "rho1=3"}]}))
    _summary(sweep / "rho1=1", ["ok"])
    store_failure(sweep / "rho1=2", "ValueError: bad")
    assert stored_failures(sweep) == [
        f"point rho1=2 failed: ValueError: bad (record: {sweep / 'rho1=2' / 'failed.json'})",
        f"point rho1=3 did not run (no {sweep / 'rho1=3' / 'summary.json'})"]


def test_a_history_of_other_trial_numbers_is_not_the_summarys(tmp_path):
    _write(tmp_path, "summary.json", '{"trials": [{"trial": 1, "status": "ok"}, '
                                     '{"trial": 2, "status": "ok"}]}')
    for trials in ([1, 3], [2, 1]):  # as many trials, not the same ones
        np.savez(tmp_path / "history.npz",
                 records=np.array(json.dumps([{"trial": trial} for trial in trials])))
        assert stored_run_problem(tmp_path) == (f"{tmp_path / 'history.npz'}: its trials "
                                                "are not summary.json's")


def test_publishing_removes_the_old_summary_first_and_moves_the_new_one_last(tmp_path,
                                                                           monkeypatch):
    from drake_sdre.results import store as results

    directory, staging = tmp_path / "run", tmp_path / "run" / ".incoming-1"
    staging.mkdir(parents=True)
    for name in ("summary.json", "history.npz", "torques.png", "animation.html"):
        (staging / name).write_text(name)
    (directory / "summary.json").write_text("the run before")
    (directory / "failed.json").write_text("the run before's failure")
    moves = []
    replace = os.replace

    def recorded(source, target):
        moves.append((Path(target).name, (directory / "summary.json").exists()))
        replace(source, target)

    monkeypatch.setattr(results.os, "replace", recorded)
    results._publish(staging, directory)
    assert moves[-1] == ("summary.json", False)  # last, the old one gone before
    assert sorted(name for name, _ in moves[:-1]) == ["animation.html", "history.npz",
                                                      "torques.png"]
    assert not any(summary_there for _, summary_there in moves)
    assert (directory / "summary.json").read_text() == "summary.json"
    assert not (directory / "failed.json").exists()
