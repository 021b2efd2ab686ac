"""The trial loop (docs/method.md §8): one built diagram, reset and re-run per trial.

Per trial: a fresh integrator configuration (so trials are bitwise repeatable), time 0,
the plant's settings and initial state, the current feedforward table, cleared logs, then
Simulator.Initialize() (the controller's initialization event resets r and its
estimator) and AdvanceTo(t_f). The logs are resampled onto the table grid, the metrics
of §9 computed, and the learning rule produces the next table. A trial that diverges
(non-finite or out-of-bound state, torque or r; a Riccati or integrator failure) ends
with a recorded reason; the loop stops there and keeps the history and the last good
table.

With a SampleTiming (docs/method.md §10, vp_experiment) each trial has its own sample
instants, drawn before it runs and set in the scheduled systems and as the feedforward
table's grid; its table and data are indexed by sample, and it runs to its last instant.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from drake_sdre.core.errors import StoreError, error_detail
from drake_sdre.experiments.diagram import ControlledPlant
from drake_sdre.learning.rules import LearningRule
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.model.sample_timing import SampleTiming

# What a run calls as each trial ends: record, table run with, data, table learned from it.
TrialSink = Callable[["TrialRecord", np.ndarray, TrialData, "np.ndarray | None"], None]

__all__ = [
    "DivergenceBounds",
    "KeptLogs",
    "TrialHistory",
    "TrialRecord",
    "TrialRunner",
    "TrialSink",
    "learned_table",
    "trial_data",
    "trial_record",
]


@dataclasses.dataclass(frozen=True)
class DivergenceBounds:
    """The bounds beyond which a trial is stopped as diverged.

    Attributes:
        max_abs_velocity: |v_i| (rad/s or m/s).
        max_abs_torque: |u_i| as the plant applies it (N m or N): the commanded torque
            clipped at the actuators' effort limits (a command beyond a limit saturates,
            recorded as the trial's time at the limit, and is no divergence).
        max_scaling: r.
    """

    max_abs_velocity: float = 100.0
    max_abs_torque: float = 1e4
    max_scaling: float = 1e6

    def exceeded(self, state: np.ndarray, torque: np.ndarray, effort_limits: np.ndarray,
                 scaling: float | None = None) -> str | None:
        """Which bound a state and command exceed (or a non-finite value), else None.

        Args:
            state: [q; v]; torque: the commanded torque; effort_limits: the actuators'
                limits (the torque is judged as applied, clipped at them); scaling: r, or
                None where the controller has none.
        """
        # "not (x <= bound)" also catches NaN
        if not (np.isfinite(state).all() and np.isfinite(torque).all()):
            return "non-finite state or torque"
        if not np.abs(state[state.size // 2:]).max() <= self.max_abs_velocity:
            return f"|v| exceeded {self.max_abs_velocity:g}"
        if not np.minimum(np.abs(torque), effort_limits).max() <= self.max_abs_torque:
            return f"|u| exceeded {self.max_abs_torque:g}"
        if scaling is not None and not scaling <= self.max_scaling:
            return f"r exceeded {self.max_scaling:g}"
        return None


@dataclasses.dataclass
class TrialRecord:
    """The metrics of one trial (docs/method.md §9); ``as_summary`` gives the §12 schema.

    ``effort_limit_time_s`` is how long each joint's commanded torque sat at or beyond
    its effort limit (the plant applies at most the limit); ``outside_joint_limits`` names
    the joints whose position left their limits during the trial; ``effort_integral`` is
    the effort of the commanded torque, the integral of u^T u over the trial (N^2 m^2 s,
    the trapezoid rule on the grid; None where no torque was logged). ``timing`` is a trial's
    loop timing on the wire (``drake_sdre.wire.loop_timing``; None in one process).
    """

    trial: int
    status: str
    final_ee_error_m: float
    final_joint_error: float
    final_velocity_error: float
    rms_ee_error_m: float | None
    max_ee_error_m: float | None
    max_abs_torque: list[float]
    max_scaling: float
    scaling_saturation_time_s: float | None
    evaluations: int | None
    wall_time_s: float
    effort_limit_time_s: list[float] = dataclasses.field(default_factory=list)
    outside_joint_limits: list[str] = dataclasses.field(default_factory=list)
    timing: dict | None = None
    update_time_s: float | None = None
    effort_integral: float | None = None

    def as_summary(self) -> dict:
        """Returns the record as a JSON-ready dict (NaN becomes None)."""
        def clean(value):
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, list):
                return [clean(item) for item in value]
            return value

        return {key: clean(value) for key, value in dataclasses.asdict(self).items()}

    @classmethod
    def from_summary(cls, summary: dict) -> TrialRecord:
        """The inverse of ``as_summary``: None becomes NaN again in the float metrics."""
        def restore(value):
            return math.nan if value is None else value

        row = dict(summary)
        for key in _NAN_METRICS:
            row[key] = restore(row[key])
        row["max_abs_torque"] = [restore(value) for value in row["max_abs_torque"]]
        return cls(**row)


# The logs of signals that change between samples (the rest are held from each sample on).
_CONTINUOUS_LOGS = ("state", "desired")

# The logs that only some diagrams have: None in TrialData where absent.
_OPTIONAL_LOGS = ("sensed", "actuator_command")

# The float metrics that are NaN where they do not apply (no r under a PD controller) or
# could not be measured (a trial that stopped).
_NAN_METRICS = ("final_ee_error_m", "final_joint_error", "final_velocity_error",
                "max_scaling")


class KeptLogs(enum.StrEnum):
    """Which trials' logs and tables a saved history keeps (every record is kept)."""

    ALL = "all"
    FIRST_LAST = "first_last"
    NONE = "none"  # the records and the last good table only


@dataclasses.dataclass
class TrialHistory:
    """Every trial's record, table and resampled logs.

    Attributes:
        grid: the table grid (K,): times (s), or sample numbers 0, 1, ... under a
            SampleTiming (each trial's instants are then its data's ``times``).
        records: one TrialRecord per trial run.
        tables: the feedforward H (N x K) each trial used.
        data: each trial's TrialData.
        last_good_table: the table learned from the last trial that completed.
        logged_trials: the numbers of the trials that ``tables`` and ``data`` hold, in
            order (every trial, unless loaded from a history saved with fewer).
    """

    grid: np.ndarray
    records: list[TrialRecord] = dataclasses.field(default_factory=list)
    tables: list[np.ndarray] = dataclasses.field(default_factory=list)
    data: list[TrialData] = dataclasses.field(default_factory=list)
    last_good_table: np.ndarray | None = None
    logged_trials: list[int] | None = None

    def trials_with_logs(self) -> list[int]:
        """The trial numbers whose tables and data this history holds."""
        if self.logged_trials is not None:
            return list(self.logged_trials)
        return [record.trial for record in self.records[: len(self.data)]]

    def final_errors(self) -> np.ndarray:
        """The final end-effector error (m) per trial."""
        return np.array([record.final_ee_error_m for record in self.records])

    def save(self, path: str | Path | BinaryIO, kept: KeptLogs = KeptLogs.ALL) -> None:
        """Writes the history to ``path`` (a file or a binary stream; a compressed .npz).

        Args:
            path: where to write.
            kept: whose logs to keep: every trial's, the first and the last trial's, or
                none (the records and the last good table alone).
        """
        kept = KeptLogs(kept)
        numbers = self.trials_with_logs()
        if kept is KeptLogs.FIRST_LAST:
            chosen = sorted({numbers[0], numbers[-1]}) if numbers else []
        else:
            chosen = numbers if kept is KeptLogs.ALL else []
        arrays = {"grid": self.grid,
                  "records": np.array(json.dumps([r.as_summary() for r in self.records])),
                  "last_good_table": (self.last_good_table if self.last_good_table is not None
                                      else np.zeros((0, 0))),
                  "logged_trials": np.array(chosen, dtype=np.int64)}
        for number, table, data in zip(numbers, self.tables, self.data, strict=True):
            if number not in chosen:
                continue
            arrays[f"trial{number}/table"] = table
            for name, value in data.arrays().items():
                arrays[f"trial{number}/{name}"] = value
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> TrialHistory:
        """Reads a history written by ``save``.

        Raises:
            StoreError: the file is missing, truncated or damaged, or is not a history;
                the message names it and what is wrong.
        """
        try:
            return cls._read(path)
        except (OSError, EOFError, ValueError, KeyError, TypeError,
                zipfile.BadZipFile) as error:
            raise StoreError(f"{path}: not a readable history ({error_detail(error)})"
                             ) from None

    @classmethod
    def _read(cls, path: str | Path) -> TrialHistory:
        with np.load(path) as archive:
            records = [TrialRecord.from_summary(row)
                       for row in json.loads(str(archive["records"]))]
            history = cls(grid=archive["grid"], records=records)
            last = archive["last_good_table"]
            history.last_good_table = last if last.size else None
            fields = [field.name for field in dataclasses.fields(TrialData)]
            numbers = (archive["logged_trials"].tolist() if "logged_trials" in archive
                       else [record.trial for record in records])
            history.logged_trials = numbers
            for number in numbers:
                prefix = f"trial{number}/"
                history.tables.append(archive[prefix + "table"])
                history.data.append(TrialData(**{name: archive[prefix + name]
                                                 for name in fields
                                                 if prefix + name in archive}))
        return history


def _largest_logged(rows: np.ndarray) -> np.ndarray:
    """Each row's largest value but NaN (``np.nanmax``), NaN for a row of NaN only (a trial
    that failed at its first step), without NumPy's all-NaN warning."""
    logged = ~np.isnan(rows)
    largest = np.max(np.where(logged, rows, -np.inf), axis=1, initial=-np.inf)
    return np.where(logged.any(axis=1), largest, np.nan)


def _held_from(times: np.ndarray, values: np.ndarray, instants: np.ndarray) -> np.ndarray:
    """A held signal's value from each instant on (sampled at t_k, it changes only there):
    the first log entry after t_k, or the last entry (x+ at the trial's end) for the end."""
    indices = np.minimum(np.searchsorted(times, instants, side="right"), times.size - 1)
    return values[:, indices]


class TrialRunner:
    """Runs trials on one built diagram and Simulator (built once, reset per trial)."""

    def __init__(self, controlled: ControlledPlant, initial_state, t_final: float | None = None,
                 grid=None, *, simulator_config: SimulatorConfig | None = None,
                 bounds: DivergenceBounds | None = None, tracking: bool = False,
                 scaling_limit: float | None = None,
                 sample_timing: SampleTiming | None = None):
        """
        Args:
            controlled: the built diagram.
            initial_state: x(0) = [q; v] of the simulated plant.
            t_final: t_f (s), > 0 (None under a SampleTiming: each trial ends at its last
                instant, and the attribute ``t_final`` is None).
            grid: the table grid (s), from 0 to t_f (None under a SampleTiming).
            simulator_config: the integrator (default: Drake's SimulatorConfig(), error-controlled
                RK3 at accuracy 1e-4 without real-time pacing, docs/method.md §11 e).
            bounds: the divergence bounds.
            tracking: report the RMS and max end-effector error over the trial.
            scaling_limit: r_max of a saturating r law (its first-saturation time is recorded).
            sample_timing: irregular samples: each trial runs over its own instants, the
                table indexed by sample (needs scheduled systems in ``controlled`` and a
                zero-order-hold feedforward).
        """
        size = controlled.controller_model.num_coordinates
        self._initial_state = np.asarray(initial_state, dtype=float)
        if self._initial_state.shape != (2 * size,) or not np.all(
                np.isfinite(self._initial_state)):
            raise ValueError(f"the initial state must be {2 * size} finite numbers, got "
                             f"{self._initial_state}")
        self.sample_timing = sample_timing
        if sample_timing is not None:
            if t_final is not None or grid is not None:
                raise ValueError("give t_final and grid, or a sample_timing, not both")
            if not controlled.scheduled_systems:
                raise ValueError("a sample_timing needs systems built with a sample tick")
            self._grid = np.arange(sample_timing.samples + 1, dtype=float)
        else:
            if t_final is None or not (math.isfinite(t_final) and t_final > 0):
                raise ValueError(f"t_final must be > 0, got {t_final}")
            self._grid = np.asarray(grid, dtype=float)
            if self._grid[0] != 0.0 or abs(self._grid[-1] - t_final) > 1e-12:
                raise ValueError("the grid must run from 0 to t_final")
        self.controlled = controlled
        self.t_final = None if sample_timing is not None else float(t_final)
        self.size = size
        self.simulator_config = simulator_config or SimulatorConfig()
        self.bounds = bounds or DivergenceBounds()
        self.tracking = tracking
        self.scaling_limit = scaling_limit
        self.simulator = Simulator(controlled.diagram)
        root = self.simulator.get_context()  # the same Context every trial (reset in place)
        scaled = "scaling" in controlled.loggers
        self._monitored_contexts = (
            controlled.plant.GetMyContextFromRoot(root),
            controlled.torque_sum.GetMyContextFromRoot(root),
            controlled.controller.GetMyContextFromRoot(root) if scaled else None)
        self._scaling_port = (controlled.controller.GetOutputPort("scaling") if scaled
                              else None)
        self.simulator.set_monitor(self._monitor)
        self._failure: str | None = None
        self._trial_times = self._grid
        self._effort_limits = controlled.plant_model.effort_limits()
        self._table_limits = controlled.controller_model.effort_limits()[:, None]

    @property
    def grid(self) -> np.ndarray:
        """The table grid."""
        return self._grid

    def _monitor(self, root_context):
        controlled = self.controlled
        plant_context, torque_context, controller_context = self._monitored_contexts
        state = controlled.robot_state(plant_context)
        torque = controlled.torque_sum.get_output_port().Eval(torque_context)
        scaling = (None if controller_context is None
                   else self._scaling_port.Eval(controller_context)[0])
        reason = self.bounds.exceeded(state, torque, self._effort_limits, scaling)
        if reason is None:
            return EventStatus.Succeeded()
        self._failure = f"diverged at t = {root_context.get_time():.4f} s: {reason}"
        return EventStatus.Failed(controlled.diagram, self._failure)

    def trial_times(self, number: int) -> np.ndarray:
        """The times (s) of trial ``number``'s table columns: the grid, or its instants."""
        if self.sample_timing is None:
            return self._grid
        return self.sample_timing.instants(number)

    def _reset(self, table: np.ndarray, number: int) -> None:
        controlled = self.controlled
        ApplySimulatorConfig(self.simulator_config, self.simulator)
        root = self.simulator.get_mutable_context()
        root.SetTime(0.0)
        controlled.apply_plant_settings(root)
        controlled.reset_plant_state(controlled.plant.GetMyMutableContextFromRoot(root),
                                     self._initial_state)
        self._trial_times = self.trial_times(number)
        if self.sample_timing is not None:
            controlled.set_sample_instants(root, self._trial_times)
        controlled.feedforward.SetTable(
            controlled.feedforward.GetMyMutableContextFromRoot(root), self._trial_times, table)
        for logger in controlled.loggers.values():
            logger.FindMutableLog(root).Clear()

    def _resample(self) -> TrialData:
        root = self.simulator.get_context()
        logs = {}
        for name, logger in self.controlled.loggers.items():
            log = logger.FindLog(root)
            logs[name] = (log.sample_times(), log.data())
        return trial_data(self._trial_times, logs, self.size,
                          held=self.sample_timing is not None)

    def _record(self, number: int, status: str, data: TrialData, wall_time: float,
                evaluations: int | None) -> TrialRecord:
        return trial_record(self.controlled.plant_model, number, status, data, wall_time,
                            evaluations, tracking=self.tracking,
                            scaling_limit=self.scaling_limit)

    def run_trial(self, table: np.ndarray, number: int = 1) -> tuple[TrialRecord, TrialData]:
        """Runs one trial with feedforward ``table`` (N x K).

        Returns:
            The record (status "ok" or the reason it stopped) and the resampled data.
        """
        self._reset(table, number)
        self._failure = None
        controller = self.controlled.controller
        if hasattr(controller, "evaluation_count"):
            controller.evaluation_count = 0
        status = "ok"
        start = time.perf_counter()
        try:
            self.simulator.Initialize()
            self.simulator.AdvanceTo(self._trial_times[-1])
            if self.sample_timing is not None:  # the reading at t_f, the final error's
                self.simulator.AdvancePendingEvents()
        except (RuntimeError, ArithmeticError, ValueError) as error:
            status = self._failure or f"failed: {str(error).splitlines()[0]}"
        wall_time = time.perf_counter() - start
        data = self._resample()
        evaluations = getattr(controller, "evaluation_count", None)
        return self._record(number, status, data, wall_time, evaluations), data

    def run(self, trials: int, rule: LearningRule, initial_table: np.ndarray | None = None,
            progress: Callable[[TrialRecord, int], None] | None = None, *,
            resumed: TrialHistory | None = None,
            on_trial: TrialSink | None = None) -> TrialHistory:
        """Runs up to ``trials`` trials, learning between them.

        Args:
            trials: the number of trials, >= 1.
            rule: the learning rule.
            initial_table: H^1 (N x K; zeros if None).
            progress: called with each trial's record and the total.
            resumed: the finished trials of an interrupted run (``TrialStore.begin``): the
                run carries on from the next trial with their last good table
                (``initial_table`` is then unused), to the numbers of an uninterrupted run.
            on_trial: called as each trial ends, before the next begins, with its record,
                the table it ran with, its data and the table learned from it (None where
                the run stops there): ``TrialStore.save_trial``.

        Returns:
            The TrialHistory (it ends at the first trial that did not complete).
        """
        if trials < 1:
            raise ValueError(f"trials must be >= 1, got {trials}")
        if resumed is not None and resumed.records:
            history, table = resumed, resumed.last_good_table
        else:
            table = (np.zeros((self.size, self._grid.size)) if initial_table is None
                     else np.asarray(initial_table, dtype=float))
            history = TrialHistory(grid=self._grid.copy(), last_good_table=table.copy())
        for number in range(len(history.records) + 1, trials + 1):
            record, data = self.run_trial(table, number)
            history.records.append(record)
            history.tables.append(table.copy())
            history.data.append(data)
            learned = (learned_table(rule, table, data, self._table_limits[:, 0], record)
                       if record.status == "ok" else None)
            if on_trial is not None:
                on_trial(record, table, data, learned)
            if progress is not None:
                progress(record, trials)
            if learned is None:
                break
            table = learned
            history.last_good_table = table.copy()
        return history


def trial_data(grid: np.ndarray, logs: dict[str, tuple[np.ndarray, np.ndarray]], size: int,
               held: bool) -> TrialData:
    """A trial's logs on its table grid.

    Args:
        grid: the times (s) of the table's columns.
        logs: name -> (sample times (n,), values (rows x n)) for the names logged ("state",
            "desired", "torque", "gains", "scaling", "lyapunov", "scaling_rates",
            "sensed", "actuator_command"); a missing name is NaN (None for the optional
            ones), a log without samples (a trial that failed at its first step) NaN.
        size: N.
        held: every log but the state and the desired state holds its value from each
            sample on (read at the grid's instants); else all are interpolated linearly.

    Returns:
        The TrialData.
    """
    def on_grid(name: str, rows: int) -> np.ndarray | None:
        if name not in logs:
            return None if name in _OPTIONAL_LOGS else np.full((rows, grid.size), np.nan)
        times, values = logs[name]
        if times.size == 0:  # the trial failed before its first step
            return np.full((rows, grid.size), np.nan)
        if held and name not in _CONTINUOUS_LOGS:
            return _held_from(times, values, grid)
        return np.array([np.interp(grid, times, row, right=np.nan) for row in values])

    state, desired = on_grid("state", 2 * size), on_grid("desired", 2 * size)
    sensed = on_grid("sensed", 2 * size)
    sensed_position, sensed_velocity = ((None, None) if sensed is None
                                        else (sensed[:size], sensed[size:]))
    gains = on_grid("gains", 2 * size * size)
    gains = gains.T.reshape(grid.size, 2, size, size)
    return TrialData(times=grid.copy(), position=state[:size], velocity=state[size:],
                     desired_position=desired[:size], desired_velocity=desired[size:],
                     torque=on_grid("torque", size), position_gain=gains[:, 0],
                     velocity_gain=gains[:, 1], scaling=on_grid("scaling", 1)[0],
                     lyapunov=on_grid("lyapunov", 1)[0],
                     scaling_rates=on_grid("scaling_rates", 2),
                     sensed_position=sensed_position, sensed_velocity=sensed_velocity,
                     actuator_command=on_grid("actuator_command", size))


def trial_record(model, number: int, status: str, data: TrialData, wall_time: float,
                 evaluations: int | None, *, tracking: bool = False,
                 scaling_limit: float | None = None, timing: dict | None = None
                 ) -> TrialRecord:
    """The metrics of docs/method.md §9 from a trial's data.

    Args:
        model: a ManipulatorModel of the robot (its kinematics and limits).
        number, status, wall_time, evaluations, timing: as the record's.
        data: the trial's TrialData.
        tracking: the RMS and max end-effector error over the trial too.
        scaling_limit: r_max of a saturating r law (its first saturation is recorded).

    Returns:
        The TrialRecord.
    """
    valid = np.all(np.isfinite(data.position), axis=0)
    last = int(np.flatnonzero(valid)[-1]) if valid.any() else 0
    # The end-effector error over the whole trial for tracking, at its end otherwise.
    indices = np.flatnonzero(valid) if tracking else [last]
    distance = np.linalg.norm(
        model.end_effector_positions(data.position[:, indices])
        - model.end_effector_positions(data.desired_position[:, indices]),
        axis=0) if valid.any() else np.array([np.nan])
    saturation = None
    if scaling_limit is not None:
        saturated = np.flatnonzero(data.scaling >= scaling_limit * (1 - 1e-9))
        saturation = float(data.times[saturated[0]]) if saturated.size else None
    finite_scaling = data.scaling[np.isfinite(data.scaling)]
    at_limit = np.abs(np.nan_to_num(data.torque)) >= model.effort_limits()[:, None]
    lower, upper = model.position_limits()
    positions = data.position[:, valid]
    outside = np.any((positions < lower[:, None]) | (positions > upper[:, None]), axis=1)
    return TrialRecord(
        trial=number, status=status,
        final_ee_error_m=float(distance[-1]),
        final_joint_error=float(np.linalg.norm(data.position_error[:, last])),
        final_velocity_error=float(np.linalg.norm(data.velocity_error[:, last])),
        rms_ee_error_m=float(np.sqrt(np.mean(distance**2))) if tracking else None,
        max_ee_error_m=float(np.max(distance)) if tracking else None,
        max_abs_torque=_largest_logged(np.abs(data.torque)).tolist(),
        max_scaling=float(finite_scaling.max()) if finite_scaling.size else math.nan,
        scaling_saturation_time_s=saturation, evaluations=evaluations,
        wall_time_s=wall_time,
        effort_limit_time_s=np.sum(np.diff(data.times) * at_limit[:, :-1], axis=1).tolist(),
        outside_joint_limits=[name for name, out in zip(
            model.joint_names(), outside, strict=True) if out],
        timing=timing, effort_integral=_effort_integral(data))


def _effort_integral(data: TrialData) -> float | None:
    """The integral of u^T u over the logged part of the trial (the trapezoid rule)."""
    power = np.sum(data.torque ** 2, axis=0)
    logged = np.isfinite(power)
    if np.count_nonzero(logged) < 2:
        return None
    return float(np.trapezoid(power[logged], data.times[logged]))


def learned_table(rule: LearningRule, table: np.ndarray, data: TrialData,
                  effort_limits: np.ndarray, record: TrialRecord) -> np.ndarray | None:
    """The next trial's table: the rule's update, clipped at the effort limits (no rule
    winds up past them, docs/method.md §7); the seconds it took go into
    ``record.update_time_s``.

    Returns:
        The table, or None where the rule failed (a ValueError, ArithmeticError or
        RuntimeError: a singular sensitivity, a model loop's trial that Drake could not
        finish); ``record.status`` then names the failure and the run ends with this
        trial, kept.
    """
    limits = np.asarray(effort_limits, dtype=float)[:, None]
    start = time.perf_counter()
    try:
        learned = np.clip(rule.update(table, data), -limits, limits)
    except (ValueError, ArithmeticError, RuntimeError) as error:
        record.status = f"learning failed: {str(error).splitlines()[0]}"
        return None
    finally:
        record.update_time_s = time.perf_counter() - start
    return learned
