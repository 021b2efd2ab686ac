"""The floor the benchmarks print beside their times: LAPACK's dgeev of a matrix the size
of the arm's Hamiltonian (this machine's speed moves 2-3x between hours)."""

from __future__ import annotations

import statistics
import time

import numpy as np
from scipy.linalg import lapack


def dgeev_microseconds(order: int, repeats: int = 300) -> float:
    """The median time of LAPACK's dgeev on a random order x order matrix (right vectors)."""
    matrix = np.random.default_rng(0).normal(size=(order, order))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        lapack.dgeev(matrix, compute_vl=0)
        times.append(time.perf_counter() - start)
    return 1e6 * statistics.median(times)
