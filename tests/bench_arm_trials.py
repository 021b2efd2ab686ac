"""Benchmark: one 4-s robot_regulation trial on every arm of example-robot-data, timed
beside the source's 3-DoF regulation trial in the same run (docs/method.md §16).

    .venv/bin/python tests/bench_arm_trials.py [--repeats 2] [ARM ...]

Prints a table: the arm, N, the bandwidth its weights took (and what lowered it), the
loop's fastest mode along the trial (closed and open loop), the joints' largest speed at
t_f, the longest time a joint sat at its effort limit, the median wall time of a trial
and its ratio to the 3-DoF trial's (timed just before it: the machine's speed drifts), and
LAPACK's dgeev of the arm's 4N x 4N Hamiltonian (the floor of one evaluation) beside it.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from example_arms import EXAMPLE_ARMS, arm_settings
from lapack_floor import dgeev_microseconds
from test_arm_tuning import fastest_modes

from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario


def trial_seconds(experiment, repeats: int):
    """The median wall time of ``repeats`` trials and the last trial's history."""
    times, history = [], None
    for _ in range(repeats):
        history = experiment.runner.run(1, experiment.rule)
        times.append(history.records[0].wall_time_s)
    return statistics.median(times), history


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arms", nargs="*", default=list(EXAMPLE_ARMS))
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args()
    reference = build_experiment(load_scenario("regulation", {"trials": 1}))
    rows = []
    for name in arguments.arms:
        three_dof, _ = trial_seconds(reference, arguments.repeats)
        experiment = build_experiment(load_scenario("robot_regulation",
                                                    arm_settings(name, trials=1)))
        seconds, history = trial_seconds(experiment, arguments.repeats)
        record, data = history.records[0], history.data[0]
        closed, open_loop = fastest_modes(experiment, data)
        weights = experiment.arm_weights
        size = experiment.controlled.controller_model.num_coordinates
        rows.append((name, size, weights.omega / (2 * math.pi), weights.limited_by or "-",
                     closed.max(), open_loop.max(), np.abs(data.velocity[:, -1]).max(),
                     max(record.effort_limit_time_s), seconds, three_dof, record.evaluations,
                     dgeev_microseconds(4 * size)))
    print(f"3-DoF regulation trial: 4 s, continuous plant and controller; dgeev 12x12 "
          f"{dgeev_microseconds(12):.1f} us")
    print("| arm | N | bandwidth (Hz) | lowered by | fastest mode closed / open (1/s) "
          "| max abs(v(t_f)) (rad/s) | at effort limit (s) | s / trial | 3-DoF s / trial "
          "| ratio | evaluations | dgeev 4N (us) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, size, hertz, limited, closed, open_loop, speed, at_limit, seconds, three_dof,
         evaluations, floor) in rows:
        print(f"| {name} | {size} | {hertz:.3g} | {limited} | {closed:.4g} / {open_loop:.4g} "
              f"| {speed:.2e} | {at_limit:.3f} | {seconds:.2f} | {three_dof:.2f} "
              f"| {seconds / three_dof:.2f} | {evaluations} | {floor:.1f} |")


if __name__ == "__main__":
    main()
