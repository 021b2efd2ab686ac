"""The tables of run, series and sweep, built from the trials' summary records, whether
they come from a history in memory or from a stored summary.json.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence

from drake_sdre.experiments.trials import TrialHistory

__all__ = [
    "TABLE_TRIALS",
    "falls_every_trial",
    "markdown_table",
    "millimetres",
    "table_row",
    "yes_no",
]


TABLE_TRIALS = (1, 2, 5, 10, 20, 30)
# The learning layout: the error after these trials, and the first trial below
# LEARNED_BELOW_M (or, on a bench with an encoder, below one of its counts).
LEARNING_TRIALS = (1, 2, 3, 5, 10)
LEARNED_BELOW_M = 1e-5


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
            the last trial, the last trial's peak ‖u‖ and effort, the seconds per update).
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
