"""The regulation's numbers against a stored run: performance work must not change them.

tests/data/regulation_reference.json was written by the code before the performance work
(2 trials, default settings); a change beyond 1e-9 relative fails here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from drake_sdre.experiment import build_experiment
from drake_sdre.scenario import load_scenario

REFERENCE = json.loads((Path(__file__).parent / "data" / "regulation_reference.json").read_text())


def test_regulation_matches_the_stored_run():
    history = build_experiment(load_scenario("regulation", {"trials": 2})).run()
    picks = REFERENCE["grid_indices"]
    for record, stored in zip(history.records, REFERENCE["trials"], strict=True):
        for key in ("final_ee_error_m", "final_joint_error", "max_scaling"):
            np.testing.assert_allclose(getattr(record, key), stored[key], rtol=1e-9, atol=0)
        np.testing.assert_allclose(record.max_abs_torque, stored["max_abs_torque"], rtol=1e-9)
    for index, data in enumerate(history.data):
        np.testing.assert_allclose(data.position[:, picks], REFERENCE["position"][index],
                                   rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(data.scaling[picks], REFERENCE["scaling"][index], rtol=1e-9)
        np.testing.assert_allclose(data.position_gain[picks], REFERENCE["position_gain"][index],
                                   rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(history.last_good_table[:, picks], REFERENCE["last_good_table"],
                               rtol=1e-9, atol=1e-12)
