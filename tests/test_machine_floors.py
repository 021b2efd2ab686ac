"""The floors the benchmarks print beside their times (tests/lapack_floor.py)."""

from __future__ import annotations

import numpy as np
from lapack_floor import cpu_times, steal_share


def test_the_steal_share_is_the_stolen_jiffies_over_all_spent_between_two_readings():
    before = np.array([100, 0, 50, 1000, 0, 0, 0, 10], dtype=float)
    after = np.array([160, 0, 70, 1100, 0, 0, 0, 30], dtype=float)  # 200 spent, 20 stolen
    assert steal_share(before, after) == 0.1


def test_the_cpu_times_are_the_eight_counters_of_proc_stat_and_never_fall():
    first = cpu_times()
    np.sum(np.arange(1_000_000))  # some time spent
    second = cpu_times()
    assert first.shape == second.shape == (8,)
    with open("/proc/stat") as stat:
        fields = stat.readline().split()
    assert fields[0] == "cpu" and len(fields) >= 9
    assert np.all(second >= first)
