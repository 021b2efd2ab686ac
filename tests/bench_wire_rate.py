"""The 7-DoF FR3 served on LCM at a robot's rate against sim-robot (README "On a Franka
robot"): TRIALS trials of ``franka_regulation`` with the robot's status every PERIOD s, in
a network namespace of their own, one row a trial (statuses, missed deadlines, commands
held over, the latency's median / 99th percentile / worst, the mean period), LAPACK's
dgeev of the arm's 28x28 Hamiltonian timed before and after, the share of the CPUs' time
the hypervisor took over the run (steal) beside. The simulated plant has no
rotor inertia, so the return move's inertia floor (set for franka-sim's armature) is off.

Usage: python tests/bench_wire_rate.py [TRIALS] [PERIOD]   (as root: network namespaces)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from bench_franka import latency_text  # noqa: E402
from lapack_floor import cpu_times, dgeev_microseconds, steal_share  # noqa: E402
from test_wire import _on_the_wire  # noqa: E402


def main(trials: int = 2, period: float = 0.001) -> None:
    before, times = dgeev_microseconds(28), cpu_times()
    with tempfile.TemporaryDirectory() as folder:
        records = _on_the_wire(Path(folder), "franka_regulation", trials,
                               {"wire.status_period": period,
                                "wire.return_inertia_floor": 0.0}, 0)
    steal = steal_share(times, cpu_times())
    after = dgeev_microseconds(28)
    print(f"franka_regulation on LCM against sim-robot, status every {1e3 * period:g} ms; "
          f"dgeev 28x28 {before:.0f} us before, {after:.0f} us after; steal over the run "
          f"{100 * steal:.1f} %")
    print("| trial | status | statuses | missed deadlines | held | latency p50 / p99 / worst "
          "(us) | mean period (us) |")
    print("|---|---|---|---|---|---|---|")
    for record in records:
        timing = record["timing"]
        latency = latency_text(timing)
        missed = timing["missed_deadlines"]
        print(f"| {record['trial']} | {record['status'][:40]} | {timing['statuses']} | "
              f"{missed} ({100 * missed / timing['statuses']:.0f} %) | "
              f"{timing['held_commands']} | {latency} | {1e6 * timing['period_mean_s']:.0f} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2,
         float(sys.argv[2]) if len(sys.argv) > 2 else 0.001)
