"""Number formatting shared by the series and sweep tables."""

from __future__ import annotations

import math


def millimetres(value_m: float | None) -> str:
    """A length in metres as millimetres for a table: three decimals from 1 mm up, three
    significant digits below (so 5.4e-6 m reads 0.00539, not 0.005), "—" for a missing or
    non-finite value."""
    if value_m is None or not math.isfinite(value_m):
        return "—"
    value = 1e3 * value_m
    return f"{value:.3f}" if abs(value) >= 1.0 else f"{value:#.3g}"
