"""Running a named scenario or series and writing its folder (``drake-sdre run``)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from drake_sdre.experiment import build_experiment, final_error_at, write_results
from drake_sdre.progress import TrialProgress
from drake_sdre.scenario import (
    load_scenario,
    load_series,
    load_series_layout,
    series_parameter,
)
from drake_sdre.tables import falls_every_trial, millimetres, yes_no
from drake_sdre.trials import TrialHistory

__all__ = [
    "TABLE_TRIALS",
    "folder_name",
    "markdown_table",
    "run_named",
    "table_row",
]

TABLE_TRIALS = (1, 2, 5, 10, 20, 30)


def table_row(label: str, history: TrialHistory) -> dict:
    """One row of a series table: final errors at TABLE_TRIALS, first and last trial's
    final and RMS errors, whether the error falls every trial, when r first reached r_max
    in trial 1, max r, time per trial."""
    records = history.records
    statuses = [record.status for record in records if record.status != "ok"]
    scaling = [r.max_scaling for r in records if math.isfinite(r.max_scaling)]
    return {"label": label,
            "falls_every_trial": falls_every_trial(
                [record.status for record in records], list(history.final_errors())),
            "first_saturation_time_s": records[0].scaling_saturation_time_s,
            "final_ee_error_m": {str(t): final_error_at(history, t) for t in TABLE_TRIALS},
            "first_final_ee_error_m": final_error_at(history, 1),
            "last_final_ee_error_m": final_error_at(history, len(records)),
            "first_rms_ee_error_m": records[0].rms_ee_error_m,
            "last_rms_ee_error_m": records[-1].rms_ee_error_m,
            "max_scaling": max(scaling) if scaling else math.nan,
            "wall_time_per_trial_s": float(np.mean([r.wall_time_s for r in records])),
            "trials_run": len(records),
            "status": statuses[0] if statuses else "ok"}


def markdown_table(rows: list[dict], layout: str = "trials") -> str:
    """The series table in Markdown (errors in mm).

    Args:
        rows: ``table_row`` results.
        layout: "trials" (final error at TABLE_TRIALS, whether it falls every trial, when
            r first reached r_max in trial 1) or "first_last" (first and last trial's
            final and RMS errors).
    """
    if layout == "trials":
        titles = [f"trial {t}" for t in TABLE_TRIALS] + ["falls", "r_max from (s)"]
    else:
        titles = ["trials", "final, first", "final, last", "RMS, first", "RMS, last"]
    lines = ["| variant | " + " | ".join(titles) + " | max r | s/trial | status |",
             "|" + "---|" * (len(titles) + 4)]
    for row in rows:
        if layout == "trials":
            cells = [millimetres(row["final_ee_error_m"][str(t)]) for t in TABLE_TRIALS]
            saturation = row["first_saturation_time_s"]
            cells += [yes_no(row["falls_every_trial"]),
                      "—" if saturation is None else f"{saturation:.3f}"]
        else:
            cells = [str(row["trials_run"])] + [millimetres(row[key]) for key in (
                "first_final_ee_error_m", "last_final_ee_error_m", "first_rms_ee_error_m",
                "last_rms_ee_error_m")]
        max_r = "—" if not math.isfinite(row["max_scaling"]) else f"{row['max_scaling']:.4g}"
        lines.append(f"| {row['label']} | " + " | ".join(cells) + f" | {max_r} | "
                     f"{row['wall_time_per_trial_s']:.2f} | {row['status']} |")
    return "\n".join(lines)


def folder_name(label: str) -> str:
    """A variant's label as a folder name (letters, digits, '.', '=', '-', '_')."""
    return re.sub(r"[^A-Za-z0-9.=_-]+", "_", label).strip("_")


def run_named(name: str, overrides: dict, out: Path, quiet: bool = False,
              html: bool = False) -> Path:
    """Runs scenario or series ``name`` with ``overrides``; writes into ``out``; returns it.

    Every variant of a series is loaded (and so checked) before the first one runs. A
    one-parameter series (``rho2_sweep``, ``final_time_series``) runs as a sweep in this
    process, into the resumable store of ``drake_sdre.sweep``. ``html`` also writes each
    run's Meshcat animation (animation.html; not for sweeps).
    """
    series = load_series(name)
    swept = series_parameter(name)
    if swept is not None:  # a one-parameter series is a sweep (resumable, in OUT's store)
        from drake_sdre.sweep import run_sweep

        print(run_sweep(series[0], [swept], overrides, out, quiet=quiet))
        return out
    if series is None:
        scenario = load_scenario(name, overrides)
        experiment = build_experiment(scenario)
        progress = None if quiet else TrialProgress(name)
        return write_results(out, scenario, experiment.run(progress), html)
    base, variants = series
    scenarios = [(variant.label, load_scenario(variant.base,
                                               {**variant.overrides, **overrides}))
                 for variant in variants]
    rows = []
    for label, scenario in scenarios:
        experiment = build_experiment(scenario)
        history = experiment.run(None if quiet else TrialProgress(f"{name} {label}"))
        write_results(out / folder_name(label), scenario, history, html)
        rows.append(table_row(label, history))
    table = markdown_table(rows, load_series_layout(name))
    (out / "table.md").write_text(table + "\n")
    (out / "series.json").write_text(json.dumps({"series": name, "base": base, "rows": rows},
                                                indent=2, default=_json_number) + "\n")
    print(table)
    return out


def _json_number(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value
