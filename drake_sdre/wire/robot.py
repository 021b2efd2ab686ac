"""The simulated robot on LCM (``drake-sdre sim-robot``, docs/method.md §14).

The scenario's simulated plant (its mismatch, the bench's rotor and friction) takes torque
commands and publishes its status once a period, paced to real time: its clock follows
the wall clock (it integrates the plant up to the present, never ahead of it), and at
each instant t_k it publishes the reading of x(t_k)
(through the bench's encoder where it has one). Each command applies from when it arrives
plus ``latency`` + U[0, ``latency_jitter``] (the transport's delay), the one before it
held until then. The plant is integrated to each command's time as it comes; once the
command answering the period's status has come (nothing more is awaited before t_{k+1}),
on to t_{k+1} at once, ahead of the wall clock, and the status waits for its instant: a
robot that integrated the period only when the wall clock got there would send each status
late by that integration (milliseconds on the bench) and add it to every command's delay.
A command that comes after all (another controller's, a late one) takes the plant back to
where it was, and the period is integrated again. A period without its command is
integrated once the wall clock is at t_{k+1}. The report gives how late the statuses went
out. A period whose answering command did not apply before t_{k+1} held the
previous one over; ``control_command_success_rate`` is the share of the last 100 periods
under commands (not braked, not idle) that had theirs in time. A robot whose integration
is slower than real time publishes late (its periods stretch; the controller's timing
shows it).

Watchdog: with no command for ``watchdog_time`` (and before the first), the brakes hold
the joints where they are (the velocities zero, the plant not integrated) and the status
says ``robot_mode`` kReflex (kIdle before the first command); a command releases them.
"""

from __future__ import annotations

import collections
import dataclasses
import gc
import itertools
import math
import sys
import time
from collections.abc import Callable, Iterator

import numpy as np
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import InitializeParams, Simulator

from drake_sdre.core.errors import WireError
from drake_sdre.experiments.diagram import RobotPlant
from drake_sdre.model.sample_timing import SampleTiming
from drake_sdre.model.vp_hardware import encoder_reading
from drake_sdre.wire.messages import RobotMode, RobotStatus, decode_command, encode_status

__all__ = [
    "RobotReport",
    "SimulatedRobot",
    "status_intervals",
]

_CARRY_ON = InitializeParams(suppress_initialization_events=True)  # a moved clock, no reset
SUCCESS_WINDOW = 100  # periods, libfranka's window for control_command_success_rate
LAG_WINDOW = 10000  # statuses whose lateness the report's quantiles cover


def status_intervals(period: float, timing: SampleTiming | None = None) -> Iterator[float]:
    """The robot's intervals between statuses: ``period`` each, or under a SampleTiming
    (the bench) blocks of its ``samples`` intervals, block b drawn like trial b's."""
    if timing is None:
        return itertools.repeat(float(period))
    return itertools.chain.from_iterable(timing.intervals(block)
                                         for block in itertools.count(1))


@dataclasses.dataclass
class RobotReport:
    """What a run of the robot counted.

    Attributes:
        periods: statuses published.
        held_commands: periods under commands (not braked) without one in time.
        brakings: times the watchdog braked the robot.
        simulated_time: the robot's clock at the end (s).
        lateness: how long after its instant each of the last LAG_WINDOW statuses went
            out (wall clock, s).
    """

    periods: int = 0
    held_commands: int = 0
    brakings: int = 0
    simulated_time: float = 0.0
    lateness: collections.deque = dataclasses.field(
        default_factory=lambda: collections.deque(maxlen=LAG_WINDOW))

    def line(self) -> str:
        """The one line ``sim-robot`` prints when it stops."""
        late = ""
        if self.lateness:
            p50, p99, worst = 1e3 * np.percentile(self.lateness, [50, 99, 100])
            late = (f", statuses late by {p50:.2f}/{p99:.2f}/{worst:.2f} ms (median/p99/"
                    f"worst of the last {len(self.lateness)})")
        return (f"sim-robot: {self.periods} statuses over {self.simulated_time:.3f} s, "
                f"{self.held_commands} periods under commands without one in time, braked "
                f"{self.brakings} time(s){late}")


class SimulatedRobot:
    """The simulated robot: one RobotPlant, an LCM link and the real-time loop."""

    def __init__(self, robot: RobotPlant, initial_state: np.ndarray,
                 intervals: Iterator[float], lcm: DrakeLcm, *, status_channel: str,
                 command_channel: str, watchdog_time: float, latency: float = 0.0,
                 latency_jitter: float = 0.0, encoder_counts: int | None = None,
                 seed: int = 0, say: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        """
        Args:
            robot: the simulated robot's diagram.
            initial_state: x(0) = [q; v].
            intervals: the intervals between statuses (s), ``status_intervals``.
            lcm: the LCM link.
            status_channel, command_channel: the channels' names.
            watchdog_time: the time without a command after which the brakes hold (s).
            latency, latency_jitter: the transport's delay of a command (s).
            encoder_counts: the bench's encoder, or None (the state as it is).
            seed: the jitter's generator seed.
            say: where the robot's one-line reports go (default: stderr).
            clock: the wall clock (s), monotonic.
        """
        self._robot = robot
        self._clock = clock
        self._size = robot.plant_model.num_coordinates
        self._initial_state = np.asarray(initial_state, dtype=float)
        self._intervals = intervals
        self._lcm = lcm
        self._status_channel = status_channel
        self._watchdog_time = float(watchdog_time)
        self._latency = float(latency)
        self._jitter = float(latency_jitter)
        self._random = np.random.default_rng(seed)
        self._encoder_counts = encoder_counts
        self._last_reading: tuple[np.ndarray, float] | None = None
        self._say = say or (lambda text: print(text, file=sys.stderr, flush=True))
        self._inbox: list[tuple[float, int, np.ndarray]] = []  # (arrival, answers, torque)
        self._pending: list[tuple[float, np.ndarray]] = []  # (robot time it applies, torque)
        self._command = np.zeros(self._size)
        self._mode, self._last_command, self._start = RobotMode.IDLE, -math.inf, 0.0
        lcm.Subscribe(command_channel, self._on_command)
        self._simulator = Simulator(robot.diagram)
        self._context = self._simulator.get_mutable_context()
        self._plant_context = robot.plant.GetMyMutableContextFromRoot(self._context)
        self._actuation = robot.diagram.get_input_port(0)
        self._state_port = robot.diagram.GetOutputPort("state")
        self._applied_port = robot.diagram.GetOutputPort("applied_torque")
        self._saved = self._context.Clone()  # the plant before a period integrated ahead
        self.report = RobotReport()

    def _on_command(self, data: bytes) -> None:
        try:
            answered, torque = decode_command(data, self._size)
        except WireError as error:
            self._say(f"sim-robot: refused {error}")
            return
        self._inbox.append((self._clock(), answered, torque))

    def run(self, duration: float | None = None) -> RobotReport:
        """Runs the robot until ``duration`` of its time (None: until interrupted).

        Returns:
            The RobotReport (also kept as ``report``).
        """
        robot, context = self._robot, self._context
        robot.apply_plant_settings(context)
        robot.reset_plant_state(self._plant_context, self._initial_state)
        self._command = np.zeros(self._size)
        self._actuation.FixValue(context, self._command)
        self._simulator.Initialize()
        gc.freeze()  # what is built stays out of the collector's way (no long pauses)
        in_time = collections.deque(maxlen=SUCCESS_WINDOW)
        self._pending.clear()
        self._mode, self._last_command = RobotMode.IDLE, -math.inf
        t, self._start = 0.0, self._clock()
        report = self.report
        while duration is None or t < duration - 1e-12:
            interval = next(self._intervals)
            robot_utime = round(t * 1e6)
            report.lateness.append(self._clock() - self._start - t)
            self._publish(t, robot_utime, in_time)
            report.periods += 1
            answered = self._run_period(t + interval, robot_utime)
            if self._mode is RobotMode.MOVE:  # braked or idle, no command is awaited
                in_time.append(answered)
                report.held_commands += not answered
            t += interval
            report.simulated_time = t
        return report

    def _run_period(self, t_next: float, robot_utime: int) -> bool:
        """Integrates the plant to ``t_next`` (see the module's docstring): to each
        command's time when it applies (its arrival plus the transport's delay), on to
        ``t_next`` once the command answering ``robot_utime`` is in, or else when the wall
        clock is there. Returns whether that command applied within the period."""
        answered, ahead = False, None
        while True:
            if self._inbox and ahead is not None:  # unexpected: integrate the period again
                self._return_to(*ahead)
                ahead = None
            for arrival, answer, torque in self._inbox:
                applies = arrival - self._start + self._delay()
                self._pending.append((applies, torque))
                self._last_command = arrival
                answered |= answer == robot_utime and applies < t_next
            self._inbox.clear()
            now = self._clock()
            self._watch(now)
            present = now - self._start
            if present >= t_next:
                self._advance_to(t_next)
                return answered
            if answered and ahead is None and self._mode is RobotMode.MOVE:
                self._saved.SetTimeStateAndParametersFrom(self._context)
                ahead = (list(self._pending), self._command)
                self._advance_to(t_next)
            elif ahead is None and any(applies <= present for applies, _ in self._pending):
                self._advance_to(present)
            remaining = t_next - (self._clock() - self._start)
            if remaining > 1.2e-3:
                self._lcm.HandleSubscriptions(1)  # ms: LCM's resolution
            elif not self._lcm.HandleSubscriptions(0):
                time.sleep(min(5e-5, max(remaining, 0.0)))

    def _return_to(self, pending: list[tuple[float, np.ndarray]], command: np.ndarray
                   ) -> None:
        """Takes the plant back to the saved context, ``pending`` still to apply."""
        self._context.SetTimeStateAndParametersFrom(self._saved)
        self._pending, self._command = pending, command
        self._actuation.FixValue(self._context, command)
        self._simulator.Initialize(_CARRY_ON)

    def _watch(self, now: float) -> None:
        """Releases the brakes at a command; brakes after watchdog_time without one."""
        t = self._context.get_time()
        if self._mode is not RobotMode.MOVE and self._pending:
            if self._mode is RobotMode.REFLEX:
                self._say(f"sim-robot: commands again at t = {t:.3f} s: brakes released")
            self._mode = RobotMode.MOVE
            self._simulator.Initialize()
        elif (self._mode is RobotMode.MOVE
              and now - self._last_command > self._watchdog_time):
            self._mode = RobotMode.REFLEX
            self.report.brakings += 1
            self._pending.clear()
            self._say(f"sim-robot: no command for {now - self._last_command:.3f} s at t = "
                      f"{t:.3f} s: brakes on, joints held (robot_mode kReflex)")

    def _delay(self) -> float:
        if self._jitter == 0:
            return self._latency
        return self._latency + self._random.uniform(0.0, self._jitter)

    def _publish(self, t: float, robot_utime: int, in_time: collections.deque) -> None:
        state = self._state_port.Eval(self._context)
        reading = state
        if self._encoder_counts is not None:  # the bench's encoder, as systems.Encoder reads
            angles, velocities = encoder_reading(state[:self._size], t, self._last_reading,
                                                 self._encoder_counts)
            self._last_reading = (angles, t)
            reading = np.concatenate([angles, velocities])
        applied = self._applied_port.Eval(self._context)
        rate = float(np.mean(in_time)) if in_time else 1.0
        self._lcm.Publish(self._status_channel, encode_status(RobotStatus(
            time.time_ns() // 1000, robot_utime, reading[:self._size], reading[self._size:],
            np.asarray(applied, dtype=float), self._command, self._mode, rate)))

    def _advance_to(self, target: float) -> None:
        """Integrates the plant to ``target``, the pending commands applied when they
        apply (braked: the joints held, the clock moved on)."""
        context = self._context
        if target <= context.get_time():
            return
        if self._mode is not RobotMode.MOVE:
            state = self._state_port.Eval(context)
            self._robot.reset_plant_state(self._plant_context, np.concatenate(
                [state[:self._size], np.zeros(self._size)]))
            context.SetTime(target)
            return
        self._pending.sort(key=lambda item: item[0])
        while self._pending and self._pending[0][0] <= target:
            applies, self._command = self._pending.pop(0)
            if applies > context.get_time():
                self._simulator.AdvanceTo(applies)
            self._actuation.FixValue(context, self._command)
        self._simulator.AdvanceTo(target)
