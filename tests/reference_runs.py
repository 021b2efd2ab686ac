"""Stored regulation runs that later work must reproduce (tests/data/regulation_reference_*.json).

Each case is the regulation scenario, 2 trials, with the settings in CASES; a stored file
holds the per-trial metrics and the logs at a few grid indices. The files were rewritten
with the eigenvector Riccati form (the default since issue 12, docs/method.md §3): its
rounding, and that of the LAPACK calls that replaced numpy.linalg's, moved the earlier
files' numbers by at most 3e-10 (metrics, logs) and 2e-7 (the learned table), normwise.
Regenerate a case (only when a change of the numbers is intended, and say why in the
commit) with

    python tests/reference_runs.py CASE
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.trials import TrialHistory

DATA = Path(__file__).parent / "data"
GRID_INDICES = [0, 500, 1500, 2950, 3500, 4000]
CASES = {
    "current": ({"trials": 2}, "regulation, 2 trials, default settings (the Riccati "
                "equation at the current r, docs/method.md §11 a; the eigenvector form)"),
    "nominal": ({"trials": 2, "riccati_weight": "nominal"}, "regulation, 2 trials, the "
                "nominal Riccati weight (the default before issue 10; the eigenvector "
                "form)"),
}
RECORD_KEYS = ("final_ee_error_m", "final_joint_error", "max_scaling")


def reference_path(case: str) -> Path:
    """The stored file of ``case``."""
    return DATA / f"regulation_reference_{case}.json"


def run_case(case: str, riccati_form: str = "eigenvector") -> TrialHistory:
    """Runs ``case`` with the current code and the given Riccati form."""
    overrides, _ = CASES[case]
    return build_experiment(load_scenario(
        "regulation", {**overrides, "riccati_form": riccati_form})).run()


def summarize(history: TrialHistory) -> dict:
    """What a stored file holds: the trials' metrics and the logs at GRID_INDICES."""
    picks = GRID_INDICES
    return {
        "trials": [{**{key: getattr(record, key) for key in RECORD_KEYS},
                    "max_abs_torque": list(record.max_abs_torque)}
                   for record in history.records],
        "grid_indices": picks,
        "position": [data.position[:, picks].tolist() for data in history.data],
        "scaling": [data.scaling[picks].tolist() for data in history.data],
        "position_gain": [data.position_gain[picks].tolist() for data in history.data],
        "last_good_table": history.last_good_table[:, picks].tolist(),
    }


def main(case: str) -> None:
    """Writes the stored file of ``case`` from the current code."""
    stored = {"description": CASES[case][1], **summarize(run_case(case))}
    reference_path(case).write_text(json.dumps(stored, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1])
