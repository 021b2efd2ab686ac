"""One controller sample on the wire, timed lever by lever (README "On a Franka robot").

For ``franka_regulation`` (the FR3, 7 joints, h = 1 ms) the command of one sample is timed
along a motion sampled at 1 ms, in three ways: a Simulator advanced to each sample (what
the wire did before), the diagram's discrete update called directly (ControlStep), and
that with the Riccati solve
warm-started from the previous sample, the three in turn at each sample so that each
sees the same moment of the machine. Beside them the floors: LAPACK's dgeev of the 28x28
Hamiltonian and of the 14x14 closed loop.

Usage: python tests/bench_sample.py [SAMPLES]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from lapack_floor import dgeev_microseconds  # noqa: E402

from drake_sdre.experiments.scenario_loading import load_scenario  # noqa: E402
from drake_sdre.experiments.wire_side import build_wire_experiment  # noqa: E402
from drake_sdre.wire.control_step import ControlStep  # noqa: E402


def _motion(setup, samples: int) -> np.ndarray:
    """States along a smooth move from the start by 0.3 rad a joint over the samples."""
    size = setup.model.num_coordinates
    start = setup.initial_state[:size]
    s = np.linspace(0.0, 1.0, samples)[:, None]
    duration = samples * setup.sample_period
    speed = 0.3 * (6 * s - 6 * s**2) / duration * np.ones(size)
    return np.hstack([start + 0.3 * (3 * s**2 - 2 * s**3), speed])


class _Stepped:
    """The diagram stepped by its discrete update (ControlStep), warm-started or not."""

    def __init__(self, warm: bool):
        setup = build_wire_experiment(load_scenario("franka_regulation",
                                                    {"controller.warm_start": warm}))
        size = setup.model.num_coordinates
        self.setup = setup
        self._step = ControlStep(setup.control, size, robot_gravity=True)
        self._step.set_table(setup.grid, np.zeros((size, setup.grid.size)))

    def start(self, state: np.ndarray) -> None:
        self._step.start(state)

    def __call__(self, time_s: float, state: np.ndarray) -> np.ndarray:
        return self._step.step(time_s, state)


class _Simulated:
    """A Simulator advanced to each sample, the state fixed on the input before."""

    def __init__(self):
        setup = build_wire_experiment(load_scenario("franka_regulation"))
        size = setup.model.num_coordinates
        diagram = setup.control.diagram
        self._simulator = Simulator(diagram)
        self._context = self._simulator.get_mutable_context()
        setup.control.feedforward.SetTable(
            setup.control.feedforward.GetMyMutableContextFromRoot(self._context), setup.grid,
            np.zeros((size, setup.grid.size)))
        self._port = diagram.GetInputPort("estimated_state")
        self._control = diagram.GetOutputPort("control")
        self._gravity = diagram.GetOutputPort("gravity")

    def start(self, state: np.ndarray) -> None:
        self._fixed = self._port.FixValue(self._context, state)
        self._simulator.Initialize()

    def __call__(self, time_s: float, state: np.ndarray) -> np.ndarray:
        self._fixed.GetMutableData().get_mutable_value().SetFromVector(state)
        self._simulator.AdvanceTo(time_s)
        self._simulator.AdvancePendingEvents()  # the sample at time_s
        return self._control.Eval(self._context) - self._gravity.Eval(self._context)


def main(samples: int = 3000) -> None:
    paths = {"Simulator.AdvanceTo": _Simulated(), "discrete update": _Stepped(False),
             "discrete update, warm start": _Stepped(True)}
    setup = paths["discrete update"].setup
    h = setup.sample_period
    states = _motion(setup, samples)
    for path in paths.values():
        path.start(states[0])
        path(h, states[0])  # the kernels loaded
    times = {name: np.empty(samples - 2) for name in paths}
    commands = {}
    names = list(paths)
    worst = dict.fromkeys(names, 0.0)  # the warm start's largest difference from the full solve's
    largest = 0.0  # the largest command
    floors = {28: [], 14: []}
    for k in range(2, samples):
        if k % 500 == 0:
            for size in floors:
                floors[size].append(dgeev_microseconds(size, 200))
        for name in names[k % 3:] + names[:k % 3]:  # the order rotated
            began = time.perf_counter_ns()
            commands[name] = paths[name](k * h, states[k])
            times[name][k - 2] = (time.perf_counter_ns() - began) / 1e3
        reference = commands["discrete update"]
        for name in names[2:]:
            worst[name] = max(worst[name], np.abs(commands[name] - reference).max())
        largest = max(largest, np.abs(reference).max())
    print(f"franka_regulation, one sample's command (us), {samples - 2} samples along a "
          f"0.3 rad move, the three paths in turn at each; dgeev 28x28 "
          f"{min(floors[28]):.0f}-{max(floors[28]):.0f} us, 14x14 "
          f"{min(floors[14]):.0f}-{max(floors[14]):.0f} us beside")
    print("| path | median | p99 | worst | median / dgeev 28x28 | command against the full "
          "solve's (largest difference / largest command) |")
    print("|---|---|---|---|---|---|")
    floor = float(np.median(floors[28]))
    for name in names:
        print(f"| {name} | {np.median(times[name]):.0f} | "
              f"{np.percentile(times[name], 99):.0f} | {times[name].max():.0f} | "
              f"{np.median(times[name]) / floor:.2f} | "
              f"{'-' if name != names[2] else f'{worst[name] / largest:.1e}'} |")


def kernels(samples: int = 3000) -> None:
    """The Riccati kernels alone along the same move: the full solve (compiled_gains) and
    the warm start (warm_gains) in turn at each sample, with dgeev beside."""
    from drake_sdre.control import riccati_kernels
    from drake_sdre.control.scaling_law import r_law_time_to_go
    from drake_sdre.model import tree_kernels

    setup = build_wire_experiment(load_scenario("franka_regulation"))
    model, size, h = setup.model, setup.model.num_coordinates, setup.sample_period
    controller = setup.control.controller
    parameters = controller.GetParameters(controller.CreateDefaultContext())
    tree = model.compiled_tree()
    states = _motion(setup, samples)
    r = parameters.r0

    def arguments(k: int) -> tuple:
        mass, coriolis = tree_kernels.mass_and_coriolis(states[k, :size], states[k, size:],
                                                        tree)
        tau = max(parameters.t_final - k * h, 0.0)
        return (mass, coriolis, model.damping_matrix, parameters.riccati_weight_inverse(r),
                parameters.Q, parameters.F, parameters.R0 / r, tau,
                r_law_time_to_go(tau, parameters.r_law))

    steady_state, modes = riccati_kernels.compiled_gains(*arguments(0))[0][-1], None
    times = {"full": [], "warm": []}
    floors = []
    for k in range(1, samples):
        if k % 500 == 0:
            floors.append(dgeev_microseconds(28, 200))
        given = arguments(k)
        began = time.perf_counter_ns()
        riccati_kernels.compiled_gains(*given)
        times["full"].append(time.perf_counter_ns() - began)
        began = time.perf_counter_ns()
        (gains, *_), modes = riccati_kernels.warm_gains(*given, steady_state, modes)
        times["warm"].append(time.perf_counter_ns() - began)
        assert gains[0] == riccati_kernels.MODAL_OK, k
        steady_state = gains[-1]
    floor = float(np.median(floors))
    print(f"the Riccati kernels (us), {samples - 1} samples; dgeev 28x28 "
          f"{min(floors):.0f}-{max(floors):.0f} us beside")
    print("| kernel | median | p99 | median / dgeev 28x28 |")
    print("|---|---|---|---|")
    for name, label in (("full", "compiled_gains (dgeev of the 28x28 Hamiltonian)"),
                        ("warm", "warm_gains (chord steps, dgeev of the 14x14 loop)")):
        values = np.array(times[name]) / 1e3
        print(f"| {label} | {np.median(values):.0f} | {np.percentile(values, 99):.0f} | "
              f"{np.median(values) / floor:.2f} |")


if __name__ == "__main__":
    kernels(*(int(argument) for argument in sys.argv[1:2]))
    main(*(int(argument) for argument in sys.argv[1:2]))
