"""The regulation's numbers against stored runs: work that is not meant to change the
numbers must keep them to 1e-9 relative (tests/reference_runs.py says how they were made).

Two cases: the default (Riccati at the current r) and the nominal weight, which was the
default before. Both files were written with the eigenvector Riccati form (the default),
which must reproduce them to 1e-9. The robust form computes the same gains to ~1e-13
(tests/test_riccati.py); the closed loop carries that rounding to ~1e-10 in the logs and
~1e-7 in the learned table, so the robust form is held to the same files normwise at 1e-6.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from reference_runs import CASES, RECORD_KEYS, reference_path, run_case, summarize


@pytest.mark.parametrize("case", sorted(CASES))
def test_regulation_matches_the_stored_run(case):
    stored = json.loads(reference_path(case).read_text())
    ours = summarize(run_case(case))
    assert ours["grid_indices"] == stored["grid_indices"]
    assert len(ours["trials"]) == len(stored["trials"]) == 2
    for record, expected in zip(ours["trials"], stored["trials"], strict=True):
        for key in RECORD_KEYS:
            np.testing.assert_allclose(record[key], expected[key], rtol=1e-9, atol=0)
        np.testing.assert_allclose(record["max_abs_torque"], expected["max_abs_torque"],
                                   rtol=1e-9)
    for key in ("position", "position_gain", "last_good_table"):
        np.testing.assert_allclose(ours[key], stored[key], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours["scaling"], stored["scaling"], rtol=1e-9)


def _arrays(summary: dict) -> dict[str, np.ndarray]:
    arrays = {key: np.asarray(summary[key], dtype=float)
              for key in ("position", "position_gain", "last_good_table", "scaling")}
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
