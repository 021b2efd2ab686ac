"""Table formatting: small errors keep their significant digits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_sdre.study import markdown_table, table_row
from drake_sdre.tables import falls_every_trial, millimetres
from drake_sdre.trials import TrialHistory, TrialRecord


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
