"""The floors the benchmarks print beside their times: LAPACK's dgeev of a matrix the size
of the arm's Hamiltonian (this machine's speed moves 2-3x between hours) and, for the
real-time loops, the machine's own stalls and the CPU time its hypervisor takes (steal)."""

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


def stalls_per_second(duration: float = 1.0) -> tuple[int, float]:
    """(gaps over 1 ms, the longest in ms) in a busy loop of ``duration`` s."""
    stamps = []
    end = time.perf_counter() + duration
    while (now := time.perf_counter()) < end:
        stamps.append(now)
    gaps = np.diff(stamps)
    return int(np.count_nonzero(gaps > 1e-3)), 1e3 * float(gaps.max())


def cpu_times() -> np.ndarray:
    """The machine's CPU times so far (/proc/stat's first line: user ... steal), jiffies."""
    with open("/proc/stat") as stat:
        return np.array(stat.readline().split()[1:9], dtype=float)


def steal_share(before: np.ndarray, after: np.ndarray) -> float:
    """The share of the CPUs' time the hypervisor took (steal) between two cpu_times."""
    spent = after - before
    return float(spent[7] / spent.sum())
