"""The controller and the simulated robot as two processes on LCM over UDP multicast,
inside a network namespace each test makes and deletes (docs/method.md §14): the two
cases of issue 24 and the faults. Every packet stays inside the namespace."""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from child_signals import with_ctrl_c
from network_namespace import private_network

from drake_sdre.results.store import read_summary

pytestmark = pytest.mark.realtime  # their timing needs the machine to themselves

PEERS = str(Path(__file__).resolve().parent / "wire_peers.py")
# 100 Hz: the fastest rate at which this machine missed no deadline over a trial (its
# latency median is 1.2-1.9 ms; docs/method.md §14 has the table from 1 kHz down).
ARM_RATE = {"wire.status_period": 0.01}


def _command(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "drake_sdre.apps.cli", *arguments]


def _settings(settings: dict) -> list[str]:
    return [item for key, value in settings.items() for item in ("--set", f"{key}={value}")]


@contextlib.contextmanager
def simulated_robot(namespace: list[str], scenario: str, log: Path, settings: dict | None = None):
    """The sim-robot process inside ``namespace``; stopped with Ctrl-C at the end."""
    with open(log, "w") as stream:
        process = subprocess.Popen([*namespace, *_command("sim-robot", scenario,
                                                          *_settings(settings or {}))],
                                   stdout=subprocess.DEVNULL, stderr=stream,
                                   preexec_fn=with_ctrl_c)
    try:
        yield process
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _serve(namespace: list[str], scenario: str, out: Path, *extra: str,
           settings: dict | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([*namespace, *_command("serve", scenario, "--out", str(out),
                                                 "--quiet", *_settings(settings or {}),
                                                 *extra)],
                          capture_output=True, text=True, timeout=timeout)


def _in_process(scenario: str, trials: int, out: Path, settings: dict) -> list[dict]:
    result = subprocess.run(_command("run", scenario, "--trials", str(trials), "--out",
                                     str(out), "--quiet", *_settings(settings)),
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return read_summary(out)["trials"]


def _on_the_wire(tmp_path: Path, scenario: str, trials: int, settings: dict,
                 attempt: int) -> list[dict]:
    """``scenario``'s trials served to a simulated robot, each in its own namespace."""
    folder = tmp_path / f"attempt-{attempt}"
    folder.mkdir()
    with (private_network() as namespace,
          simulated_robot(namespace, scenario, folder / "robot.log", settings)):
        result = _serve(namespace, scenario, folder / "wire", "--trials", str(trials),
                        settings=settings)
    assert result.returncode == 0, result.stderr
    return read_summary(folder / "wire")["trials"]


def _host_held_real_time(trials: list[dict], period: float | None = None) -> bool:
    """Whether the machine held real time over the run, by the run's own timing: no
    command held over, every trial's latency median within 1.5 times the run's lowest
    (a slowed host doubles it: docs/method.md §14) and, at a fixed ``period``, the mean
    period within 2 % of it."""
    timings = [trial["timing"] for trial in trials]
    medians = [timing["latency_p50_s"] for timing in timings]
    return (all(timing["held_commands"] == 0 for timing in timings)
            and max(medians) <= 1.5 * min(medians)
            and (period is None or all(abs(timing["period_mean_s"] - period) <= 0.02 * period
                                       for timing in timings)))


def _judged(attempt: Callable[[int], tuple[bool, list[dict]]], period: float | None = None
            ) -> tuple[list[dict], str | None]:
    """The run to judge and, where its bars cannot be judged, why: the first run of up to
    three that met its bars or ran while the machine held real time (this machine's speed
    moves 2-3x between hours, and a slow one lasts); where none did, the last, with the
    three runs' timing as the reason (the bars assume real time)."""
    timings = []
    for number in (1, 2, 3):
        passed, trials = attempt(number)
        if passed or _host_held_real_time(trials, period):
            return trials, None
        timings.append(_timing_summary(trials))
    return trials, (f"the machine did not hold real time in 3 runs, so the wire's bars cannot "
                    f"be judged on it: {timings}")


def _timing_summary(trials: list[dict]) -> dict:
    """The timing that decides whether a run held real time, over its trials."""
    timings = [trial["timing"] for trial in trials]
    return {"held_commands": sum(timing["held_commands"] for timing in timings),
            "latency_p50_s": [round(timing["latency_p50_s"], 5) for timing in timings],
            "period_mean_s": [round(timing["period_mean_s"], 5) for timing in timings]}


def _timed(medians: list[float], held: int = 0, period: float = 0.01) -> list[dict]:
    return [{"timing": {"latency_p50_s": median, "held_commands": held,
                        "period_mean_s": period}} for median in medians]


@pytest.mark.parametrize(("first", "missed", "judged"), [
    (_timed([2.5e-3, 2.6e-3]), False, 1),  # bars met
    (_timed([2.5e-3, 2.6e-3]), True, 1),  # missed on a machine that held real time
    (_timed([2.5e-3, 5.7e-3]), True, 2),  # missed while the latency doubled
    (_timed([2.5e-3, 2.6e-3], held=2), True, 2),  # missed with commands held over
    (_timed([2.5e-3, 2.6e-3], period=0.0104), True, 2)])  # the robot fell behind
def test_a_run_is_judged_again_only_where_it_missed_on_a_slowed_machine(first, missed,
                                                                         judged):
    runs = {1: first, 2: _timed([2.4e-3, 2.4e-3])}
    assert _judged(lambda number: (not missed, runs[number]), period=0.01) == (runs[judged],
                                                                               None)


def test_a_run_missed_on_a_slowed_machine_twice_is_judged_on_a_third():
    slowed, steady = _timed([2.5e-3, 2.6e-3], period=0.0104), _timed([2.4e-3, 2.4e-3])
    runs = {1: slowed, 2: slowed, 3: steady}
    assert _judged(lambda number: (False, runs[number]), period=0.01) == (steady, None)
    runs = {1: slowed, 2: _timed([2.5e-3, 2.6e-3]), 3: steady}  # the second held real time
    assert _judged(lambda number: (False, runs[number]), period=0.01) == (runs[2], None)
    runs = {1: slowed, 2: slowed, 3: slowed}
    assert _judged(lambda number: (number == 3, runs[number]), period=0.01) == (slowed, None)


def test_three_runs_missed_on_a_slowed_machine_give_the_last_and_their_timing():
    runs = {1: _timed([2.5e-3, 2.6e-3], period=0.0104), 2: _timed([2.5e-3, 6.0e-3]),
            3: _timed([2.5e-3, 2.6e-3], held=3)}
    trials, reason = _judged(lambda number: (False, runs[number]), period=0.01)
    assert trials is runs[3]
    assert reason == (
        "the machine did not hold real time in 3 runs, so the wire's bars cannot be judged on "
        "it: [{'held_commands': 0, 'latency_p50_s': [0.0025, 0.0026], 'period_mean_s': "
        "[0.0104, 0.0104]}, {'held_commands': 0, 'latency_p50_s': [0.0025, 0.006], "
        "'period_mean_s': [0.01, 0.01]}, {'held_commands': 6, 'latency_p50_s': [0.0025, "
        "0.0026], 'period_mean_s': [0.01, 0.01]}]")


def test_the_vp_bench_learns_on_the_wire_as_in_process(tmp_path):
    """vp_experiment, 10 trials at the bench's irregular ~28 ms sampling: every trial ok
    with its timing recorded; the first trial's final error (no table yet) within 1.5
    encoder counts of the in-process run's (the wire reads the pendulum through the
    encoder, the in-process record the plant itself, and the trial starts at rest within
    the tolerance), and the error falling over the ten trials by the in-process run's
    factor to within a factor of 2 (the two runs' sample instants differ: the robot's
    clock runs on through the returns). The fall is the mean final error of the last three
    trials over the first's: the last trials end 1 to 4 encoder counts (0.18 mm each) off,
    so one trial's error alone moves by a count in 25 % or more. A run that misses the
    bars while the machine did not hold real time is run again (``_judged``); where none of
    three held it, what does not hang on the timing is still checked (every trial ok, the
    error at least halved) and the bars are skipped, naming the runs' timing."""
    in_process = _in_process("vp_experiment", 10, tmp_path / "in_process", {})
    count = 2 * np.pi / 10000 * 0.29  # one encoder count at the pendulum's tip (m)

    def falls(trials: list[dict]) -> np.ndarray:
        errors = np.array([[trial["final_ee_error_m"] for trial in run]
                           for run in (trials, in_process)])
        return errors[:, -3:].mean(axis=1) / errors[:, 0]

    def first_gap(trials: list[dict]) -> float:
        return abs(trials[0]["final_ee_error_m"] - in_process[0]["final_ee_error_m"])

    def attempt(number: int) -> tuple[bool, list[dict]]:
        trials = _on_the_wire(tmp_path, "vp_experiment", 10, {}, number)
        fall = falls(trials)
        return bool(first_gap(trials) <= 1.5 * count and np.all(fall < 0.5)
                    and 0.5 <= fall[0] / fall[1] <= 2.0), trials

    wire, unjudged = _judged(attempt)
    assert [trial["status"] for trial in wire] == ["ok"] * 10
    for trial in wire:
        timing = trial["timing"]
        assert timing["statuses"] == 251 + timing["superseded_statuses"]
        assert 0.020 <= timing["period_mean_s"] <= 0.036  # the draws' range, their mean 0.028
    fall = falls(wire)
    # On failure, the timing says whether the machine held real time (a slowed host
    # delays every command past the loop's margin: docs/method.md §14)
    timings = _timing_summary(wire)
    errors = [trial["final_ee_error_m"] for trial in wire]
    assert np.all(fall < 0.5), (fall, errors, timings)  # learnt, whatever the timing
    if unjudged:
        pytest.skip(unjudged)
    assert first_gap(wire) <= 1.5 * count, (errors, timings)
    assert 0.5 <= fall[0] / fall[1] <= 2.0, (fall, errors, timings)
    print("vp_experiment on the wire:", json.dumps([t["timing"] for t in wire]))


def test_the_arm_regulates_on_the_wire_within_ten_percent_of_in_process(tmp_path):
    """regulation at 100 Hz, 3 trials, falling trial after trial: where a trial missed no
    deadline its final error is within 10 % of the in-process run sampled at the same rate
    (the issue's bar); where the machine's pauses held a few commands over (at most 5 % of
    a trial's statuses; none in most runs here, up to 14 of 400 in a noisy hour) within
    20 %. A run that misses the bars while the machine did not hold real time is run again
    (``_judged``); where none of three held it, what does not hang on the timing is still
    checked (every trial ok, the error falling) and the bars are skipped, naming the runs'
    timing."""
    in_process = _in_process("regulation", 3, tmp_path / "in_process",
                             {"controller.sample_period": ARM_RATE["wire.status_period"]})

    def within_bars(trials: list[dict]) -> bool:
        errors = [trial["final_ee_error_m"] for trial in trials]
        return bool(np.all(np.diff(errors) < 0)) and all(
            abs(trial["timing"]["period_mean_s"] - 0.01) <= 0.02 * 0.01
            and trial["timing"]["held_commands"] <= 0.05 * trial["timing"]["statuses"]
            and error == pytest.approx(reference["final_ee_error_m"],
                                       rel=0.10 if trial["timing"]["held_commands"] == 0
                                       else 0.20)
            for trial, error, reference in zip(trials, errors, in_process, strict=True))

    def attempt(number: int) -> tuple[bool, list[dict]]:
        trials = _on_the_wire(tmp_path, "regulation", 3, ARM_RATE, number)
        return within_bars(trials), trials

    wire, unjudged = _judged(attempt, period=0.01)
    errors = np.array([[trial["final_ee_error_m"] for trial in run]
                       for run in (wire, in_process)])
    assert [trial["status"] for trial in wire] == ["ok"] * 3
    assert np.all(np.diff(errors[0]) < 0), errors  # learnt, whatever the timing
    if unjudged:
        pytest.skip(unjudged)
    for trial, error, reference in zip(wire, *errors, strict=True):
        timing = trial["timing"]
        assert timing["period_mean_s"] == pytest.approx(0.01, rel=0.02), timing
        assert timing["held_commands"] <= 0.05 * timing["statuses"], timing
        bar = 0.10 if timing["held_commands"] == 0 else 0.20
        assert error == pytest.approx(reference, rel=bar), (trial["trial"], timing)
    print("regulation on the wire:", json.dumps([t["timing"] for t in wire]))


# Short VP trials for the faults: 40 samples of h (1.05 s), a 1 s return.
SHORT_VP = {"t_final": 1.0546875, "wire.return_duration": 1.0}
LAST_LINE_OF_A_LOST_ROBOT = ("no status on PANDA_STATUS for 0.5 s: the robot stopped or is "
                             "not there; {out} keeps the 1 finished trial; --resume carries on")


def _wait_for(path: Path, process: subprocess.Popen, timeout: float = 120) -> None:
    end = time.monotonic() + timeout
    while not path.exists():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < end, f"{path} did not appear"
        time.sleep(0.05)


def _serve_process(namespace: list[str], scenario: str, out: Path, *extra: str,
                   settings: dict) -> subprocess.Popen:
    return subprocess.Popen([*namespace, *_command("serve", scenario, "--out", str(out),
                                                   "--quiet", *_settings(settings), *extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=with_ctrl_c)


def test_a_robot_that_stops_mid_trial_ends_the_run_in_one_line_and_resume_carries_on(tmp_path):
    out = tmp_path / "out"
    with private_network() as namespace:
        with simulated_robot(namespace, "vp_pendulum", tmp_path / "robot.log",
                             SHORT_VP) as robot:
            serve = _serve_process(namespace, "vp_pendulum", out, "--trials", "3",
                                   settings=SHORT_VP)
            _wait_for(out / ".serve" / "trial-0001.npz", serve)
            time.sleep(1.0 + 0.2 + 0.5)  # the return and half the second trial
            robot.kill()
            _, stderr = serve.communicate(timeout=60)
        assert serve.returncode == 1
        assert stderr.strip().splitlines() == [
            "drake-sdre: " + LAST_LINE_OF_A_LOST_ROBOT.format(out=out)]
        kept = read_summary(out)["trials"]
        assert [trial["trial"] for trial in kept] == [1]
        with simulated_robot(namespace, "vp_pendulum", tmp_path / "robot2.log", SHORT_VP):
            resumed = _serve(namespace, "vp_pendulum", out, "--trials", "3", "--resume",
                             settings=SHORT_VP)
    assert resumed.returncode == 0, resumed.stderr
    trials = read_summary(out)["trials"]
    assert [trial["trial"] for trial in trials] == [1, 2, 3]
    assert trials[0] == kept[0]
    assert all(trial["status"] == "ok" for trial in trials)
    assert not (out / ".serve").exists()


def test_a_controller_that_stops_leaves_the_robot_braked_and_its_status_says_so(tmp_path):
    """serve stopped by SIGTERM mid-run: exit 143 with the finished trial kept; the robot's
    watchdog brakes it and its statuses say kReflex."""
    out = tmp_path / "out"
    log = tmp_path / "robot.log"
    with private_network() as namespace, simulated_robot(namespace, "vp_pendulum", log,
                                                         SHORT_VP):
        serve = _serve_process(namespace, "vp_pendulum", out, "--trials", "3",
                               settings=SHORT_VP)
        _wait_for(out / ".serve" / "trial-0001.npz", serve)
        serve.send_signal(signal.SIGTERM)
        _, stderr = serve.communicate(timeout=60)
        heard = subprocess.run([*namespace, sys.executable, PEERS, "listen", "1.0"],
                               capture_output=True, text=True, timeout=60)
    assert serve.returncode == 143
    assert stderr.strip().splitlines()[-1] == (
        f"drake-sdre: interrupted (SIGTERM); {out} keeps the 1 finished trial; --resume "
        "carries on")
    assert [trial["trial"] for trial in read_summary(out)["trials"]] == [1]
    assert json.loads(heard.stdout)["modes"] == [4]  # lcmt_panda_status.kReflex
    assert "brakes on, joints held (robot_mode kReflex)" in log.read_text()


@pytest.mark.parametrize("peer, words", [
    (["bad-status", "2", "6"], "a status with 2 joints; the controller's model has 3"),
    (["bad-status", "3", "6", "--nan"], "non-finite joint_position [nan, 0.0, 0.0]"),
])
def test_a_bad_status_is_refused_in_one_line_and_no_command_is_sent(tmp_path, peer, words):
    out = tmp_path / "out"
    with private_network() as namespace:
        robot = subprocess.Popen([*namespace, sys.executable, PEERS, *peer],
                                 stdout=subprocess.PIPE, text=True)
        result = _serve(namespace, "regulation", out, settings=ARM_RATE, timeout=120)
        commands, _ = robot.communicate(timeout=60)
    assert result.returncode == 1
    lines = [line for line in result.stderr.splitlines() if "inertias" not in line]
    assert len(lines) == 1 and words in lines[0], result.stderr
    assert lines[0].endswith(f"no trial finished; {out} is as it was")
    assert int(commands) == 0
    assert not (out / "summary.json").exists() and not (out / ".serve").exists()


def test_a_second_controller_on_the_channel_refuses_to_start(tmp_path):
    with private_network() as namespace, simulated_robot(namespace, "vp_pendulum",
                                                         tmp_path / "robot.log", SHORT_VP):
        first = _serve_process(namespace, "vp_pendulum", tmp_path / "first", "--trials", "3",
                               settings=SHORT_VP)
        _wait_for(tmp_path / "first" / ".serve" / "trial-0001.npz", first)
        second = _serve(namespace, "vp_pendulum", tmp_path / "second", settings=SHORT_VP,
                        timeout=120)
        first.communicate(timeout=120)
    assert second.returncode == 1
    assert second.stderr.strip().splitlines() == [
        "drake-sdre: another controller publishes on PANDA_COMMAND ("
        + second.stderr.split("PANDA_COMMAND (")[1].split(")")[0]
        + "); stop it, or give each controller its own channels (wire.command_channel); "
        f"no trial finished; {tmp_path / 'second'} is as it was"]
    assert first.returncode == 0
    assert [trial["status"] for trial in read_summary(tmp_path / "first")["trials"]] == [
        "ok"] * 3


def test_a_trial_that_diverges_on_the_wire_stops_commanding_at_once(tmp_path):
    """The VP bench's short trial with a velocity bound it passes early: the trial ends
    diverged, as in one process, its record kept, and the controller answered no status
    after the one that exceeded the bound (the trial's 40 samples not all answered)."""
    out = tmp_path / "out"
    settings = {**SHORT_VP, "divergence.max_abs_velocity": 0.05}
    with private_network() as namespace, simulated_robot(namespace, "vp_pendulum",
                                                         tmp_path / "robot.log", settings):
        result = _serve(namespace, "vp_pendulum", out, "--trials", "1", settings=settings,
                        timeout=300)
    trials = read_summary(out)["trials"]
    assert len(trials) == 1, result.stderr
    status = trials[0]["status"]
    assert status.startswith("diverged at t = ") and status.endswith("|v| exceeded 0.05"), (
        status)
    diverged_at = float(status.split("t = ")[1].split(" s")[0])
    answered = trials[0]["timing"]["statuses"] - trials[0]["timing"]["superseded_statuses"]
    assert answered <= round(diverged_at / 1.0546875 * 40), (answered, diverged_at)
    assert answered < 40
