"""Results: the store on disk, the tables and the progress bar of run, series and sweep.

The store: a run's folder holds summary.json (docs/method.md §12), history.npz (every
trial's logs, ``TrialHistory.load``) and the plots; they are written into a staging
folder and renamed into place, summary.json last, so a folder is finished exactly when its
summary.json exists and both files load (``stored_run_problem``). A command holds an
OS-level lock on its output folder while it runs (``output_lock``). Tables are built from
the trials' summary records, whether they come from a history in memory or from a stored
summary.json.
"""

from __future__ import annotations

import contextlib
import fcntl
import itertools
import json
import math
import os
import shutil
import signal
import sys
import zipfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from drake_sdre.core.errors import ScenarioError, StoreError, error_detail
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.series import folder_name
from drake_sdre.experiments.trials import KeptLogs, TrialHistory, TrialRecord

__all__ = [
    "TABLE_TRIALS",
    "ProgressBar",
    "atomic_write",
    "check_free_space",
    "falls_every_trial",
    "folder_name",
    "is_finished",
    "leftover_staging",
    "markdown_table",
    "millimetres",
    "output_lock",
    "prepare_output_folder",
    "read_failure",
    "read_summary",
    "read_sweep_plan",
    "store_failure",
    "store_run",
    "stored_failures",
    "stored_run_problem",
    "summary",
    "table_row",
    "timing_text",
    "write_results",
    "yes_no",
]

TABLE_TRIALS = (1, 2, 5, 10, 20, 30)
# The learning layout: the error after these trials, and the first trial below
# LEARNED_BELOW_M (or, on a bench with an encoder, below one of its counts).
LEARNING_TRIALS = (1, 2, 3, 5, 10)
LEARNED_BELOW_M = 1e-5


# --- the store -----------------------------------------------------------------------------

def atomic_write(path: Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through a temporary file and a rename; a write that fails
    or is interrupted leaves neither (``path`` as it was). The file and then its folder are
    flushed to the disk (fsync) before the call returns: what it wrote survives a crash
    or a power cut, and no deferred write-back lands later, in a robot's trial."""
    temporary = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with temporary.open("wb") as sink:
            sink.write(data)
            sink.flush()
            os.fsync(sink.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)  # the rename itself on the disk
    finally:
        os.close(folder)


def is_finished(folder: Path) -> bool:
    """Whether ``folder`` holds a finished run (its summary.json exists; whether it loads
    is ``stored_run_problem``'s question)."""
    return (folder / "summary.json").is_file()


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise StoreError(f"{path}: does not load ({error_detail(error)})") from None


def read_summary(folder: Path) -> dict:
    """The summary.json of the run in ``folder``.

    Raises:
        StoreError: it is missing, does not parse, or holds no list of trial records.
    """
    path = folder / "summary.json"
    document = _read_json(path)
    trials = document.get("trials") if isinstance(document, dict) else None
    if not (isinstance(trials, list)
            and all(isinstance(trial, dict) and "status" in trial for trial in trials)):
        raise StoreError(f"{path}: not a drake-sdre summary (no list of trial records)")
    return document


def read_failure(folder: Path) -> str | None:
    """The reason recorded in ``folder``'s failed.json, None where there is none.

    Raises:
        StoreError: failed.json does not load or holds no reason.
    """
    path = folder / "failed.json"
    if not path.is_file():
        return None
    document = _read_json(path)
    if not (isinstance(document, dict) and isinstance(document.get("reason"), str)):
        raise StoreError(f"{path}: not a drake-sdre failure record (no reason)")
    return document["reason"]


def read_sweep_plan(out: Path) -> dict:
    """OUT/sweep.json: the sweep's scenario, fixed overrides and points.

    Raises:
        StoreError: it does not load, or lists no points.
    """
    path = out / "sweep.json"
    document = _read_json(path)
    if not (isinstance(document, dict) and isinstance(document.get("points"), list)):
        raise StoreError(f"{path}: not a drake-sdre sweep plan (no list of points)")
    return document


def stored_run_problem(folder: Path) -> str | None:
    """Why ``folder`` does not hold a finished run that loads, None where it does: its
    summary.json loads (``read_summary``), its history.npz opens as an archive whose
    records are the summary's trials."""
    try:
        trials = read_summary(folder)["trials"]
    except StoreError as error:
        return str(error)
    path = folder / "history.npz"
    try:
        with np.load(path) as archive:
            records = json.loads(str(archive["records"]))
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as error:
        return f"{path}: does not load ({error_detail(error)})"
    if [record.get("trial") for record in records] != [trial.get("trial") for trial in trials]:
        return f"{path}: its trials are not summary.json's"
    return None


def stored_failures(out: Path) -> list[str]:
    """One line per failure stored under ``out``: a trial of a run (or of a series' run, or
    of a sweep's point) whose status is not "ok", a sweep's failed or missing point; each
    names where its record is. Empty where everything finished."""
    out = Path(out)
    if (out / "sweep.json").is_file():
        points = [point["point_id"] for point in read_sweep_plan(out)["points"]]
        folders = [(f"point {point}", out / point) for point in points]
    elif (out / "summary.json").is_file():
        folders = [("", out)]
    else:
        folders = [(f"run {folder.name}", folder) for folder in sorted(out.iterdir())
                   if (folder / "summary.json").is_file()]
    failures = []
    for label, folder in folders:
        prefix = f"{label}, " if label else ""
        reason = read_failure(folder)
        if reason is not None:
            failures.append(f"{label} failed: {reason} (record: {folder / 'failed.json'})")
            continue
        if not is_finished(folder):
            failures.append(f"{label} did not run (no {folder / 'summary.json'})")
            continue
        for trial in read_summary(folder)["trials"]:
            if trial["status"] != "ok":
                failures.append(f"{prefix}trial {trial.get('trial')}: {trial['status']} "
                                f"(record: {folder / 'summary.json'})")
    return failures


_LOCK_NAME = ".drake-sdre.lock"
_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}  # held while the store changes


@contextlib.contextmanager
def output_lock(folder: Path) -> Iterator[None]:
    """Holds an OS-level lock on the output ``folder`` while the block runs: flock on its
    .drake-sdre.lock, which dies with the process (a killed command leaves no stale lock)
    and is removed when the block ends.

    Raises:
        ScenarioError: another process holds it; the message names its pid.
    """
    path = Path(folder) / _LOCK_NAME
    held = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)  # no lock file left half-made
    try:
        descriptor = _acquire(path, folder)
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, f"{os.getpid()}\n".encode(), 0)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
    try:
        yield
    finally:
        # still locked: a process that opened it sees it gone and retries; a folder that
        # turned read-only keeps it, unlocked (the lock is the flock, not the file)
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(descriptor)


def _acquire(path: Path, folder: Path) -> int:
    """The descriptor of ``path``, flock-ed, and still the file at ``path``."""
    while True:
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(descriptor, 32, 0).decode(errors="replace").strip() or "?"
            os.close(descriptor)
            raise ScenarioError(f"{folder} is in use by another drake-sdre command (process "
                                f"{holder}); wait for it to end or choose another --out"
                                ) from None
        try:
            current = os.stat(path).st_ino
        except FileNotFoundError:
            current = None
        if current == os.fstat(descriptor).st_ino:
            return descriptor
        os.close(descriptor)  # its holder removed it as we opened it: take the new one


def leftover_staging(folder: Path) -> list[str]:
    """The staging folders a failed ``write_results`` could not remove under ``folder`` (a
    folder that turned read-only while the run wrote), as paths relative to it."""
    with contextlib.suppress(OSError):
        return sorted(str(path.relative_to(folder))
                      for path in Path(folder).glob("**/.incoming-*"))
    return []


def check_free_space(folder: Path, needed_bytes: int) -> None:
    """Refuses a run whose results will not fit in the file system that holds ``folder``
    (or its nearest existing parent, before it is made).

    Raises:
        ScenarioError: the file system is mounted read-only, or fewer than
            ``needed_bytes`` are free there.
    """
    existing = Path(folder).absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if os.statvfs(existing).f_flag & os.ST_RDONLY:
        raise ScenarioError(f"cannot write results to {folder}: {existing} is on a "
                            "read-only file system; choose another --out")
    free = shutil.disk_usage(existing).free
    if free < needed_bytes:
        raise ScenarioError(f"{folder} has {free / 1e6:.0f} MB free and the run's results "
                            f"need up to {needed_bytes / 1e6:.0f} MB; free some space or "
                            "choose another --out")


def summary(scenario: Scenario, history: TrialHistory) -> dict:
    """The summary.json content of docs/method.md §12."""
    return {"scenario": scenario.name, "config": scenario.as_config(),
            "trials": [record.as_summary() for record in history.records]}


def store_run(folder: Path, document: dict, history: bytes) -> None:
    """Writes history.npz, then summary.json (``document``), each atomically; clears a
    failure recorded before."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "failed.json").unlink(missing_ok=True)
    atomic_write(folder / "history.npz", history)
    atomic_write(folder / "summary.json",
                 (json.dumps(document, indent=2, allow_nan=False) + "\n").encode())


def store_failure(folder: Path, reason: str) -> None:
    """Records that the run of ``folder`` failed, with its one-line reason."""
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write(folder / "failed.json", (json.dumps({"reason": reason}) + "\n").encode())


def prepare_output_folder(directory: str | Path) -> Path:
    """Creates ``directory`` (and its parents) or checks the existing one is a writable
    folder, before anything runs.

    Raises:
        ScenarioError: it is an existing file, cannot be created, or is not writable.
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ScenarioError(f"cannot write results to {directory}: it is an existing file; "
                            "choose another --out")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ScenarioError(f"cannot create the output folder {directory}: "
                            f"{error.strerror or error}; choose another --out") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise ScenarioError(f"the output folder {directory} is not writable; choose another "
                            "--out")
    return directory


def write_results(directory: str | Path, scenario: Scenario, history: TrialHistory,
                  html: bool = False, kept: KeptLogs = KeptLogs.ALL,
                  extra_files: Callable[[Path], None] | None = None) -> Path:
    """Stores a run (summary.json, history.npz) with its plots and (``html``)
    animation.html; ``extra_files(folder)`` writes more files beside them (the wire's loop
    timing), published with the rest.

    ``kept`` chooses whose logs history.npz keeps (``TrialHistory.save``); the plots and
    the animation are made from the whole history first. Everything is written into a
    staging folder inside ``directory`` first and moved into place at the end with the
    signals held (summary.json last), so the folder holds either the run before, finished
    and untouched, or this one, finished: an interruption or a failed write (a full disk)
    leaves the run before as it was and removes what this call wrote (all but the empty
    staging folder, where ``directory`` turned read-only meanwhile: ``leftover_staging``).

    Returns:
        ``directory``.

    Raises:
        OSError: a write failed (no space, a quota, a folder that turned read-only).
    """
    import io
    import tempfile
    from concurrent.futures import ThreadPoolExecutor

    from drake_sdre.results.store import plots
    from drake_sdre.model.dynamics import ManipulatorModel

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)  # checked before the trials, if by the CLI
    staging = Path(tempfile.mkdtemp(prefix=".incoming-", dir=directory))
    # history.npz is compressed while the plots are drawn (zlib releases the GIL; the
    # history is only read meanwhile)
    buffer = io.BytesIO()
    compressor = ThreadPoolExecutor(max_workers=1)
    compressed = compressor.submit(history.save, buffer, kept)
    try:
        model = ManipulatorModel.from_file(scenario.model.source(), robot=scenario.model.robot,
                                           end_effector=scenario.model.end_effector)
        plots.write_trial_plots(staging, history, scenario.name, model)
        if html:
            from drake_sdre.results.animation import TrialAnimator

            TrialAnimator(scenario.model.source(), robot=scenario.model.robot,
                          end_effector=scenario.model.end_effector).write_html(
                staging / "animation.html", history)
        if extra_files is not None:
            extra_files(staging)
        compressed.result()
        (staging / "history.npz").write_bytes(buffer.getvalue())
        (staging / "summary.json").write_text(
            json.dumps(summary(scenario, history), indent=2, allow_nan=False) + "\n")
        _publish(staging, directory)
    finally:
        compressed.cancel()
        compressor.shutdown(wait=True)  # a running save ends before the clean-up
        shutil.rmtree(staging, ignore_errors=True)
    return directory


def _publish(staging: Path, directory: Path) -> None:
    """Moves the staged files into ``directory`` (renames within one file system), the
    earlier run's summary.json removed first and the new one moved last; the signals wait
    until it is done, so no interruption leaves the two runs mixed."""
    held = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)
    try:
        (directory / "failed.json").unlink(missing_ok=True)
        (directory / "summary.json").unlink(missing_ok=True)
        for path in sorted(staging.iterdir(), key=lambda path: path.name == "summary.json"):
            os.replace(path, directory / path.name)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


# --- tables ----------------------------------------------------------------------------------

def millimetres(value_m: float | None) -> str:
    """A length in metres as millimetres for a table: three decimals from 1 mm up, three
    significant digits below (so 5.4e-6 m reads 0.00539, not 0.005), "—" for a missing or
    non-finite value."""
    if value_m is None or not math.isfinite(value_m):
        return "—"
    value = 1e3 * value_m
    return f"{value:.3f}" if abs(value) >= 1.0 else f"{value:#.3g}"


def falls_every_trial(statuses: Sequence[str], errors: Sequence[float]) -> bool | None:
    """Whether every trial finished ("ok") and each final error is below the one before:
    the convergence test of docs/method.md §11 f. None for fewer than two trials."""
    if len(statuses) < 2:
        return None
    return (all(status == "ok" for status in statuses)
            and all(later < earlier for earlier, later in itertools.pairwise(errors)))


def yes_no(value: bool | None) -> str:
    """A table cell for a yes/no value that may not apply."""
    return {True: "yes", False: "no", None: "—"}[value]


def _error_at(trials: list[dict], trial: int, key: str = "final_ee_error_m") -> float | None:
    if trial > len(trials) or trials[trial - 1]["status"] != "ok":
        return None
    return trials[trial - 1][key]


def table_row(label: str, trials: TrialHistory | list[dict], encoder_counts: int = 0) -> dict:
    """One row of a table from a run's trials (a history, or summary.json's records).

    The row holds the final errors at TABLE_TRIALS, the first and last trial's final and
    RMS errors, whether the error falls every trial, when r first reached r_max in trial 1,
    max r and the time per trial; and for the learning layout the learning measure (the
    largest end-effector error over a tracking trial, else the final one) at
    LEARNING_TRIALS, whether it falls every trial, the first trial below LEARNED_BELOW_M
    (with ``encoder_counts`` > 0: whose final joint error is below one count, 2 pi /
    counts), the first trial whose error is not below the one before (None if none is)
    and the mean seconds of a learning update.
    """
    if isinstance(trials, TrialHistory):
        trials = [record.as_summary() for record in trials.records]
    statuses = [trial["status"] for trial in trials]
    scaling = [trial["max_scaling"] for trial in trials if trial["max_scaling"] is not None]
    measure = "max_ee_error_m" if trials[0]["max_ee_error_m"] is not None else "final_ee_error_m"
    updates = [trial["update_time_s"] for trial in trials
               if trial.get("update_time_s") is not None]
    return {"label": label,
            "final_ee_error_m": {str(t): _error_at(trials, t) for t in TABLE_TRIALS},
            "first_final_ee_error_m": _error_at(trials, 1),
            "last_final_ee_error_m": _error_at(trials, len(trials)),
            "first_rms_ee_error_m": trials[0]["rms_ee_error_m"],
            "last_rms_ee_error_m": trials[-1]["rms_ee_error_m"],
            "falls_every_trial": falls_every_trial(
                statuses, [trial["final_ee_error_m"] for trial in trials]),
            "first_saturation_time_s": trials[0]["scaling_saturation_time_s"],
            "max_scaling": max(scaling) if scaling else None,
            "wall_time_per_trial_s": sum(t["wall_time_s"] for t in trials) / len(trials),
            "learning_measure": measure,
            "last_learning_error_m": trials[-1][measure],
            "learning_errors_m": {str(t): _error_at(trials, t, measure)
                                  for t in LEARNING_TRIALS},
            "learning_falls_every_trial": falls_every_trial(
                statuses, [trial[measure] for trial in trials]),
            "learning_first_rise": next(
                (later["trial"] for earlier, later in itertools.pairwise(trials)
                 if later["status"] == "ok" and later[measure] >= earlier[measure]), None),
            "first_learned_trial": _first_learned(trials, measure, encoder_counts),
            "update_time_s": sum(updates) / len(updates) if updates else None,
            "last_peak_torque": _largest(trials[-1]["max_abs_torque"]),
            "last_effort_integral": trials[-1].get("effort_integral"),
            "trials_run": len(trials),
            "status": next((status for status in statuses if status != "ok"), "ok")}


def _largest(values: list) -> float | None:
    """The largest of the finite values, or None."""
    finite = [value for value in values if value is not None and math.isfinite(value)]
    return max(finite) if finite else None


def _first_learned(trials: list[dict], measure: str, encoder_counts: int) -> int | None:
    """The first finished trial below LEARNED_BELOW_M (or one encoder count), or None."""
    for trial in trials:
        if trial["status"] != "ok":
            return None
        if (trial["final_joint_error"] < 2 * math.pi / encoder_counts if encoder_counts
                else trial[measure] < LEARNED_BELOW_M):
            return trial["trial"]
    return None


def markdown_table(rows: list[dict], layout: str = "trials",
                   keys: Sequence[str] = ()) -> str:
    """The table in Markdown (errors in mm); the one builder of run, series and sweep.

    Args:
        rows: ``table_row`` results; a row without "trials_run" (a point that failed or
            did not run) shows its label and status only.
        layout: "trials" (final error at TABLE_TRIALS, whether it falls every trial, when
            r first reached r_max in trial 1, max r), "first_last" (first and last trial's
            final and RMS errors, whether it falls, max r) or "learning" (the learning
            measure, final or max over the trial, at LEARNING_TRIALS, the first trial below
            0.01 mm or one encoder count, whether it falls or the first trial it does not,
            the seconds per update) or "comparison" (the learning measure in the first and
            the last trial, the last trial's peak |u| and effort, the seconds per update).
        keys: settings shown as columns before the results (a sweep's swept settings),
            read from each row; without them the first column is the row's label.
    """
    if layout == "trials":
        titles = [f"trial {t}" for t in TABLE_TRIALS] + ["falls", "r_max from (s)", "max r"]
    elif layout == "first_last":
        titles = ["trials", "final, first", "final, last", "RMS, first", "RMS, last", "falls",
                  "max r"]
    elif layout == "comparison":
        titles = ["error", "trial 1", "last trial", "trials", "peak abs(u), last (N m)",
                  "effort ∫uᵀu dt, last (N² m² s)", "s/update"]
    else:
        titles = (["error"] + [f"trial {t}" for t in LEARNING_TRIALS]
                  + ["first below", "falls", "s/update"])
    titles += ["s/trial"]
    leading = list(keys) or ["variant"]
    lines = ["| " + " | ".join([*leading, *titles, "status"]) + " |",
             "|" + "---|" * (len(leading) + len(titles) + 1)]
    for row in rows:
        first = [json.dumps(row[key]) for key in keys] or [row["label"]]
        lines.append("| " + " | ".join([*first, *_cells(row, layout, len(titles)),
                                        row["status"]]) + " |")
    return "\n".join(lines)


def _cells(row: dict, layout: str, count: int) -> list[str]:
    if "trials_run" not in row:
        return ["—"] * count
    max_r = "—" if row["max_scaling"] is None else f"{row['max_scaling']:.4g}"
    if layout == "trials":
        saturation = row["first_saturation_time_s"]
        cells = [millimetres(row["final_ee_error_m"][str(t)]) for t in TABLE_TRIALS]
        cells += [yes_no(row["falls_every_trial"]),
                  "—" if saturation is None else f"{saturation:.3f}", max_r]
    elif layout == "first_last":
        cells = [str(row["trials_run"])] + [millimetres(row[key]) for key in (
            "first_final_ee_error_m", "last_final_ee_error_m", "first_rms_ee_error_m",
            "last_rms_ee_error_m")] + [yes_no(row["falls_every_trial"]), max_r]
    elif layout == "comparison":
        update, effort = row["update_time_s"], row["last_effort_integral"]
        cells = ["max" if row["learning_measure"] == "max_ee_error_m" else "final",
                 millimetres(row["learning_errors_m"]["1"]),
                 millimetres(row["last_learning_error_m"]), str(row["trials_run"]),
                 "—" if row["last_peak_torque"] is None else f"{row['last_peak_torque']:.4g}",
                 "—" if effort is None else f"{effort:.4g}",
                 "—" if update is None else f"{update:.2f}"]
    else:
        first, update = row["first_learned_trial"], row["update_time_s"]
        cells = ["max" if row["learning_measure"] == "max_ee_error_m" else "final"]
        cells += [millimetres(row["learning_errors_m"][str(t)]) for t in LEARNING_TRIALS]
        falls, rise = row["learning_falls_every_trial"], row["learning_first_rise"]
        cells += [f"> {row['trials_run']}" if first is None else str(first),
                  f"no: {rise}" if rise is not None else yes_no(falls),
                  "—" if update is None else f"{update:.2f}"]
    return [*cells, f"{row['wall_time_per_trial_s']:.2f}"]


# --- progress --------------------------------------------------------------------------------

class ProgressBar:
    """A dependency-free progress bar on stderr, one line per step (redrawn in place on a
    terminal); called with each trial's record, or advanced by ``step`` for sweep points.

    Args:
        label: what is running (e.g. the scenario's name).
        stream: where to write (stderr by default).
        width: the bar's width in characters.
    """

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30):
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self._in_place = hasattr(self.stream, "isatty") and self.stream.isatty()

    def step(self, done: int, total: int, text: str, *, keep: bool = False) -> None:
        """Draws the bar at ``done`` of ``total`` with ``text``; ``keep`` ends the line even
        on a terminal (the last step, or one that failed)."""
        filled = round(self.width * done / total)
        bar = "#" * filled + "." * (self.width - filled)
        line = f"{self.label} [{bar}] {text}".rstrip()
        end = "\n" if (not self._in_place or keep or done == total) else ""
        self.stream.write(("\r" if self._in_place else "") + line + end)
        self.stream.flush()

    def __call__(self, record: TrialRecord, total: int) -> None:
        """Reports one trial (the trial loop's progress callback)."""
        status = "" if record.status == "ok" else record.status
        timing = "" if record.timing is None else timing_text(record.timing) + " "
        update = ("" if record.update_time_s is None
                  else f"update {record.update_time_s:.2f} s ")
        self.step(record.trial, total, f"trial {record.trial}/{total} final error "
                  f"{millimetres(record.final_ee_error_m)} mm {record.wall_time_s:.2f} s "
                  f"{update}{timing}{status}", keep=record.status != "ok")


def timing_text(timing: dict) -> str:
    """A trial's loop timing on the wire in a few words (ms): the period's mean, 99th
    percentile and worst, the latency's median, 99th percentile and worst, the deadlines
    missed and the commands held over."""
    def ms(key: str) -> str:
        value = timing.get(key)
        return "-" if value is None else f"{1e3 * value:.3f}"

    return (f"period {ms('period_mean_s')}/{ms('period_p99_s')}/{ms('period_worst_s')} ms "
            f"latency {ms('latency_p50_s')}/{ms('latency_p99_s')}/{ms('latency_worst_s')} ms "
            f"missed {timing['missed_deadlines']} held {timing['held_commands']}")
