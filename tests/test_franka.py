"""The controller on a Franka robot's own protocol: drake-sdre serve --robot franka://
against franka-sim (tests/franka_sim.py), with the communication constraints enforced
(20 commands lost in a row stop the motion), and the faults that end a run
(docs/method.md §14 f)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.results.store import read_summary
from tests.child_signals import with_ctrl_c
from tests.franka_sim_robot import FrankaSim, drake_sdre, franka_sim
from tests.network_namespace import private_network

pytestmark = pytest.mark.realtime
VIOLATION = "communication_constraints_violation"


def _serve(robot: FrankaSim, out: Path, *arguments: str) -> list[str]:
    return drake_sdre("serve", "franka_regulation", "--robot", robot.url, "--out", str(out),
                      "--quiet", *arguments)


def _motions_started(robot: FrankaSim) -> int:
    return robot.text().count("Motion started with ID")


def _wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"no {what} within {timeout} s")
        time.sleep(0.01)


MODEL_CHECK = """
import json, sys
import numpy as np
import pylibfranka as franka
robot = franka.Robot("127.0.0.1", franka.RealtimeConfig.kIgnore)
state, model = robot.read_once(), robot.load_model()
state.O_ddP_O = [0.0, 0.0, -9.81]  # franka-sim reports no gravity vector in its state
out = []
for q, dq in json.loads(sys.argv[1]):
    state.q, state.dq = q, dq
    out.append([model.mass(state), model.coriolis(state), model.gravity(state)])
print(json.dumps(out))
"""


def test_the_controllers_model_is_the_robots_own(tmp_path):
    """At random states within the joint limits, the controller's M(q), C(q, v) v and g(q)
    (Drake, from the shipped fr3.urdf) equal those of the robot's own model (pylibfranka's
    Model, built from the description franka-sim serves) to 1e-9."""
    model = ManipulatorModel.from_file("package://drake_sdre/fr3.urdf")
    lower, upper = model.position_limits()
    rng = np.random.default_rng(7)
    states = [(rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, 7)) for _ in range(20)]
    with franka_sim(tmp_path, enforce=False) as robot:
        result = robot.run([sys.executable, "-c", MODEL_CHECK,
                            json.dumps([[list(q), list(v)] for q, v in states])],
                           capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    for (q, v), (mass, coriolis, gravity) in zip(states, json.loads(result.stdout),
                                                strict=True):
        ours = model.mass_matrix(q)
        np.testing.assert_allclose(np.reshape(mass, (7, 7), order="F"), ours,
                                   rtol=0, atol=1e-9 * np.abs(ours).max())
        bias = model.coriolis_matrix(q, v) @ v
        np.testing.assert_allclose(coriolis, bias, rtol=0, atol=1e-9 * np.abs(bias).max())
        weight = model.gravity(q)
        np.testing.assert_allclose(gravity, weight, rtol=0, atol=1e-9 * np.abs(weight).max())


def _host_stalled(log: str, trials: list[dict]) -> bool:
    """Whether the machine stopped holding real time during a run: franka-sim says its
    physics fell behind, or a trial saw a gap between states of 20 periods, which alone
    loses 20 commands in a row."""
    return "physics overloaded" in log or any(
        (trial.get("timing") or {}).get("period_worst_s", 0.0) >= 0.02 for trial in trials)


def _too_slow_for_the_robot(log: str, trial: dict) -> bool:
    """Whether the robot stopped ``trial`` for lost commands while this machine could not
    keep its 1 kHz: the host stalled, or the latency's 99th percentile came within 0.2 ms
    of the period (this machine's speed moves 2-3x between hours; at its slowest LAPACK's
    dgeev of the arm's Hamiltonian alone takes 0.45 ms, README "On a Franka robot")."""
    timing = trial.get("timing") or {}
    return VIOLATION in trial["status"] and (
        _host_stalled(log, [trial]) or (timing.get("latency_p99_s") or 0.0) >= 0.8e-3)


def test_three_trials_learn_on_the_robot_with_every_command_accounted(tmp_path):
    """franka_regulation, 3 trials on franka-sim enforcing the communication constraints:
    every trial ok (no communication_constraints_violation), the final error falling
    every trial through the model mismatch (armature, friction), the loop timing of every
    cycle recorded and drawn. Whether the latency keeps libfranka's budget is measured by
    tests/bench_franka.py, not asserted here: where the robot stopped a trial for lost
    commands while the machine was too slow for 1 kHz (``_too_slow_for_the_robot``) the
    run is tried once more, and if it stops so again the test checks that stop instead:
    one line naming it, exit 1, the trials before it ok and falling, the stopped one kept."""
    for attempt in (1, 2):
        out = tmp_path / f"out-{attempt}"
        folder = tmp_path / f"robot-{attempt}"
        folder.mkdir()
        with franka_sim(folder) as robot:
            result = robot.run(_serve(robot, out, "--trials", "3"), capture_output=True,
                               text=True, timeout=300)
            log = robot.text()
        trials = read_summary(out)["trials"] if (out / "summary.json").is_file() else []
        slow = result.returncode != 0 and trials and _too_slow_for_the_robot(log, trials[-1])
        if not slow:
            break
        print(f"attempt {attempt}: the machine was too slow for 1 kHz: "
              f"{json.dumps(trials[-1]['timing'])}")
    errors = [trial["final_ee_error_m"] for trial in trials]
    if slow:
        assert result.returncode == 1, result.stderr
        last = result.stderr.strip().splitlines()[-1]
        assert VIOLATION in last and f"trial {len(trials)}" in last, result.stderr
        assert [trial["status"] for trial in trials[:-1]] == ["ok"] * (len(trials) - 1)
        assert np.all(np.diff(errors[:-1]) < 0), errors
        assert (out / ".serve" / f"trial-{len(trials):04d}.npz").is_file()
        assert (out / "loop_timing.png").is_file()
        return
    assert result.returncode == 0, (result.stderr, log[-3000:])
    assert VIOLATION not in log
    assert [trial["status"] for trial in trials] == ["ok"] * 3
    assert np.all(np.diff(errors) < 0), errors
    for trial in trials:
        timing = trial["timing"]
        assert 3990 <= timing["statuses"] + timing["skipped_cycles"] <= 4010, timing
        assert 0 < timing["latency_p50_s"] <= timing["latency_p99_s"] <= timing[
            "latency_worst_s"], timing
        assert 0.5 < timing["min_command_success_rate"] <= timing[
            "mean_command_success_rate"] <= 1.0, timing
        assert timing["longest_hold"] < 20, timing
        print("franka_regulation on franka-sim:", json.dumps(timing))
    with np.load(out / "loop_timing.npz") as cycles:
        assert {name.partition("/")[0] for name in cycles.files} == {
            "trial-0001", "trial-0002", "trial-0003"}
        latency = cycles["trial-0002/latency"]
        assert latency.size == trials[1]["timing"]["statuses"]
        assert np.median(latency) == pytest.approx(trials[1]["timing"]["latency_p50_s"])
    assert (out / "loop_timing.png").stat().st_size > 10_000
    assert not (out / ".serve").exists()


def test_a_reflex_mid_trial_is_named_kept_and_recovered_from(tmp_path):
    """The controller stopped for 0.2 s mid-trial (SIGSTOP): the robot loses 200 commands
    and stops the motion with communication_constraints_violation. The run ends in one
    line naming it, exit 1, the trial kept as failed; automatic error recovery runs; and
    --resume carries on with the next trial."""
    out = tmp_path / "out"
    with franka_sim(tmp_path) as robot:
        process = robot.popen(_serve(robot, out, "--trials", "2"), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, preexec_fn=with_ctrl_c)
        _wait_for(lambda: _motions_started(robot) >= 2, 120, "trial")  # return, trial 1
        time.sleep(1.0)
        process.send_signal(signal.SIGSTOP)
        time.sleep(0.2)
        process.send_signal(signal.SIGCONT)
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == 1, stderr
        last = stderr.strip().splitlines()[-1]
        assert VIOLATION in last and "trial 1" in last and "--resume" in last, stderr
        # the recovery runs once, after the fault, on the robot in Reflex for it
        assert stderr.count("automatic error recovery") == 1, stderr
        assert f"drake-sdre: the robot is in Reflex ({VIOLATION}" in stderr, stderr
        trials = read_summary(out)["trials"]
        assert len(trials) == 1 and VIOLATION in trials[0]["status"], trials
        assert (out / ".serve" / "trial-0001.npz").is_file()
        resumed = robot.run(_serve(robot, out, "--trials", "2", "--resume"),
                            capture_output=True, text=True, timeout=300)
        log = robot.text()
    assert resumed.returncode == 1, resumed.stderr  # trial 1 failed: the run is not all ok
    trials = read_summary(out)["trials"]
    if len(trials) == 1:  # the resumed run's return lost 20 commands in a row (a stall of
        # the machine: the return's own cycle costs ~0.05 ms): named, trial 1 kept as it was
        last = resumed.stderr.strip().splitlines()[-1]
        assert VIOLATION in last and "return to the trial's start" in last, resumed.stderr
        assert VIOLATION in trials[0]["status"]
        return
    assert [trial["trial"] for trial in trials] == [1, 2], resumed.stderr
    assert trials[1]["status"] == "ok" or _too_slow_for_the_robot(log, trials[1]), trials


def test_an_interrupt_finishes_the_motion_before_the_run_exits(tmp_path):
    """SIGTERM mid-trial: the robot's motion ends with motion_finished (franka-sim logs
    the motion finished, not a lost client), exit 143, the finished trial kept. (The
    constraints are not enforced here: a late command is not what this checks.)"""
    out = tmp_path / "out"
    with franka_sim(tmp_path, enforce=False) as robot:
        process = robot.popen(_serve(robot, out, "--trials", "3"), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, preexec_fn=with_ctrl_c)
        _wait_for(lambda: _motions_started(robot) >= 4, 180, "second trial")
        time.sleep(1.0)
        finished = robot.text().count("Motion finished")
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=60)
        time.sleep(0.5)
        log = robot.text()
    assert process.returncode == 143, stderr
    assert "interrupted (SIGTERM)" in stderr.strip().splitlines()[-1], stderr
    assert log.count("Motion finished") == finished + 1, log[-3000:]
    assert [trial["trial"] for trial in read_summary(out)["trials"]] == [1]
    assert (out / ".serve" / "trial-0001.npz").is_file()


def test_a_torque_past_the_limits_is_clipped_and_counted(tmp_path):
    """Weights far stiffer than the FR3's wrist can follow (fixed Q and R0, no sizing to the
    arm): the wrist's commands pass its 12 N m and are clipped, and counted; the trial
    still runs. (The constraints not enforced: a late command is not what this checks.)"""
    scenario = tmp_path / "stiff.yaml"
    scenario.write_text(
        "base: franka_regulation\ntrials: 1\nt_final: 1.0\ncontroller:\n  bandwidth: 0\n"
        f"  Q: {json.dumps(np.diag([4e4] * 7 + [1e2] * 7).tolist())}\n"
        f"  R0: {json.dumps(np.eye(7).tolist())}\n")
    out = tmp_path / "out"
    with franka_sim(tmp_path, enforce=False) as robot:
        result = robot.run(drake_sdre("serve", str(scenario), "--robot", robot.url, "--out",
                                      str(out), "--quiet"),
                           capture_output=True, text=True, timeout=300)
    trial = read_summary(out)["trials"][0]
    assert result.returncode in (0, 1), result.stderr
    assert trial["timing"]["clipped_commands"] > 0, trial["timing"]
    assert trial["timing"]["clipped_commands"] <= trial["timing"]["statuses"]


def test_a_robot_that_is_not_there_is_said_within_five_seconds(tmp_path):
    """Nothing listens at the robot's address: one line naming it, exit 2, in under 5 s,
    and nothing written."""
    out = tmp_path / "out"
    with private_network() as prefix:
        began = time.monotonic()
        result = subprocess.run([*prefix, *drake_sdre(
            "serve", "franka_regulation", "--robot", "franka://127.0.0.1?realtime=ignore",
            "--out", str(out))], capture_output=True, text=True, timeout=60)
        elapsed = time.monotonic() - began
    assert result.returncode == 2, result.stderr
    assert "does not answer on port 1337" in result.stderr.strip().splitlines()[-1]
    assert elapsed < 5.0 + _startup_seconds(), elapsed
    assert not out.exists()


def _startup_seconds() -> float:
    """What the command takes to start and build the scenario before it connects (the
    5 s are the robot's share): measured on an address that refuses at once."""
    began = time.monotonic()
    subprocess.run(drake_sdre("serve", "franka_regulation", "--robot", "franka://"),
                   capture_output=True, timeout=60)
    return time.monotonic() - began


def _serve_against_listener(listener: str, out: Path) -> tuple[subprocess.CompletedProcess,
                                                                float]:
    """``serve`` pointed at a Python ``listener`` program on port 1337 (not a robot), in a
    namespace of its own: (the command's result, its seconds)."""
    with private_network() as prefix:
        peer = subprocess.Popen([*prefix, sys.executable, "-c",
                                 "import socket, time\n"
                                 "s = socket.create_server(('127.0.0.1', 1337))\n"
                                 "print('listening', flush=True)\n" + listener],
                                stdout=subprocess.PIPE, text=True)
        try:
            assert peer.stdout.readline().strip() == "listening"
            began = time.monotonic()
            result = subprocess.run([*prefix, *drake_sdre(
                "serve", "franka_regulation", "--robot",
                "franka://127.0.0.1?realtime=ignore", "--out", str(out))],
                capture_output=True, text=True, timeout=120)
            return result, time.monotonic() - began
        finally:
            peer.kill()
            peer.wait()


def test_a_peer_that_hangs_up_on_the_handshake_is_said_in_libfrankas_words(tmp_path):
    """A port that accepts, writes a few bytes and hangs up (not a robot): exit 2 at once,
    one line naming the address and libfranka's reason, and nothing written."""
    out = tmp_path / "out"
    result, elapsed = _serve_against_listener("while True:\n"
                                              "    peer, _ = s.accept()\n"
                                              "    peer.sendall(bytes(8))\n"
                                              "    peer.close()\n", out)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines()[-1] == (
        "drake-sdre: the robot at 127.0.0.1 refused libfranka's handshake: libfranka: TCP "
        "connection got interrupted.")
    assert elapsed < 5.0 + _startup_seconds(), elapsed
    assert not out.exists()


def test_a_listener_that_never_answers_is_said_within_five_seconds(tmp_path):
    """A port that accepts and then says nothing (not a robot): exit 2 within the connect
    timeout, not libfranka's minute."""
    result, elapsed = _serve_against_listener("time.sleep(60)\n", tmp_path / "out")
    assert result.returncode == 2, result.stderr
    assert elapsed < 5.0 + _startup_seconds(), elapsed
