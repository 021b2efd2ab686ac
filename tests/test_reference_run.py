"""The regulation's numbers against stored runs: work that is not meant to change the
numbers must keep them (tests/reference_runs.py says how they were made).

Two cases: the default (Riccati at the current r) and the nominal weight, which was the
default before. Both files were written with the eigenvector Riccati form on the NumPy path
(the default until issue 22) on an earlier machine. What is held at 1e-9, normwise: the
trials' metrics, the logged positions, gains K_SP and scaling r, on both evaluation paths
(drake_sdre.control.kernels). The learned table is held at 1e-6: it is made of the gains times
the final velocity error e'(t_f), which the stiff end of the trial (K(tau) -> F in the last
milliseconds) makes sensitive to rounding. Measured: a relative perturbation of 1e-15 in
every Riccati gain moves e'(t_f) of trial 2 by up to 5e-7 relative and the table by ~2e-8;
the unchanged NumPy path on a second machine (other CPU, other BLAS kernels) moved the table
by 1.6e-7 and the metrics by at most 1e-10 (docs/method.md §12). The robust form computes
the same gains to ~1e-13 (tests/test_riccati.py) and is held to the same files at 1e-6.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from reference_runs import CASES, RECORD_KEYS, reference_path, run_case, summarize

from drake_sdre.control.kernels import KernelPath, path_override

HELD = 1e-9  # metrics and logs, relative, normwise
TABLE_HELD = 1e-6  # the learned table (see above)


@pytest.mark.parametrize("path", list(KernelPath))
@pytest.mark.parametrize("case", sorted(CASES))
def test_regulation_matches_the_stored_run(case, path):
    if path is KernelPath.NUMBA:
        pytest.importorskip("numba")
    stored = json.loads(reference_path(case).read_text())
    with path_override(path):
        summary = summarize(run_case(case))
    assert summary["grid_indices"] == stored["grid_indices"]
    ours, expected = _arrays(summary), _arrays(stored)
    assert ours.keys() == expected.keys()
    for key, values in expected.items():
        tolerance = TABLE_HELD if key == "last_good_table" else HELD
        difference = np.linalg.norm(ours[key] - values) / np.linalg.norm(values)
        assert difference <= tolerance, (key, difference)


def _arrays(summary: dict) -> dict[str, np.ndarray]:
    """A stored summary's numbers, one array per trial and kind."""
    assert len(summary["trials"]) == 2
    arrays = {"last_good_table": np.asarray(summary["last_good_table"], dtype=float)}
    for kind in ("position", "position_gain", "scaling"):
        for index, values in enumerate(summary[kind]):
            arrays[f"trial {index + 1} {kind}"] = np.asarray(values, dtype=float)
    for index, record in enumerate(summary["trials"]):
        for key in (*RECORD_KEYS, "max_abs_torque"):
            arrays[f"trial {index + 1} {key}"] = np.asarray(record[key], dtype=float)
    return arrays


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_robust_form_reproduces_the_stored_run_to_rounding(case):
    stored = _arrays(json.loads(reference_path(case).read_text()))
    ours = _arrays(summarize(run_case(case, "robust")))
    for key, expected in stored.items():
        difference = np.max(np.abs(ours[key] - expected)) / np.max(np.abs(expected))
        assert difference <= 1e-6, (key, difference)
