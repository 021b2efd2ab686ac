"""A trial's loop timing on the wire (docs/method.md §14), measured on the controller's
clock: the period between statuses as they arrive, the latency from a status's arrival to
its command's publication, the deadlines missed and the commands the robot held over.

The period is measured between consecutive statuses as they arrive. A command misses its
deadline when it is published later after its status than the robot's next status came
(its own period: the interval between the two answered statuses' robot times); a status
that was superseded by a newer one before it was answered gets no command (one command
per status: the newest). Either way the robot applied its previous command
for a period more: ``held_commands`` counts both.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LoopTiming",
]


class LoopTiming:
    """The timing of one trial's statuses."""

    def __init__(self):
        self._every_arrival: list[float] = []
        self._arrivals: list[float] = []
        self._latencies: list[float] = []
        self._robot_times: list[float] = []
        self._success_rates: list[float] = []
        self.superseded = 0

    def add(self, arrival: float, published: float, robot_time: float,
            success_rate: float) -> None:
        """Records one answered status.

        Args:
            arrival: when the status arrived (s, the controller's monotonic clock).
            published: when its command was published (s, the same clock).
            robot_time: the status's robot time (s).
            success_rate: the status's command success rate.
        """
        self._every_arrival.append(arrival)
        self._arrivals.append(arrival)
        self._latencies.append(published - arrival)
        self._robot_times.append(robot_time)
        self._success_rates.append(success_rate)

    def supersede(self, arrival: float) -> None:
        """Records a status left unanswered because a newer one had come (``arrival``: when
        it arrived)."""
        self._every_arrival.append(arrival)
        self.superseded += 1

    def summary(self) -> dict:
        """The record's ``timing``: the counts and, in s, the period's mean, 99th
        percentile and worst, the latency's median, 99th percentile and worst; None where
        fewer than two statuses came (a period) or none was answered (a latency). The period
        is between consecutive statuses, answered or superseded."""
        latencies = np.asarray(self._latencies)
        periods = np.diff(np.sort(np.asarray(self._every_arrival)))
        deadlines = np.diff(np.asarray(self._robot_times))
        missed = int(np.count_nonzero(latencies[:-1] > deadlines)) if deadlines.size else 0

        def statistic(values: np.ndarray, function) -> float | None:
            return float(function(values)) if values.size else None

        return {
            "statuses": len(self._every_arrival),
            "period_mean_s": statistic(periods, np.mean),
            "period_p99_s": statistic(periods, lambda x: np.percentile(x, 99)),
            "period_worst_s": statistic(periods, np.max),
            "latency_p50_s": statistic(latencies, np.median),
            "latency_p99_s": statistic(latencies, lambda x: np.percentile(x, 99)),
            "latency_worst_s": statistic(latencies, np.max),
            "missed_deadlines": missed,
            "superseded_statuses": self.superseded,
            "held_commands": missed + self.superseded,
            "min_command_success_rate": statistic(np.asarray(self._success_rates), np.min),
        }
