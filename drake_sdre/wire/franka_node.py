"""The controller on a Franka robot's own protocol, through libfranka (``drake-sdre serve
SCENARIO --robot franka://HOST``, docs/method.md §14 f).

Each trial is one torque-control motion at the robot's 1 kHz: every state libfranka reads
is answered by the scenario's control diagram, stepped by its discrete update
(``ControlStep``), less the gravity compensation (the robot adds its own), clipped at the
effort limits (counted). The sample's instant is the robot's clock: t_n = round((robot
time - the trial's first) / h) h. The last command of a trial says ``motion_finished``;
so does the command after a failure, a divergence or an interrupt, so the robot is left
holding, never mid-motion. Between trials the return move takes the robot to the trial's
start as on LCM (``ReturnMove``, less gravity), in a torque-control motion of its own.
(libfranka's joint motion generator is not used: franka-sim's explicit position servo,
kd dt / I = 2.7 on the FR3's wrist with Menagerie's armature, is unstable there.)

The loop: the state copied into a preallocated vector, the diagram stepped, the command
written, and only then the logs (preallocated arrays) and the divergence check; the
garbage collector is off for the trial, and the process runs under SCHED_FIFO for it
where the system permits (else the reason is said once).
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from urllib.parse import parse_qs, urlsplit

import numpy as np

from drake_sdre.core.errors import RobotFaultError, RobotUnreachableError, ScenarioError, WireError
from drake_sdre.experiments.trials import TrialRecord
from drake_sdre.experiments.wire_side import WireExperiment
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.wire.control_step import ControlStep
from drake_sdre.wire.loop_timing import LoopTiming
from drake_sdre.wire.return_move import RestTimer, ReturnMove, at_rest
from drake_sdre.wire.trial_logs import TrialLogs, wire_trial

__all__ = [
    "COMMAND_PORT",
    "FrankaNode",
    "FrankaURL",
    "realtime_priority",
]

COMMAND_PORT = 1337  # the robot's TCP port for commands (libfranka's)
CONNECT_TIMEOUT = 2.0  # s for each of the TCP connect and libfranka's handshake (exit 2 in 5 s)
FIFO_PRIORITY = 80  # SCHED_FIFO priority of a trial (libfranka's own for its loop)
PM_QOS_DEVICE = "/dev/cpu_dma_latency"  # the kernel's CPU wake-up latency request
_PROBE = ("import sys, pylibfranka\n"
          "pylibfranka.Robot(sys.argv[1], pylibfranka.RealtimeConfig.kIgnore)\n")
_LOGGED = {"desired_state": "desired", "gains": "gains", "scaling": "scaling",
           "lyapunov": "lyapunov", "scaling_rates": "scaling_rates"}


class FrankaURL:
    """``franka://HOST[?realtime=enforce|ignore]``: the robot's address and libfranka's
    RealtimeConfig (default ``enforce``, as libfranka's: a PREEMPT_RT kernel)."""

    def __init__(self, url: str):
        """
        Raises:
            ScenarioError: not such a URL."""
        parts = urlsplit(url)
        options = parse_qs(parts.query)
        realtime = options.pop("realtime", ["enforce"])
        if parts.scheme != "franka" or not parts.hostname or parts.path not in ("", "/"):
            raise ScenarioError(f"--robot {url}: give franka://HOST (the robot's address), "
                                "optionally ?realtime=ignore")
        if options or len(realtime) != 1 or realtime[0] not in ("enforce", "ignore"):
            raise ScenarioError(f"--robot {url}: the only option is realtime=enforce|ignore")
        self.host = parts.hostname
        self.enforce_realtime = realtime[0] == "enforce"


def _libfranka():
    try:
        import pylibfranka
    except ImportError:
        raise ScenarioError("--robot franka://...: pylibfranka is not installed (pip install "
                            "'drake-sdre[franka]')") from None
    return pylibfranka


@contextlib.contextmanager
def realtime_priority(say: Callable[[str], None]) -> Iterator[bool]:
    """Runs the block as a real-time loop where the system permits: under SCHED_FIFO
    (priority FIFO_PRIORITY), and with the CPUs held out of their idle states
    (/dev/cpu_dma_latency at 0 us: waking from one cost the controller's sample twice its
    time here, docs/method.md §14 f); else as it is (``say`` gives the reason, once each).
    Yields whether the scheduling is real-time."""
    with contextlib.ExitStack() as stack:
        try:
            latency = os.open(PM_QOS_DEVICE, os.O_WRONLY)
            stack.callback(os.close, latency)  # closing it lets the CPUs idle again
            os.write(latency, struct.pack("i", 0))
        except OSError as error:
            _say_once(say, "qos", f"drake-sdre: the CPUs may idle during the trials "
                      f"({PM_QOS_DEVICE}: {error.strerror or error}); a real-time loop wants "
                      "write access to it")
        try:
            previous = os.sched_getscheduler(0), os.sched_getparam(0)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
        except (AttributeError, OSError) as error:
            _say_once(say, "fifo", f"drake-sdre: the trials run without SCHED_FIFO "
                      f"({error}); grant it with CAP_SYS_NICE or an rtprio limit")
            yield False
            return
        try:
            yield True
        finally:
            os.sched_setscheduler(0, previous[0], previous[1])


_SAID: set[str] = set()


def _say_once(say: Callable[[str], None], key: str, text: str) -> None:
    if key not in _SAID:
        _SAID.add(key)
        say(text)


def _errors_text(errors) -> str:
    """The robot's errors that are set, by name ("" when none)."""
    return ", ".join(name for name in dir(errors)
                     if not name.startswith("_") and getattr(errors, name) is True)


class FrankaNode:
    """The scenario's controller on a Franka robot through libfranka."""

    def __init__(self, setup: WireExperiment, url: str,
                 say: Callable[[str], None] | None = None):
        """
        Args:
            setup: the scenario's controller side (``build_wire_experiment``), sampled at the
                robot's period (h = 1 ms).
            url: ``franka://HOST[?realtime=...]``.
            say: where one-line reports go (default: stderr).

        Raises:
            ScenarioError: a bad URL, pylibfranka missing, a scenario the robot cannot run
                (irregular sampling, a period other than 1 ms, a joint count other than
                7).
            RobotUnreachableError: nothing answers at the address within CONNECT_TIMEOUT.
        """
        self._url = FrankaURL(url)
        self._franka = _libfranka()
        self._say = say or (lambda text: print(text, file=sys.stderr, flush=True))
        self._setup = setup
        self._size = setup.model.num_coordinates
        if setup.sample_timing is not None:
            raise ScenarioError("a Franka robot samples every 1 ms: the bench's irregular "
                                "sampling (bench.sample_jitter) cannot run on it")
        if not math.isclose(setup.sample_period, 1e-3, rel_tol=1e-9):
            raise ScenarioError(f"a Franka robot runs its torque loop at 1 kHz: set "
                                f"controller.sample_period: 0.001 (the scenario has "
                                f"{setup.sample_period:g} s)")
        if self._size != 7:
            raise ScenarioError(f"a Franka arm has 7 joints; the scenario's model has "
                                f"{self._size}")
        self._wire = setup.scenario.wire
        self._step = ControlStep(setup.control, self._size, robot_gravity=True)
        self._limits = setup.model.effort_limits()
        self._bounds = setup.scenario.divergence.bounds()
        self._robot = self._connect()
        self.faulted = False  # the robot stopped the last trial
        self.last_cycles: dict[str, np.ndarray] = {}  # the last trial's LoopTiming.cycles

    def _connect(self):
        host = self._url.host
        try:
            with socket.create_connection((host, COMMAND_PORT), timeout=CONNECT_TIMEOUT):
                pass
        except OSError as error:
            raise RobotUnreachableError(f"the robot at {host} does not answer on port "
                                   f"{COMMAND_PORT} ({error.strerror or error}); check its "
                                   "address and that FCI is active") from None
        self._probe(host)
        franka = self._franka
        config = (franka.RealtimeConfig.kEnforce if self._url.enforce_realtime
                  else franka.RealtimeConfig.kIgnore)
        try:
            return franka.Robot(host, config)
        except franka.RealtimeException as error:
            raise ScenarioError(f"--robot franka://{host}: {str(error).splitlines()[0]} (a "
                                "kernel without PREEMPT_RT: add ?realtime=ignore to run "
                                "anyway)") from None
        except (franka.NetworkException, franka.FrankaException) as error:
            raise RobotUnreachableError(f"the robot at {host}: {str(error).splitlines()[0]}"
                                        ) from None

    @staticmethod
    def _probe(host: str) -> None:
        """libfranka's handshake tried in a child process first, given CONNECT_TIMEOUT:
        a peer that accepts and never answers holds libfranka's connect (and the GIL,
        so no thread or signal ends it) until it hangs up.

        Raises:
            RobotUnreachableError: no answer in time, or the handshake refused.
        """
        try:
            result = subprocess.run([sys.executable, "-c", _PROBE, host], capture_output=True,
                                    text=True, timeout=CONNECT_TIMEOUT)
        except subprocess.TimeoutExpired:
            raise RobotUnreachableError(
                f"the robot at {host} accepts on port {COMMAND_PORT} but gives no answer to "
                f"libfranka's connect within {CONNECT_TIMEOUT:g} s; check that it is a "
                "Franka robot with FCI active") from None
        if result.returncode != 0:
            lines = result.stderr.strip().splitlines() or ["the handshake failed"]
            reason = lines[-1].split(": ", 1)[-1]  # libfranka's words, not the class's
            raise RobotUnreachableError(f"the robot at {host} refused libfranka's "
                                        f"handshake: {reason}")

    def model(self):
        """The robot's own model (``pylibfranka.Model``, from the description it serves)."""
        return self._robot.load_model()

    def warm_up(self) -> None:
        """Computes two samples at the trial's start, offline: the first computation loads
        what the controller's kernels need, which a trial's first sample must not wait
        for."""
        setup = self._setup
        self._step.set_table(setup.grid, np.zeros((self._size, setup.grid.size)))
        self._step.start(setup.initial_state)
        self._step.step(setup.sample_period, setup.initial_state)

    def ready(self) -> None:
        """Makes the robot ready for a motion (``recover``)."""
        self.recover()

    def recover(self) -> None:
        """Clears a reflex left by an earlier motion (libfranka's automatic error
        recovery), so that the next motion can start."""
        state = self._robot.read_once()
        if state.robot_mode == self._franka.RobotMode.Reflex:
            named = (_errors_text(state.current_errors)
                     or _errors_text(state.last_motion_errors) or "no error named")
            self._say(f"drake-sdre: the robot is in Reflex ({named}); automatic error "
                      "recovery")
            self._robot.automatic_error_recovery()

    def return_to_start(self) -> None:
        """Moves the robot to the trial's start with the return move (a torque-control
        motion, as on LCM: ``ReturnMove`` less the gravity the robot compensates) and
        returns once it rests there.

        Raises:
            RobotFaultError: the robot stopped the move.
            WireError: the robot did not come to rest within wire.return_timeout.
        """
        franka, wire, model = self._franka, self._wire, self._setup.model
        size, goal = self._size, self._setup.initial_state[:self._size]
        self.recover()
        control = self._robot.start_torque_control()
        reading, ended = np.empty(2 * size), False
        try:
            state, _ = control.readOnce()
            reading[:size], reading[size:] = state.q, state.dq
            move = ReturnMove(model, reading[:size].copy(), goal, wire.return_duration,
                              wire.return_bandwidth, wire.return_inertia_floor)
            began, rest = state.time.to_sec(), RestTimer(wire.rest_time)
            while True:
                t = state.time.to_sec() - began
                torque = move.torque(t, reading) - model.gravity(reading[:size])
                resting = t >= wire.return_duration and at_rest(
                    reading, goal, wire.rest_position_tolerance, wire.rest_velocity_tolerance)
                done = rest.done(t, resting)
                message = franka.Torques(torque.tolist())
                message.motion_finished = ended = done or t > wire.return_timeout
                control.writeOnce(message)
                if done:
                    return
                if t > wire.return_timeout:
                    error = np.abs(reading[:size] - goal).max()
                    raise WireError(f"the robot did not come to rest at the trial's start "
                                    f"within {wire.return_timeout:g} s (off by {error:.3g}, "
                                    f"moving at {np.abs(reading[size:]).max():.3g}); loosen "
                                    "wire.rest_position_tolerance or "
                                    "wire.rest_velocity_tolerance")
                state, _ = control.readOnce()
                reading[:size], reading[size:] = state.q, state.dq
        except franka.ControlException as error:
            raise RobotFaultError(self._fault_text("the return to the trial's start", error)
                                  ) from None
        except (KeyboardInterrupt, SystemExit):  # the motion ends before anything else
            if not ended:
                self._finish(control, franka)
            raise

    def _fault_text(self, during: str, error: BaseException) -> str:
        try:
            named = _errors_text(self._robot.read_once().last_motion_errors)
        except Exception:  # the robot may not answer at all
            named = ""
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        return f"the robot stopped {during}: {named or detail}"

    def run_trial(self, table: np.ndarray, number: int) -> tuple[TrialRecord, TrialData]:
        """Runs trial ``number`` with feedforward ``table`` as one torque-control motion.

        Returns:
            The record (status "ok", the reason it stopped, or the robot's fault) and the
            trial's data.
        """
        gc.disable()  # no collection pauses within a trial: it runs after, in the return
        try:
            with realtime_priority(self._say):
                return self._run_trial(table, number)
        finally:
            gc.enable()

    def _run_trial(self, table: np.ndarray, number: int) -> tuple[TrialRecord, TrialData]:
        franka, setup, step = self._franka, self._setup, self._step
        self.faulted = False
        size, h = self._size, setup.sample_period
        step.set_table(setup.grid, table)
        controller = setup.control.controller
        if hasattr(controller, "evaluation_count"):
            controller.evaluation_count = 0
        capacity = setup.grid.size + 16
        timing = LoopTiming(capacity, period=h)
        outputs = [(name, step.outputs[port]) for port, name in _LOGGED.items()
                   if port in step.outputs]
        logs = TrialLogs({"state": 2 * size, "torque": size,
                          **{name: port.size() for name, port in outputs}}, capacity)
        reading, command = np.empty(2 * size), np.empty(size)
        limits, last = self._limits, setup.grid[-1]
        status, first, finished = "ok", None, False
        began = time.perf_counter()
        control = self._robot.start_torque_control()
        try:
            while not finished:
                state, _ = control.readOnce()
                arrival = time.monotonic()
                reading[:size], reading[size:] = state.q, state.dq
                robot_time = state.time.to_sec()
                if first is None:
                    first, t = robot_time, 0.0
                    torque = step.start(reading)
                else:
                    t = round((robot_time - first) / h) * h
                    torque = step.step(t, reading)
                np.clip(torque, -limits, limits, out=command)
                finished = t >= last - 0.5 * h
                message = franka.Torques(command.tolist())
                message.motion_finished = finished
                control.writeOnce(message)
                published = time.monotonic()
                timing.add(arrival, published, robot_time, state.control_command_success_rate,
                           bool(np.any(command != torque)))
                column = logs.add(t)
                logs.values["state"][:, column] = reading
                for name, port in outputs:
                    logs.values[name][:, column] = port.Eval(step.context)
                full = step.control()
                logs.values["torque"][:, column] = full
                scaling = (logs.values["scaling"][0, column] if "scaling" in logs.values
                           else None)
                reason = self._bounds.exceeded(reading, full, limits, scaling)
                if reason is not None and not finished:
                    status = f"diverged at t = {t:.4f} s: {reason}"
                    finished = True
                    self._finish(control, franka)
        except franka.ControlException as error:  # the robot ended the motion
            status = f"failed: {self._fault_text('the trial', error)}"
            self.faulted = True
        except (RuntimeError, ArithmeticError, ValueError) as error:
            status = f"failed: {str(error).splitlines()[0]}"
            if not finished:
                self._finish(control, franka)
        except BaseException:  # an interrupt: the motion ends before anything else
            if not finished:
                self._finish(control, franka)
            raise
        wall_time = time.perf_counter() - began
        record, data = wire_trial(setup, number, status, logs, timing.summary(), wall_time,
                                  False)
        self.last_cycles = timing.cycles()
        return record, data

    @staticmethod
    def _finish(control, franka) -> None:
        """Ends the motion: one more state answered with no torque but the robot's own
        gravity compensation, and ``motion_finished``."""
        with contextlib.suppress(franka.ControlException, franka.NetworkException):
            control.readOnce()
            message = franka.Torques([0.0] * 7)
            message.motion_finished = True
            control.writeOnce(message)
