"""Running a named scenario or series and writing its folder (``drake-sdre run``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from drake_sdre.experiment import build_experiment, final_error_at, write_results
from drake_sdre.progress import TrialProgress
from drake_sdre.scenario import load_scenario, load_series
from drake_sdre.trials import TrialHistory

TABLE_TRIALS = (1, 2, 5, 10, 20, 30)


def _millimetres(value: float) -> str:
    return "—" if not math.isfinite(value) else f"{1e3 * value:.3f}"


def table_row(label: str, history: TrialHistory) -> dict:
    """One row of a series table: final errors at TABLE_TRIALS, max r, time per trial."""
    statuses = [record.status for record in history.records if record.status != "ok"]
    return {"label": label,
            "final_ee_error_m": {str(t): final_error_at(history, t) for t in TABLE_TRIALS},
            "max_scaling": float(np.nanmax([r.max_scaling for r in history.records])),
            "wall_time_per_trial_s": float(np.mean([r.wall_time_s for r in history.records])),
            "trials_run": len(history.records),
            "status": statuses[0] if statuses else "ok"}


def markdown_table(rows: list[dict]) -> str:
    """The series table in Markdown (final errors in mm)."""
    head = ("| variant | " + " | ".join(f"trial {t}" for t in TABLE_TRIALS)
            + " | max r | s/trial | status |")
    lines = [head, "|" + "---|" * (len(TABLE_TRIALS) + 4)]
    for row in rows:
        errors = " | ".join(_millimetres(row["final_ee_error_m"][str(t)]) for t in TABLE_TRIALS)
        lines.append(f"| {row['label']} | {errors} | {row['max_scaling']:.4g} | "
                     f"{row['wall_time_per_trial_s']:.2f} | {row['status']} |")
    return "\n".join(lines)


def run_named(name: str, overrides: dict, out: Path, quiet: bool = False) -> Path:
    """Runs scenario or series ``name`` with ``overrides``; writes into ``out``; returns it.

    Every variant of a series is loaded (and so checked) before the first one runs.
    """
    series = load_series(name)
    if series is None:
        scenario = load_scenario(name, overrides)
        experiment = build_experiment(scenario)
        progress = None if quiet else TrialProgress(name)
        return write_results(out, scenario, experiment.run(progress))
    base, variants = series
    scenarios = [(variant.label, load_scenario(base, {**variant.overrides, **overrides}))
                 for variant in variants]
    rows = []
    for label, scenario in scenarios:
        experiment = build_experiment(scenario)
        history = experiment.run(None if quiet else TrialProgress(f"{name} {label}"))
        write_results(out / label, scenario, history)
        rows.append(table_row(label, history))
    table = markdown_table(rows)
    (out / "table.md").write_text(table + "\n")
    (out / "series.json").write_text(json.dumps({"series": name, "base": base, "rows": rows},
                                                indent=2, default=_json_number) + "\n")
    print(table)
    return out


def _json_number(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value
