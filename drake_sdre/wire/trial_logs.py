"""A wire trial's per-sample logs, in arrays allocated before the trial (docs/method.md
§14), and the trial's TrialData on its grid from them."""

from __future__ import annotations

import numpy as np

from drake_sdre.experiments.trials import TrialRecord, trial_data, trial_record
from drake_sdre.learning.trial_data import TrialData

__all__ = [
    "TrialLogs",
    "wire_trial",
]

LOG_NAMES = {"desired_state": "desired", "control": "torque"}  # trial_data's names
HELD_LOGS = ("torque", "gains", "scaling", "lyapunov", "scaling_rates")


def _on_grid(times: np.ndarray, values: np.ndarray, grid: np.ndarray, held: bool,
             resolution: float) -> np.ndarray:
    """A log of one value per sample on the table grid: held from each sample on, or
    interpolated (the state read at the samples)."""
    if held:
        index = np.searchsorted(times, grid + 1e-6 * resolution, side="right") - 1
        return values[:, np.clip(index, 0, times.size - 1)]
    return np.array([np.interp(grid, times, row, right=np.nan) for row in values])


class TrialLogs:
    """The samples of one trial: their instants and, per name, one column a sample."""

    def __init__(self, sizes: dict[str, int], capacity: int):
        """
        Args:
            sizes: log name ("state", "torque", "desired", "gains", ...) -> its rows.
            capacity: the samples to allocate for (past it the arrays grow by doubling).
        """
        capacity = max(1, capacity)
        self.times = np.full(capacity, np.nan)
        self.values = {name: np.full((rows, capacity), np.nan) for name, rows in sizes.items()}
        self.count = 0

    def add(self, time: float) -> int:
        """Opens the column of a sample at ``time`` (s); returns its index, to write each
        log's column into ``values[name][:, index]``."""
        if self.count == self.times.size:
            self.times = np.concatenate([self.times, np.full_like(self.times, np.nan)])
            self.values = {name: np.hstack([rows, np.full_like(rows, np.nan)])
                           for name, rows in self.values.items()}
        self.times[self.count] = time
        self.count += 1
        return self.count - 1

    def data(self, grid: np.ndarray, size: int, sample_period: float,
             scheduled: bool) -> TrialData:
        """The trial's TrialData on ``grid`` (the table's), or under a SampleTiming on the
        trial's instants (those a trial that stopped did not reach a period h apart, its
        values there NaN, as in process).

        Args:
            grid: the table grid (s).
            size: N.
            sample_period: h (s).
            scheduled: the samples are the bench's irregular instants.
        """
        count = self.count
        times = self.times[:count]
        if scheduled:
            start = times[-1] if count else -sample_period
            grid = np.concatenate([times, start + sample_period
                                   * np.arange(1, grid.size - count + 1)])
        gridded = {}
        for name, rows in self.values.items():
            if count == 0:
                continue
            values = rows[:, :count]
            if scheduled:
                values = np.pad(values, ((0, 0), (0, grid.size - count)),
                                constant_values=np.nan)
            else:
                values = _on_grid(times, values, grid, name in HELD_LOGS, sample_period)
            gridded[name] = (grid, values)
        return trial_data(grid, gridded, size, held=False)


def wire_trial(setup, number: int, status: str, logs: TrialLogs, timing_summary: dict,
               wall_time: float, scheduled: bool) -> tuple[TrialRecord, TrialData]:
    """A wire trial's record and data from its logs (both transports' ending).

    Args:
        setup: the WireExperiment.
        number: the trial's number.
        status: "ok" or the reason it stopped.
        logs: the trial's logs.
        timing_summary: ``LoopTiming.summary()``.
        wall_time: the trial's wall time (s).
        scheduled: the samples are the bench's irregular instants.
    """
    data = logs.data(setup.grid, setup.model.num_coordinates, setup.sample_period, scheduled)
    record = trial_record(setup.model, number, status, data, wall_time,
                          getattr(setup.control.controller, "evaluation_count", None),
                          tracking=setup.tracking, scaling_limit=setup.scaling_limit,
                          timing=timing_summary)
    return record, data
