"""A scenario's table grid, and what its trials hold in memory and write to disk."""

from __future__ import annotations

import os

import numpy as np

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trials import KeptLogs

__all__ = [
    "history_bytes",
    "results_bytes",
]


def _grid(scenario: Scenario, size: int) -> np.ndarray:
    steps = scenario.t_final / scenario.grid_step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ScenarioError(f"grid_step {scenario.grid_step} does not divide t_final "
                            f"{scenario.t_final}")
    points = (scenario.bench.samples + 1 if scenario.bench.irregular_sampling
              else round(steps) + 1)
    _check_memory(scenario, size, points)
    return np.linspace(0.0, scenario.t_final, round(steps) + 1)


def results_bytes(trials: int, size: int, points: int,
                  kept: KeptLogs = KeptLogs.ALL) -> int:
    """An upper bound on what a run writes for ``trials`` trials of ``size`` joints on
    ``points`` grid points: the trial store's files, kept until the results are written
    (``drake_sdre.results.trial_store``: every trial's signals, its table and the next one,
    float64, uncompressed), history.npz uncompressed (each logged trial's signals and
    table) and 16 MB for the plots, the summary and the animation."""
    per_trial = 8 * points * (7 + 9 * size + 2 * size * size)
    logged = {KeptLogs.ALL: trials, KeptLogs.FIRST_LAST: min(trials, 2),
              KeptLogs.NONE: 0}[KeptLogs(kept)]
    stored = trials * (per_trial + 8 * points * size)
    return stored + logged * per_trial + 16_000_000


def history_bytes(trials: int, size: int, points: int) -> int:
    """The bytes a TrialHistory of ``trials`` trials holds: per trial its table and the
    logs resampled on ``points`` grid points (state, desired state, torque, the two gain
    matrices, r, V, the rates, the sensed state and the actuator command)."""
    rows = size + 2 * size + 2 * size + size + 2 * size * size + 4 + 2 * size + size
    return 8 * rows * points * trials


def _check_memory(scenario: Scenario, size: int, points: int) -> None:
    """Refuses settings whose trial history cannot fit in half the machine's memory."""
    needed = history_bytes(scenario.trials, size, points)
    available = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if needed > available / 2:
        raise ScenarioError(
            f"the trials' logs would need {needed / 2**30:.3g} GiB ({scenario.trials} trials "
            f"x {points} grid points), more than half of this machine's "
            f"{available / 2**30:.3g} GiB; raise grid_step, shorten t_final or run fewer "
            "trials")
