"""Results: the store on disk, the tables and the progress bar of run, series and sweep.

The store: a run's folder holds summary.json (docs/method.md §12), history.npz (every
trial's logs, ``TrialHistory.load``) and the plots; both files are written atomically (a
temporary file, then a rename), summary.json last, so a folder is finished exactly when
its summary.json exists. Tables are built from the trials' summary records, whether they
come from a history in memory or from a stored summary.json.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from drake_sdre.errors import ScenarioError
from drake_sdre.scenario import Scenario
from drake_sdre.trials import KeptLogs, TrialHistory, TrialRecord

__all__ = [
    "TABLE_TRIALS",
    "ProgressBar",
    "atomic_write",
    "falls_every_trial",
    "folder_name",
    "is_finished",
    "markdown_table",
    "millimetres",
    "prepare_output_folder",
    "store_failure",
    "store_run",
    "summary",
    "table_row",
    "write_results",
    "yes_no",
]

TABLE_TRIALS = (1, 2, 5, 10, 20, 30)


# --- the store -----------------------------------------------------------------------------

def atomic_write(path: Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through a temporary file and a rename."""
    temporary = path.with_name(f".{path.name}.tmp{os.getpid()}")
    temporary.write_bytes(data)
    os.replace(temporary, path)


def is_finished(folder: Path) -> bool:
    """Whether ``folder`` holds a finished run (its summary.json exists)."""
    return (folder / "summary.json").is_file()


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
                  html: bool = False, kept: KeptLogs = KeptLogs.ALL) -> Path:
    """Stores a run (``store_run``) with its plots and (``html``) animation.html.

    ``kept`` chooses whose logs history.npz keeps (``TrialHistory.save``); the plots and
    the animation are made from the whole history first. The folder's summary.json (an
    earlier run's included) goes first and comes back last, so the folder is finished
    exactly when the whole run is in it; an interruption removes what this call wrote.

    Returns:
        ``directory``.
    """
    import io
    from concurrent.futures import ThreadPoolExecutor

    from drake_sdre import plots
    from drake_sdre.dynamics import ManipulatorModel

    directory = prepare_output_folder(directory)
    (directory / "summary.json").unlink(missing_ok=True)
    before = {path: path.stat().st_mtime_ns for path in directory.iterdir()}
    # history.npz is compressed while the plots are drawn (zlib releases the GIL; the
    # history is only read meanwhile)
    buffer = io.BytesIO()
    compressor = ThreadPoolExecutor(max_workers=1)
    compressed = compressor.submit(history.save, buffer, kept)
    try:
        model = ManipulatorModel.from_file(scenario.model.source(), robot=scenario.model.robot,
                                           end_effector=scenario.model.end_effector)
        plots.write_trial_plots(directory, history, scenario.name, model)
        if html:
            from drake_sdre.animation import TrialAnimator

            TrialAnimator(scenario.model.source(), robot=scenario.model.robot,
                          end_effector=scenario.model.end_effector).write_html(
                directory / "animation.html", history)
        compressed.result()
        store_run(directory, summary(scenario, history), buffer.getvalue())
    except BaseException:
        compressed.cancel()
        compressor.shutdown(wait=True)  # a running save ends before the clean-up
        for path in directory.iterdir():  # what this call wrote or rewrote
            if path.is_file() and before.get(path) != path.stat().st_mtime_ns:
                path.unlink()
        raise
    compressor.shutdown()
    return directory


def folder_name(label: str) -> str:
    """A label as a folder name (letters, digits, '.', '=', '-', '_')."""
    return re.sub(r"[^A-Za-z0-9.=_-]+", "_", label).strip("_")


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


def _final_error_at(trials: list[dict], trial: int) -> float | None:
    if trial > len(trials) or trials[trial - 1]["status"] != "ok":
        return None
    return trials[trial - 1]["final_ee_error_m"]


def table_row(label: str, trials: TrialHistory | list[dict]) -> dict:
    """One row of a table from a run's trials (a history, or summary.json's records).

    The row holds the final errors at TABLE_TRIALS, the first and last trial's final and
    RMS errors, whether the error falls every trial, when r first reached r_max in trial 1,
    max r and the time per trial.
    """
    if isinstance(trials, TrialHistory):
        trials = [record.as_summary() for record in trials.records]
    statuses = [trial["status"] for trial in trials]
    scaling = [trial["max_scaling"] for trial in trials if trial["max_scaling"] is not None]
    return {"label": label,
            "final_ee_error_m": {str(t): _final_error_at(trials, t) for t in TABLE_TRIALS},
            "first_final_ee_error_m": _final_error_at(trials, 1),
            "last_final_ee_error_m": _final_error_at(trials, len(trials)),
            "first_rms_ee_error_m": trials[0]["rms_ee_error_m"],
            "last_rms_ee_error_m": trials[-1]["rms_ee_error_m"],
            "falls_every_trial": falls_every_trial(
                statuses, [trial["final_ee_error_m"] for trial in trials]),
            "first_saturation_time_s": trials[0]["scaling_saturation_time_s"],
            "max_scaling": max(scaling) if scaling else None,
            "wall_time_per_trial_s": sum(t["wall_time_s"] for t in trials) / len(trials),
            "trials_run": len(trials),
            "status": next((status for status in statuses if status != "ok"), "ok")}


def markdown_table(rows: list[dict], layout: str = "trials",
                   keys: Sequence[str] = ()) -> str:
    """The table in Markdown (errors in mm); the one builder of run, series and sweep.

    Args:
        rows: ``table_row`` results; a row without "trials_run" (a point that failed or
            did not run) shows its label and status only.
        layout: "trials" (final error at TABLE_TRIALS, whether it falls every trial, when
            r first reached r_max in trial 1) or "first_last" (first and last trial's
            final and RMS errors, whether it falls).
        keys: settings shown as columns before the results (a sweep's swept settings),
            read from each row; without them the first column is the row's label.
    """
    if layout == "trials":
        titles = [f"trial {t}" for t in TABLE_TRIALS] + ["falls", "r_max from (s)"]
    else:
        titles = ["trials", "final, first", "final, last", "RMS, first", "RMS, last", "falls"]
    titles += ["max r", "s/trial"]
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
    if layout == "trials":
        saturation = row["first_saturation_time_s"]
        cells = [millimetres(row["final_ee_error_m"][str(t)]) for t in TABLE_TRIALS]
        cells += [yes_no(row["falls_every_trial"]),
                  "—" if saturation is None else f"{saturation:.3f}"]
    else:
        cells = [str(row["trials_run"])] + [millimetres(row[key]) for key in (
            "first_final_ee_error_m", "last_final_ee_error_m", "first_rms_ee_error_m",
            "last_rms_ee_error_m")] + [yes_no(row["falls_every_trial"])]
    max_r = row["max_scaling"]
    return [*cells, "—" if max_r is None else f"{max_r:.4g}",
            f"{row['wall_time_per_trial_s']:.2f}"]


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
        error_mm = 1e3 * record.final_ee_error_m
        self.step(record.trial, total, f"trial {record.trial}/{total} final error "
                  f"{error_mm:.3f} mm {record.wall_time_s:.2f} s {status}",
                  keep=record.status != "ok")
