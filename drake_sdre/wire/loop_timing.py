"""A trial's loop timing on the wire (docs/method.md §14), measured on the controller's
clock: the period between statuses as they arrive, the latency from a status's arrival to
its command's publication, the deadlines missed and the commands the robot held over.

The period is measured between consecutive statuses as they arrive. A command misses its
deadline when it is published later after its status than the robot's next status came
(its own period: the interval between the two answered statuses' robot times); a status
that was superseded by a newer one before it was answered gets no command (one command
per status: the newest), and a robot cycle whose status never came (its robot time
skipped) none either. Each way the robot applied its previous command for a period
more: ``held_commands`` counts them, ``longest_hold`` the longest run of them in a row
(a Franka robot stops after 20).

Each cycle is written into arrays allocated before the trial (``capacity`` cycles; past
that they grow by doubling), so the loop allocates nothing.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LoopTiming",
]

_FIELDS = ("arrival", "latency", "robot_time", "success_rate")
SUCCESS_WINDOW = 100  # commands a robot's success rate is over (libfranka's, the LCM robot's)


class LoopTiming:
    """The timing of one trial's statuses."""

    def __init__(self, capacity: int = 1024, period: float | None = None):
        """
        Args:
            capacity: the cycles to allocate for.
            period: the robot's period (s), whose skipped cycles count as held (None: every
                cycle's status came).
        """
        self._values = np.full((len(_FIELDS), max(1, capacity)), np.nan)
        self._clipped = np.zeros(max(1, capacity), dtype=bool)
        self._count = 0
        self._superseded: list[float] = []
        self._period = period

    def add(self, arrival: float, published: float, robot_time: float,
            success_rate: float, clipped: bool = False) -> None:
        """Records one answered status.

        Args:
            arrival: when the status arrived (s, the controller's monotonic clock).
            published: when its command was published (s, the same clock).
            robot_time: the status's robot time (s).
            success_rate: the status's command success rate.
            clipped: the command was clipped to the effort limits.
        """
        if self._count == self._clipped.size:
            self._values = np.hstack([self._values, np.full_like(self._values, np.nan)])
            self._clipped = np.concatenate([self._clipped, np.zeros_like(self._clipped)])
        column = self._values[:, self._count]
        column[0] = arrival
        column[1] = published - arrival
        column[2] = robot_time
        column[3] = success_rate
        self._clipped[self._count] = clipped
        self._count += 1

    def supersede(self, arrival: float) -> None:
        """Records a status left unanswered because a newer one had come (``arrival``: when
        it arrived)."""
        self._superseded.append(arrival)

    def cycles(self) -> dict[str, np.ndarray]:
        """Per answered status: ``latency`` (s), ``robot_time`` (s), ``success_rate``."""
        count = self._count
        return {name: self._values[index, :count].copy()
                for index, name in enumerate(_FIELDS) if name != "arrival"}

    def _held(self, latencies: np.ndarray, robot_times: np.ndarray,
              missed: np.ndarray) -> tuple[int, int]:
        """(robot cycles skipped, the longest run of held commands)."""
        if self._period is None or robot_times.size == 0:
            runs = np.diff(np.flatnonzero(np.concatenate([[True], ~missed, [True]]))) - 1
            return 0, int(runs.max()) if runs.size else 0
        cycle = np.round((robot_times - robot_times[0]) / self._period).astype(np.int64)
        answered = np.zeros(cycle[-1] + 1, dtype=bool)
        answered[cycle[:-1][~missed]] = True
        answered[cycle[-1]] = True  # the last command ends the trial: nothing follows it
        skipped = int(cycle[-1] + 1 - cycle.size)
        runs = np.diff(np.flatnonzero(np.concatenate([[True], answered, [True]]))) - 1
        return skipped, int(runs.max()) if runs.size else 0

    def summary(self) -> dict:
        """The record's ``timing``: the counts and, in s, the period's mean, 99th
        percentile and worst, the latency's median, 99th percentile and worst; None where
        fewer than two statuses came (a period) or none was answered (a latency). The period
        is between consecutive statuses, answered or superseded. The success rates are the
        robot's, lowest and mean over the statuses from the SUCCESS_WINDOW-th on (before
        it the robot's window is not full: its first rate is 0, no command having come),
        over all where there are fewer."""
        count = self._count
        arrivals, latencies, robot_times, rates = self._values[:, :count]
        periods = np.diff(np.sort(np.concatenate([arrivals, self._superseded])))
        deadlines = np.diff(robot_times)
        missed = latencies[:-1] > deadlines
        skipped, longest = self._held(latencies, robot_times, missed)
        superseded = len(self._superseded)
        full = rates[SUCCESS_WINDOW - 1:] if count >= SUCCESS_WINDOW else rates

        def statistic(values: np.ndarray, function) -> float | None:
            return float(function(values)) if values.size else None

        return {
            "statuses": count + superseded,
            "period_mean_s": statistic(periods, np.mean),
            "period_p99_s": statistic(periods, lambda x: np.percentile(x, 99)),
            "period_worst_s": statistic(periods, np.max),
            "latency_p50_s": statistic(latencies, np.median),
            "latency_p99_s": statistic(latencies, lambda x: np.percentile(x, 99)),
            "latency_worst_s": statistic(latencies, np.max),
            "missed_deadlines": int(np.count_nonzero(missed)),
            "superseded_statuses": superseded,
            "skipped_cycles": skipped,
            "held_commands": int(np.count_nonzero(missed)) + superseded + skipped,
            "longest_hold": longest,
            "clipped_commands": int(np.count_nonzero(self._clipped[:count])),
            "min_command_success_rate": statistic(full, np.min),
            "mean_command_success_rate": statistic(full, np.mean),
        }
