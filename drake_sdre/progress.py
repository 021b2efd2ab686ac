"""A dependency-free progress bar over trials, written to stderr."""

from __future__ import annotations

import sys
from typing import TextIO

from drake_sdre.trials import TrialRecord

__all__ = [
    "TrialProgress",
]


class TrialProgress:
    """Prints one bar line per trial (redrawn in place on a terminal).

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

    def __call__(self, record: TrialRecord, total: int) -> None:
        """Reports ``record`` of ``total`` trials."""
        filled = round(self.width * record.trial / total)
        bar = "#" * filled + "." * (self.width - filled)
        text = (f"{self.label} [{bar}] trial {record.trial}/{total} "
                f"final error {1e3 * record.final_ee_error_m:.3f} mm "
                f"{record.wall_time_s:.2f} s {'' if record.status == 'ok' else record.status}")
        end = "\n" if (not self._in_place or record.trial == total
                       or record.status != "ok") else ""
        self.stream.write(("\r" if self._in_place else "") + text.rstrip() + end)
        self.stream.flush()
