"""Number formatting shared by the series and sweep tables."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

__all__ = [
    "falls_every_trial",
    "millimetres",
    "yes_no",
]


def millimetres(value_m: float | None) -> str:
    """A length in metres as millimetres for a table: three decimals from 1 mm up, three
    significant digits below (so 5.4e-6 m reads 0.00539, not 0.005), "—" for a missing or
    non-finite value."""
    if value_m is None or not math.isfinite(value_m):
        return "—"
    value = 1e3 * value_m
    return f"{value:.3f}" if abs(value) >= 1.0 else f"{value:#.3g}"


def falls_every_trial(statuses: Sequence[str], errors: Sequence[float]) -> bool | None:
    """Whether every trial finished ("ok") and each final error is below the one before:
    the convergence test of docs/method.md §11 f. None for fewer than two trials."""
    if len(statuses) < 2:
        return None
    return (all(status == "ok" for status in statuses)
            and all(later < earlier for earlier, later in itertools.pairwise(errors)))


def yes_no(value: bool | None) -> str:
    """A table cell for a yes/no value that may not apply."""
    return {True: "yes", False: "no", None: "—"}[value]
