"""The controller on franka-sim through libfranka, timed (README "On a Franka robot").

Starts franka-sim (communication constraints enforced) in a network namespace of its own,
runs ``drake-sdre serve SCENARIO --robot franka://...`` for TRIALS trials (``--pin``:
franka-sim on CPU 0 and the controller on CPU 1, by taskset) and prints one row a trial:
the final error, the state-to-command latency (median / 99th percentile / worst, us), the
robot's success rate (lowest / mean), the commands held over and the longest run of them,
the torques clipped. Beside it the floors of this hour: LAPACK's dgeev of the arm's 28x28
Hamiltonian, the machine's own stalls (gaps over 1 ms in a busy loop of one second) and
the share of the CPUs' time the hypervisor took over the run (steal, /proc/stat).

Usage: python tests/bench_franka.py [SCENARIO] [TRIALS] [--pin]   (as root, franka-sim
installed)
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from lapack_floor import (  # noqa: E402
    cpu_times,
    dgeev_microseconds,
    stalls_per_second,
    steal_share,
)

from drake_sdre.results.store import read_summary  # noqa: E402
from tests.franka_sim_robot import drake_sdre, franka_sim  # noqa: E402


def latency_text(timing: dict) -> str:
    """A trial's state-to-command latency, "median / p99 / worst" in us."""
    return " / ".join(f"{1e6 * timing[key]:.0f}" for key in
                      ("latency_p50_s", "latency_p99_s", "latency_worst_s"))


def main(scenario: str = "franka_regulation", trials: int = 10, pin: bool = False) -> None:
    floor_before, stalls = dgeev_microseconds(28, 2000), stalls_per_second()
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out"
        with franka_sim(Path(folder)) as robot:
            pinned = []
            if pin:
                subprocess.run(["taskset", "-a", "-p", "-c", "0", str(robot.process.pid)],
                               check=True, capture_output=True)
                pinned = ["taskset", "-c", "1"]
            times = cpu_times()
            result = robot.run([*pinned, *drake_sdre(
                "serve", scenario, "--robot", robot.url, "--out", str(out), "--trials",
                str(trials), "--quiet")], capture_output=True, text=True,
                timeout=60 * trials + 120)
            steal = steal_share(times, cpu_times())
            violations = robot.text().count("communication_constraints_violation")
        records = read_summary(out)["trials"] if (out / "summary.json").is_file() else []
    floor_after = dgeev_microseconds(28, 2000)
    print(f"{scenario} on franka-sim (constraints enforced{', pinned' if pin else ''}), exit "
          f"{result.returncode}; dgeev 28x28 {floor_before:.0f} us before, {floor_after:.0f} "
          f"us after; the machine's stalls > 1 ms: {stalls[0]} in 1 s (longest "
          f"{stalls[1]:.1f} ms); steal over the run {100 * steal:.1f} %")
    if result.returncode != 0:
        print(result.stderr.strip().splitlines()[-1])
    print("| trial | status | final error (mm) | latency p50 / p99 / worst (us) | "
          "success lowest / mean | held | longest hold | clipped |")
    print("|---|---|---|---|---|---|---|---|")
    for record in records:
        timing = record["timing"]
        latency = latency_text(timing)
        print(f"| {record['trial']} | {record['status'][:40]} | "
              f"{1e3 * record['final_ee_error_m']:.3f} | {latency} | "
              f"{timing['min_command_success_rate']:.3f} / "
              f"{timing['mean_command_success_rate']:.4f} | {timing['held_commands']} | "
              f"{timing['longest_hold']} | {timing['clipped_commands']} |")
    print(f"communication_constraints_violation in franka-sim's log: {violations}")


if __name__ == "__main__":
    arguments = [argument for argument in sys.argv[1:] if argument != "--pin"]
    main(*(arguments[:1] or ["franka_regulation"]),
         *([int(arguments[1])] if len(arguments) > 1 else []), pin="--pin" in sys.argv)
