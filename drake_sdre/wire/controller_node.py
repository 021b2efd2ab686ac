"""The controller on the wire (``drake-sdre serve``, docs/method.md §14).

One command per status: the node waits for the robot's next status and nothing else,
computes the command on the scenario's control diagram (the sampled controller, gravity
compensation, the feedforward table) and publishes it; older statuses still queued when
it looks are superseded (counted, not answered). The controller's clock is the robot's:
sample n of a trial falls at t_n = round((robot time - the trial's first) / h) h, or on
the bench's clock in whole ticks. A regularly sampled diagram is stepped by its discrete
update at t_n (``ControlStep``); under the bench's irregular instants a Simulator advances
it to just past t_n (1 ns), so that the sample at t_n runs whatever the rounding of n h.
The logs and the loop timing go into arrays allocated before the trial.

Before each trial a ReturnMove takes the robot to the trial's start and waits until it
is at rest there. A trial is recorded like one in one process (its data on the table
grid, its TrialRecord, with the loop timing); a trial that diverges or fails stops with
its reason, like one in process, and sends no further command.
"""

from __future__ import annotations

import collections
import gc
import sys
import time
from collections.abc import Callable

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import InitializeParams, Simulator

from drake_sdre.core.errors import WireError
from drake_sdre.experiments.trials import TrialRecord
from drake_sdre.experiments.wire_side import WireExperiment
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.wire.control_step import ControlStep
from drake_sdre.wire.loop_timing import LoopTiming
from drake_sdre.wire.messages import RobotMode, RobotStatus, decode_status, encode_command
from drake_sdre.wire.return_move import RestTimer, ReturnMove, at_rest
from drake_sdre.wire.trial_logs import LOG_NAMES, TrialLogs, wire_trial

__all__ = [
    "ControllerNode",
]

_PAST = 1e-9  # s past a sample's instant that the control diagram is advanced to
_CARRY_ON = InitializeParams(suppress_initialization_events=True)  # a moved clock, no reset
LISTEN_PERIODS, LISTEN_MIN = 5, 0.3  # how long ready() listens for another controller (s)
_LOGGED = ("desired_state", "control", "gains", "scaling", "lyapunov", "scaling_rates")


class ControllerNode:
    """The scenario's controller on an LCM link."""

    def __init__(self, setup: WireExperiment, lcm: DrakeLcm,
                 say: Callable[[str], None] | None = None):
        """
        Args:
            setup: the scenario's controller side (``build_wire_experiment``).
            lcm: the LCM link.
            say: where one-line reports go (default: stderr).
        """
        self._setup = setup
        self._wire = setup.scenario.wire
        self._size = setup.model.num_coordinates
        self._lcm = lcm
        self._say = say or (lambda text: print(text, file=sys.stderr, flush=True))
        self._statuses: list[tuple[float, bytes]] = []
        self._sent: collections.deque[bytes] = collections.deque(maxlen=64)
        self._foreign_commands = 0
        lcm.Subscribe(self._wire.status_channel,
                      lambda data: self._statuses.append((time.monotonic(), data)))
        lcm.Subscribe(self._wire.command_channel, self._on_command)
        diagram = setup.control.diagram
        if setup.sample_timing is None:
            self._step = ControlStep(setup.control, self._size)
            self._context = self._step.context
        else:
            self._step = None
            self._simulator = Simulator(diagram)
            self._context = self._simulator.get_mutable_context()
        self._input = diagram.GetInputPort("estimated_state")
        self._outputs = {name: diagram.GetOutputPort(name) for name in _LOGGED
                         if diagram.HasOutputPort(name)}
        self._limits = setup.model.effort_limits()
        self._no_torque = np.zeros(self._size)  # a reading judged alone
        self._bounds = setup.scenario.divergence.bounds()
        self.faulted = False  # an LCM robot reports no faults of its own
        self.last_cycles: dict[str, np.ndarray] = {}  # the last trial's LoopTiming.cycles

    def _on_command(self, data: bytes) -> None:
        if data not in self._sent:
            self._foreign_commands += 1

    def _check_alone(self) -> None:
        if self._foreign_commands:
            raise WireError(f"another controller publishes on {self._wire.command_channel} "
                            f"({self._foreign_commands} commands not ours); stop it, or give "
                            "each controller its own channels (wire.command_channel)")

    def check_channel_free(self, listen: float) -> None:
        """Listens to the command channel for ``listen`` s before the first command.

        Raises:
            WireError: another controller publishes there.
        """
        end = time.monotonic() + listen
        while (remaining := end - time.monotonic()) > 0:
            self._lcm.HandleSubscriptions(max(1, int(remaining * 1000)))
        self._check_alone()

    def recover(self) -> None:
        """Nothing to clear: an LCM robot's brakes release with the next command."""

    def ready(self) -> None:
        """Waits for the robot's first status (at most wire.return_timeout), then listens
        for another controller on the command channel.

        Raises:
            WireError: no status came, or another controller commands on the channel.
        """
        self.next_status(self._wire.return_timeout)
        self.check_channel_free(max(LISTEN_MIN, LISTEN_PERIODS * self._setup.sample_period))

    def next_status(self, timeout: float,
                    timing: LoopTiming | None = None) -> tuple[float, RobotStatus]:
        """(when it arrived, the newest status), waiting at most ``timeout`` s.

        Raises:
            WireError: no status came, a status was refused, or another controller
                commands on the channel.
        """
        deadline = time.monotonic() + timeout
        while not self._statuses:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise WireError(f"no status on {self._wire.status_channel} for {timeout:g} s: "
                                "the robot stopped or is not there")
            self._lcm.HandleSubscriptions(max(1, int(remaining * 1000)))
        self._check_alone()
        arrival, data = self._statuses[-1]
        if timing is not None:
            for older, _ in self._statuses[:-1]:
                timing.supersede(older)
        self._statuses.clear()
        return arrival, decode_status(data, self._size)

    def publish(self, status: RobotStatus, torque: np.ndarray) -> float:
        """Sends the command answering ``status``; returns when (monotonic clock)."""
        data = encode_command(status.robot_utime, torque)
        self._sent.append(data)
        self._lcm.Publish(self._wire.command_channel, data)
        return time.monotonic()

    def warm_up(self) -> None:
        """Computes two samples at the trial's start, offline (no command sent): the first
        computation loads what the controller's kernels need (hundreds of ms), which a
        trial's first sample must not wait for."""
        setup = self._setup
        table = np.zeros((self._size, setup.grid.size))
        if setup.sample_timing is None:
            self._set_table(setup.grid, table)
        step = (setup.sample_timing.tick if setup.sample_timing is not None
                else setup.sample_period)
        instants: list[float] = []
        for t in (0.0, step * max(1, round(setup.sample_period / step))):
            instants.append(t)
            self._command(t, setup.initial_state, instants, table)

    def _set_table(self, times: np.ndarray, table: np.ndarray) -> None:
        if self._step is not None:
            self._step.set_table(times, table)
            return
        feedforward = self._setup.control.feedforward
        feedforward.SetTable(feedforward.GetMyMutableContextFromRoot(self._context), times,
                             table)

    def return_to_start(self) -> None:
        """Moves the robot to the trial's start and returns once it rests there.

        Raises:
            WireError: the link failed, or the robot did not come to rest within
                wire.return_timeout.
        """
        wire, goal = self._wire, self._setup.initial_state
        _, status = self.next_status(wire.status_timeout)
        began, rest, move = status.robot_utime, RestTimer(wire.rest_time), None
        while True:
            if move is None or status.mode is RobotMode.REFLEX:  # braked: start again
                move = ReturnMove(self._setup.model, status.position, goal[:self._size],
                                  wire.return_duration, wire.return_bandwidth,
                                  wire.return_inertia_floor)
                moved = status.robot_utime
            t = (status.robot_utime - began) * 1e-6
            self.publish(status, move.torque((status.robot_utime - moved) * 1e-6,
                                             status.state))
            resting = status.robot_utime - moved >= wire.return_duration * 1e6 and at_rest(
                status.state, goal[:self._size], wire.rest_position_tolerance,
                wire.rest_velocity_tolerance)
            if rest.done(t, resting):
                return
            if t > wire.return_timeout:
                error = np.abs(status.position - goal[:self._size]).max()
                raise WireError(f"the robot did not come to rest at the trial's start within "
                                f"{wire.return_timeout:g} s (off by {error:.3g}, moving at "
                                f"{np.abs(status.velocity).max():.3g}); loosen "
                                "wire.rest_position_tolerance or wire.rest_velocity_tolerance")
            _, status = self.next_status(wire.status_timeout)

    def _sample_time(self, status: RobotStatus, first_utime: int,
                     instants: list[float]) -> float:
        """The sample's instant on the controller's clock (see the module's docstring)."""
        setup = self._setup
        step = (setup.sample_timing.tick if setup.sample_timing is not None
                else setup.sample_period)
        t = round((status.robot_utime - first_utime) * 1e-6 / step) * step
        if instants and t <= instants[-1]:
            raise WireError(f"a status whose robot time {status.robot_utime} us does not "
                            f"advance the trial's clock past {instants[-1]:.6f} s")
        end = setup.grid[-1]
        if t > end + step:
            raise WireError(f"a status whose robot time {status.robot_utime} us puts its "
                            f"sample at {t:.6g} s, past the trial's end at {end:.6g} s (the "
                            "robot's clock jumped)")
        return t

    def _command(self, t: float, state: np.ndarray, instants: list[float],
                 table: np.ndarray) -> np.ndarray:
        """The control diagram's torque at sample instant ``t`` (the last of ``instants``)
        for the reading ``state``.

        Regular sampling: the diagram's discrete update at ``t`` (ControlStep). Under a
        SampleTiming nothing in the control diagram changes between samples either (the
        sampled controller's state is discrete, the sources have none), so its clock is
        moved to half a step before ``t`` and advanced from there: only the sample at ``t``
        runs. The controller's schedule is the instants so far (its sample number is the
        place of ``t`` in them) and the feedforward holds the table's column of this
        sample.
        """
        setup, context = self._setup, self._context
        if self._step is not None:
            return self._step.start(state) if t == 0 else self._step.step(t, state)
        self._input.FixValue(context, state)
        timing = setup.sample_timing
        step = timing.tick if timing is not None else setup.sample_period
        if timing is not None:
            controller = setup.control.controller
            controller.SetSampleInstants(controller.GetMyMutableContextFromRoot(context),
                                         instants)
            column = table[:, len(instants) - 1:len(instants)]
            self._set_table(np.array([t, t + step]), np.hstack([column, column]))
        if t == 0:
            context.SetTime(0.0)
            self._simulator.Initialize()
        else:
            if context.get_time() < t - 1.5 * step:  # a tick (a sample) or more between
                context.SetTime(t - 0.5 * step)
                self._simulator.Initialize(_CARRY_ON)
            self._simulator.AdvanceTo(t + _PAST)
        return self._outputs["control"].Eval(context)

    def _divergence(self, t: float, state: np.ndarray,
                    torque: np.ndarray | None = None) -> str | None:
        """The in-process monitor's reasons (DivergenceBounds.exceeded), on the reading and
        the command and r it gave (``torque`` None: on the reading alone, before the
        controller computes on it)."""
        if torque is None:
            reason = self._bounds.exceeded(state, self._no_torque, self._limits)
        else:
            scaling = (self._outputs["scaling"].Eval(self._context)[0]
                       if "scaling" in self._outputs else None)
            reason = self._bounds.exceeded(state, torque, self._limits, scaling)
        return None if reason is None else f"diverged at t = {t:.4f} s: {reason}"

    def run_trial(self, table: np.ndarray, number: int) -> tuple[TrialRecord, TrialData]:
        """Runs trial ``number`` with feedforward ``table`` from the robot's next status.

        Returns:
            The record (status "ok" or the reason it stopped) and the trial's data.

        Raises:
            WireError: the link failed (the robot stopped, a status was refused).
        """
        gc.disable()  # no collection pauses within a trial: it runs after, in the return
        try:
            return self._run_trial(table, number)
        finally:
            gc.enable()

    def _run_trial(self, table: np.ndarray, number: int) -> tuple[TrialRecord, TrialData]:
        setup, context, wire = self._setup, self._context, self._wire
        control = setup.control
        scheduled = setup.sample_timing is not None
        if not scheduled:
            self._set_table(setup.grid, table)
        last = setup.grid[-1]
        controller = control.controller
        if hasattr(controller, "evaluation_count"):
            controller.evaluation_count = 0
        capacity = setup.grid.size + 16
        timing = LoopTiming(capacity)
        instants: list[float] = []
        logs = TrialLogs({"state": 2 * self._size,
                          **{LOG_NAMES.get(name, name): port.size()
                             for name, port in self._outputs.items()}}, capacity)
        outputs = [(logs.values[LOG_NAMES.get(name, name)], port)
                   for name, port in self._outputs.items()]
        status, first_utime = "ok", None
        began = time.perf_counter()
        while True:
            arrival, message = self.next_status(wire.status_timeout, timing)
            if first_utime is None:
                first_utime = message.robot_utime
            t = self._sample_time(message, first_utime, instants)
            instants.append(t)
            state = message.state
            reason = self._divergence(t, state)
            if reason is not None:  # as in one process: no sample past the bounds
                status = reason
                break
            try:
                torque = self._command(t, state, instants, table)
            except (RuntimeError, ArithmeticError, ValueError) as error:
                status = f"failed: {str(error).splitlines()[0]}"
                break
            reason = self._divergence(t, state, torque)
            if reason is not None:
                status = reason
                break
            clipped = np.clip(torque, -self._limits, self._limits)
            published = self.publish(message, clipped)
            timing.add(arrival, published, message.robot_utime * 1e-6,
                       message.command_success_rate, bool(np.any(clipped != torque)))
            column = logs.add(t)
            logs.values["state"][:, column] = state
            for values, port in outputs:
                values[:, column] = port.Eval(context)
            finished = (len(instants) == setup.grid.size if scheduled
                        else t >= last - 0.5 * setup.sample_period)
            if finished:
                break
        wall_time = time.perf_counter() - began
        record, data = wire_trial(setup, number, status, logs, timing.summary(), wall_time,
                                  scheduled)
        self.last_cycles = timing.cycles()
        return record, data
