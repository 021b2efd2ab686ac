"""The progress bar of run, series and sweep: one line per trial, with its error and
timing.
"""

from __future__ import annotations

import sys
from typing import TextIO

from drake_sdre.experiments.trials import TrialRecord
from drake_sdre.results.tables import millimetres

__all__ = [
    "ProgressBar",
    "timing_text",
]


class ProgressBar:
    """A dependency-free progress bar on stderr, one line per step (redrawn in place on a
    terminal); called with each trial's record, or advanced by ``step`` for sweep points.

    Args:
        label: what is running (e.g. the scenario's name).
        stream: where to write (stderr by default).
        width: the bar's width in characters.
    """

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30):
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self._in_place = hasattr(self.stream, "isatty") and self.stream.isatty()

    def step(self, done: int, total: int, text: str, *, keep: bool = False) -> None:
        """Draws the bar at ``done`` of ``total`` with ``text``; ``keep`` ends the line even
        on a terminal (the last step, or one that failed)."""
        filled = round(self.width * done / total)
        bar = "#" * filled + "." * (self.width - filled)
        line = f"{self.label} [{bar}] {text}".rstrip()
        end = "\n" if (not self._in_place or keep or done == total) else ""
        self.stream.write(("\r" if self._in_place else "") + line + end)
        self.stream.flush()

    def __call__(self, record: TrialRecord, total: int) -> None:
        """Reports one trial (the trial loop's progress callback)."""
        status = "" if record.status == "ok" else record.status
        timing = "" if record.timing is None else timing_text(record.timing) + " "
        update = ("" if record.update_time_s is None
                  else f"update {record.update_time_s:.2f} s ")
        self.step(record.trial, total, f"trial {record.trial}/{total} final error "
                  f"{millimetres(record.final_ee_error_m)} mm {record.wall_time_s:.2f} s "
                  f"{update}{timing}{status}", keep=record.status != "ok")


def timing_text(timing: dict) -> str:
    """A trial's loop timing on the wire in a few words (ms): the period's mean, 99th
    percentile and worst, the latency's median, 99th percentile and worst, the deadlines
    missed and the commands held over."""
    def ms(key: str) -> str:
        value = timing.get(key)
        return "-" if value is None else f"{1e3 * value:.3f}"

    return (f"period {ms('period_mean_s')}/{ms('period_p99_s')}/{ms('period_worst_s')} ms "
            f"latency {ms('latency_p50_s')}/{ms('latency_p99_s')}/{ms('latency_worst_s')} ms "
            f"missed {timing['missed_deadlines']} held {timing['held_commands']}")
