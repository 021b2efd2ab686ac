"""``drake-sdre serve`` and ``sim-robot``: a scenario's trials with the robot on LCM or on
a Franka robot's own protocol (docs/method.md §14).

``serve`` writes into the results store of ``run`` (summary.json, history.npz, the plots)
and the loop timing of every trial (loop_timing.npz, loop_timing.png: the latency per
cycle and the robot's command success rate). Each finished trial is saved at once in
OUT/.serve/ (``drake_sdre.results.trial_store``, with its cycles' timing); when the run
stops before its last trial (the robot stopped or faulted, an interrupt), the results of
the finished trials are written and ``--resume`` carries on from the next trial with the
last good table. A run that ends (every trial, or one that diverged) leaves no .serve
folder.
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.lcm import DrakeLcm

from drake_sdre.core.errors import RobotFaultError, ScenarioError, error_detail
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trial_grid import results_bytes
from drake_sdre.experiments.trials import KeptLogs, TrialHistory, TrialRecord, learned_table
from drake_sdre.experiments.wire_side import build_simulated_robot, build_wire_experiment
from drake_sdre.results.store import (
    check_free_space,
    output_lock,
    prepare_output_folder,
    write_results,
)
from drake_sdre.results.trial_store import TrialStore
from drake_sdre.wire.controller_node import ControllerNode
from drake_sdre.wire.robot import RobotReport, SimulatedRobot, status_intervals

__all__ = [
    "lcm_link",
    "run_robot",
    "serve",
]

LCM_PROVIDERS = ("udpm", "mpudpm", "memq", "tcpq", "file")  # the URL schemes LCM knows
LIBFRANKA_BUDGET = 300e-6  # s of the user's code from state to command (libfranka's docs)
LIBFRANKA_SUCCESS_FLOOR = 0.95  # libfranka calls a lower command success rate insufficient


def lcm_link(url: str | None) -> DrakeLcm:
    """Drake's LCM at ``url`` (None: LCM's default, udpm://239.255.76.67:7667?ttl=0).

    Raises:
        ScenarioError: the URL names no LCM provider, or LCM refuses it.
    """
    if url is not None and url.partition("://")[0] not in LCM_PROVIDERS:
        raise ScenarioError(f"--lcm {url}: LCM has no such provider (a URL starts "
                            f"{', '.join(name + '://' for name in LCM_PROVIDERS)})")
    try:
        return DrakeLcm() if url is None else DrakeLcm(url)
    except RuntimeError as error:
        raise ScenarioError(f"--lcm {url}: {error_detail(error)}") from None


def serve(scenario: Scenario, out: Path, *, lcm_url: str | None = None,
          robot_url: str | None = None, resume: bool = False,
          progress: Callable[[TrialRecord, int], None] | None = None, html: bool = False,
          kept: KeptLogs = KeptLogs.ALL, say: Callable[[str], None] | None = None
          ) -> TrialHistory:
    """Runs ``scenario``'s trials with the robot on LCM, or with ``robot_url``
    (``franka://HOST``) on a Franka robot, and writes them into ``out``.

    Returns:
        The history (every trial, the resumed ones first).

    Raises:
        ScenarioError: bad settings, nothing to resume, a refused LCM URL or robot URL
            (before anything runs).
        RobotUnreachableError: nothing answers at the robot's address (nothing ran).
        WireError: the link failed mid-run, or the robot stopped a trial
            (RobotFaultError); the finished trials are written first and ``--resume``
            carries on.
        KeyboardInterrupt: an interrupt (the finished trials are written first).
    """
    setup = build_wire_experiment(scenario)
    scenario = setup.scenario
    if robot_url is not None and lcm_url is not None:
        raise ScenarioError("give --lcm or --robot, not both")
    check_free_space(out, results_bytes(scenario.trials, setup.model.num_coordinates,
                                        setup.grid.size, kept))
    if robot_url is not None:
        from drake_sdre.wire.franka_node import FrankaNode

        node = FrankaNode(setup, robot_url, say)
        budget, floor = LIBFRANKA_BUDGET, LIBFRANKA_SUCCESS_FLOOR
    else:
        node = ControllerNode(setup, lcm_link(lcm_url), say)
        budget, floor = setup.sample_period, None
    prepare_output_folder(out)  # after every check: bad input writes nothing
    with output_lock(out):
        store = TrialStore(out, "serve")
        history = store.begin(scenario, setup.grid, resume)
        if len(history.records) >= scenario.trials:
            raise ScenarioError(f"{out}: the stored run has {len(history.records)} trials "
                                f"already; ask for more with --trials")
        limits = setup.model.effort_limits()
        table = (history.last_good_table if history.last_good_table is not None
                 else np.zeros((setup.model.num_coordinates, setup.grid.size)))
        ended = False

        def loop_timing(folder: Path) -> None:
            _write_loop_timing(folder, store.cycles, scenario.name, budget, floor)

        try:
            node.warm_up()
            gc.freeze()  # what is built stays out of the collector's way (no long pauses)
            node.ready()
            for number in range(len(history.records) + 1, scenario.trials + 1):
                node.return_to_start()
                record, data = node.run_trial(table, number)
                next_table = (learned_table(setup.rule, table, data, limits, record)
                              if record.status == "ok" else None)
                ok = next_table is not None
                store.save_trial(record, table, data, next_table, node.last_cycles)
                history.records.append(record)
                history.tables.append(table.copy())
                history.data.append(data)
                if progress is not None:
                    progress(record, scenario.trials)
                if node.faulted:
                    node.recover()  # the reflex cleared now: the next trial can start
                    raise RobotFaultError(
                        f"trial {number}: {record.status.removeprefix('failed: ')}")
                if not ok:
                    break
                table = history.last_good_table = next_table
            ended = True
        finally:
            if history.records:
                write_results(out, scenario, history, html, kept, extra_files=loop_timing)
            if ended or not history.records:
                store.finish()
    return history


def _write_loop_timing(folder: Path, cycles: list[dict[str, np.ndarray]], title: str,
                       budget: float, floor: float | None) -> None:
    """loop_timing.npz (each trial's latency, robot time and success rate per cycle) and
    loop_timing.png."""
    from drake_sdre.results import plots

    trials = [trial for trial in cycles if trial]
    if not trials:
        return
    np.savez(folder / "loop_timing.npz", **{f"trial-{number:04d}/{name}": values
                                           for number, trial in enumerate(trials, 1)
                                           for name, values in trial.items()})
    figure = plots.loop_timing_figure(trials, title, budget, floor)
    figure.savefig(folder / "loop_timing.png", dpi=110)
    plots.plt.close(figure)


def run_robot(scenario: Scenario, *, lcm_url: str | None = None, duration: float | None = None,
              say: Callable[[str], None] | None = None) -> RobotReport:
    """Runs ``scenario``'s simulated robot on LCM (``drake-sdre sim-robot``) until
    ``duration`` of its time, or until interrupted (the report is then kept in the
    KeyboardInterrupt's ``report`` attribute).

    Raises:
        ScenarioError: bad settings or a refused LCM URL.
    """
    wire, bench = scenario.wire, scenario.bench
    robot, initial_state = build_simulated_robot(scenario)
    period = scenario.controller.sample_period or wire.status_period
    lcm = lcm_link(lcm_url)
    simulated = SimulatedRobot(
        robot, initial_state, status_intervals(period, bench.timing()), lcm,
        status_channel=wire.status_channel, command_channel=wire.command_channel,
        watchdog_time=wire.watchdog_time, latency=wire.latency,
        latency_jitter=wire.latency_jitter, encoder_counts=bench.encoder_counts or None,
        seed=bench.seed, say=say)
    try:
        return simulated.run(duration)
    except KeyboardInterrupt as interrupt:
        interrupt.report = simulated.report
        raise
