"""``drake-sdre serve`` and ``sim-robot``: a scenario's trials with the robot on LCM or on
a Franka robot's own protocol (docs/method.md §14).

``serve`` writes into the results store of ``run`` (summary.json, history.npz, the plots)
and the loop timing of every trial (loop_timing.npz, loop_timing.png: the latency per
cycle and the robot's command success rate). Each finished trial is saved at once in
OUT/.serve/ (its data, the table it ran with, the next table, its record and its cycles'
timing, one file written atomically), with the run's settings in plan.json; when the run
stops before its last trial (the robot stopped or faulted, an interrupt), the results of
the finished trials are written and ``--resume`` carries on from the next trial with the
last good table. A run that ends (every trial, or one that diverged) leaves no .serve
folder.
"""

from __future__ import annotations

import gc
import io
import json
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.lcm import DrakeLcm

from drake_sdre.errors import RobotFaultError, ScenarioError, StoreError, error_detail
from drake_sdre.experiment import build_simulated_robot, build_wire_experiment, results_bytes
from drake_sdre.results import (
    atomic_write,
    check_free_space,
    output_lock,
    prepare_output_folder,
    write_results,
)
from drake_sdre.scenario import Scenario
from drake_sdre.trial_data import TrialData
from drake_sdre.trials import KeptLogs, TrialHistory, TrialRecord, learned_table
from drake_sdre.wire.controller_node import ControllerNode
from drake_sdre.wire.robot import RobotReport, SimulatedRobot, status_intervals

__all__ = [
    "ServeStore",
    "lcm_link",
    "run_robot",
    "serve",
]

_PLAN = "plan.json"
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


def _comparable(scenario: Scenario) -> dict:
    settings = json.loads(json.dumps(scenario.settings(), default=str))
    settings.pop("trials")
    return settings


class ServeStore:
    """The unfinished trials of a ``serve`` run, in OUT/.serve/."""

    def __init__(self, out: Path):
        self.folder = Path(out) / ".serve"
        self.cycles: list[dict[str, np.ndarray]] = []  # each stored trial's loop timing

    def trial_files(self) -> list[Path]:
        """The finished trials' files, in order."""
        return sorted(self.folder.glob("trial-*.npz"))

    def begin(self, scenario: Scenario, grid: np.ndarray, resume: bool) -> TrialHistory:
        """The history to carry on from: empty for a new run, the stored trials with
        ``resume``.

        Raises:
            ScenarioError: an unfinished run is there and no ``resume``; ``resume`` with
                nothing to resume, or with other settings than the stored run's.
            StoreError: a stored trial does not load.
        """
        if not resume:
            if self.trial_files():
                raise ScenarioError(f"{self.folder.parent} holds an unfinished serve run "
                                    f"({len(self.trial_files())} trials); give --resume to "
                                    "carry on, or choose another --out")
            shutil.rmtree(self.folder, ignore_errors=True)
            self.folder.mkdir()
            atomic_write(self.folder / _PLAN, (json.dumps(
                {"scenario": scenario.name, "settings": _comparable(scenario)}, indent=2)
                + "\n").encode())
            return TrialHistory(grid=grid.copy())
        plan_path = self.folder / _PLAN
        if not plan_path.is_file():
            raise ScenarioError(f"nothing to resume in {self.folder.parent} (no unfinished "
                                "serve run); run without --resume")
        try:
            plan = json.loads(plan_path.read_text())
        except (OSError, ValueError) as error:
            raise StoreError(f"{plan_path}: not a readable plan ({error_detail(error)})"
                             ) from None
        mine = _comparable(scenario)
        for key, value in plan["settings"].items():
            if mine.get(key) != value:
                raise ScenarioError(f"--resume: the stored run has {key} = {value!r}, this "
                                    f"one {mine.get(key)!r}; resume with the same settings")
        history = TrialHistory(grid=grid.copy())
        for path in self.trial_files():
            record, table, data, next_table, cycles = self._read(path)
            history.records.append(record)
            history.tables.append(table)
            history.data.append(data)
            self.cycles.append(cycles)
            if next_table is not None:  # a trial the robot stopped keeps the last good one
                history.last_good_table = next_table
        return history

    def save_trial(self, record: TrialRecord, table: np.ndarray, data: TrialData,
                   next_table: np.ndarray | None,
                   cycles: dict[str, np.ndarray] | None = None) -> None:
        """Stores one finished trial (atomically), with its cycles' timing
        (``LoopTiming.cycles``)."""
        buffer = io.BytesIO()
        np.savez(buffer, record=np.array(json.dumps(record.as_summary())), table=table,
                 next_table=np.zeros((0, 0)) if next_table is None else next_table,
                 **{f"data/{name}": value for name, value in data.arrays().items()},
                 **{f"cycles/{name}": value for name, value in (cycles or {}).items()})
        atomic_write(self.folder / f"trial-{record.trial:04d}.npz", buffer.getvalue())
        self.cycles.append(dict(cycles or {}))

    @staticmethod
    def _read(path: Path):
        try:
            with np.load(path) as archive:
                record = TrialRecord.from_summary(json.loads(str(archive["record"])))
                data = TrialData(**{name.partition("/")[2]: archive[name]
                                    for name in archive.files if name.startswith("data/")})
                next_table = archive["next_table"]
                cycles = {name.partition("/")[2]: archive[name] for name in archive.files
                          if name.startswith("cycles/")}
                return (record, archive["table"], data,
                        next_table if next_table.size else None, cycles)
        except (OSError, EOFError, ValueError, KeyError, TypeError,
                zipfile.BadZipFile) as error:
            raise StoreError(f"{path}: not a readable trial ({error_detail(error)})"
                             ) from None

    def finish(self) -> None:
        """Removes the unfinished-run files (the run's results are written)."""
        shutil.rmtree(self.folder, ignore_errors=True)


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
        store = ServeStore(out)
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
    from drake_sdre import plots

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
