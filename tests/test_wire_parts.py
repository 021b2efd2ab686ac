"""The wire's parts, each alone: the messages, the loop timing, the return move, the
settings, and the controller node's commands against the
in-process sampled controller's (docs/method.md §14)."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from drake_sdre.control.kernels import KernelPath, path_override
from drake_sdre.core.errors import ScenarioError, WireError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.wire_side import build_simulated_robot, build_wire_experiment
from drake_sdre.learning.rules import NoLearning
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.model_files import add_model_package
from drake_sdre.wire.control_step import ControlStep
from drake_sdre.wire.controller_node import ControllerNode
from drake_sdre.wire.loop_timing import LoopTiming
from drake_sdre.wire.messages import (
    RobotMode,
    RobotStatus,
    decode_command,
    decode_status,
    encode_command,
    encode_status,
)
from drake_sdre.wire.return_move import RestTimer, ReturnMove, at_rest, quintic_path
from drake_sdre.wire.robot import SimulatedRobot, status_intervals
from drake_sdre.wire.serve import lcm_link

SHORT_REGULATION = {"controller.sample_period": 0.002, "t_final": 0.2, "trials": 1}


def _status(joints: int = 3, **changes) -> RobotStatus:
    values = dict(utime=1_700_000_000_000_000, robot_utime=123_456,
                  position=np.array([0.1, -0.2, 0.3][:joints]),
                  velocity=np.array([1.0, 2.0, -3.0][:joints]),
                  applied_torque=np.array([4.0, 5.0, 6.0][:joints]),
                  commanded_torque=np.array([7.0, 8.0, 9.0][:joints]),
                  mode=RobotMode.MOVE, command_success_rate=0.97)
    values.update(changes)
    return RobotStatus(**values)


def test_a_status_and_a_command_come_back_as_they_were_sent():
    status = _status()
    decoded = decode_status(encode_status(status), 3)
    for field in dataclasses.fields(RobotStatus):
        np.testing.assert_array_equal(getattr(decoded, field.name), getattr(status, field.name))
    np.testing.assert_array_equal(decoded.state, np.r_[status.position, status.velocity])
    answered, torque = decode_command(encode_command(123_456, np.array([1.5, -2.5, 0.0])), 3)
    assert answered == 123_456
    np.testing.assert_array_equal(torque, [1.5, -2.5, 0.0])


@pytest.mark.parametrize("data, size, words", [
    (encode_status(_status(joints=2)), 3, "a status with 2 joints; the controller's model has 3"),
    (encode_status(_status(position=np.array([0.0, np.nan, 0.0]))), 3,
     "non-finite joint_position"),
    (encode_status(_status(velocity=np.array([0.0, np.inf, 0.0]))), 3,
     "non-finite joint_velocity"),
    (encode_status(_status(applied_torque=np.array([np.nan, 0.0, 0.0]))), 3,
     "non-finite joint_torque [nan, 0.0, 0.0]"),
    (encode_status(_status(commanded_torque=np.array([0.0, 0.0, -np.inf]))), 3,
     "non-finite joint_torque_desired [0.0, 0.0, -inf]"),
    (b"not a status", 3, "a status message that does not decode (12 bytes)"),
])
def test_a_bad_status_is_refused_by_name(data, size, words):
    with pytest.raises(WireError, match=re.escape(words)):
        decode_status(data, size)


def test_a_bad_command_is_refused_by_name():
    with pytest.raises(WireError, match="2 torques for a robot of 3 joints"):
        decode_command(encode_command(0, np.zeros(2)), 3)
    with pytest.raises(WireError, match="non-finite torque"):
        decode_command(encode_command(0, np.array([0.0, np.nan, 0.0])), 3)
    with pytest.raises(WireError, match="does not decode"):
        decode_command(b"\x00" * 5, 3)


def test_the_loop_timing_counts_against_hand_worked_numbers():
    """Four answered statuses 1 ms apart on the robot's clock, one answered after 1.8 ms
    (a missed deadline: its period was 1 ms), and two superseded ones between them."""
    timing = LoopTiming()
    arrivals = [10.0, 10.001, 10.0025, 10.0035]
    latencies = [0.0002, 0.0018, 0.0003, 0.0004]
    for k, (arrival, latency) in enumerate(zip(arrivals, latencies, strict=True)):
        timing.add(arrival, arrival + latency, k * 0.001, [1.0, 0.99, 0.98, 1.0][k])
    timing.supersede(10.0005)
    timing.supersede(10.003)
    summary = timing.summary()
    periods = np.diff(sorted([*arrivals, 10.0005, 10.003]))
    assert summary["statuses"] == 6
    assert summary["period_mean_s"] == pytest.approx(0.0035 / 5)
    assert summary["period_worst_s"] == pytest.approx(0.0015)
    assert summary["period_p99_s"] == pytest.approx(np.percentile(periods, 99))
    assert summary["latency_p50_s"] == pytest.approx(0.00035)
    assert summary["latency_worst_s"] == pytest.approx(0.0018)
    assert (summary["missed_deadlines"], summary["superseded_statuses"],
            summary["held_commands"]) == (1, 2, 3)
    assert summary["min_command_success_rate"] == 0.98
    assert summary["latency_p99_s"] == pytest.approx(np.percentile(latencies, 99))
    assert summary["longest_hold"] == 1  # the one missed deadline (no robot period given)
    assert LoopTiming().summary()["period_mean_s"] is None


def test_skipped_robot_cycles_and_runs_of_held_commands_are_counted_by_hand():
    """Robot cycles of 1 ms: statuses at cycles 0, 1, 2, 5, 6, 7 (3 and 4 never came); the
    one at cycle 1 answered after 1.5 ms (missed), so cycles 1, 3, 4 held the command
    before them: 3 held by the robot's clock, the longest run 2 (3 and 4); one command
    clipped. The success rates before the 100th status are the robot's empty window."""
    timing = LoopTiming(capacity=2, period=0.001)  # grows past its capacity
    cycles = [0, 1, 2, 5, 6, 7]
    latencies = [0.0002, 0.0015, 0.0002, 0.0003, 0.0002, 0.0002]
    for k, (cycle, latency) in enumerate(zip(cycles, latencies, strict=True)):
        timing.add(10.0 + cycle * 0.001, 10.0 + cycle * 0.001 + latency, 3.0 + cycle * 0.001,
                   [0.0, 0.5, 0.9, 0.95, 0.97, 0.99][k], clipped=k == 4)
    summary = timing.summary()
    assert (summary["missed_deadlines"], summary["skipped_cycles"],
            summary["held_commands"], summary["longest_hold"]) == (1, 2, 3, 2)
    assert summary["clipped_commands"] == 1
    assert summary["min_command_success_rate"] == 0.0  # fewer than 100 statuses: all
    assert summary["mean_command_success_rate"] == pytest.approx(4.31 / 6)
    np.testing.assert_allclose(timing.cycles()["latency"], latencies)
    np.testing.assert_allclose(timing.cycles()["robot_time"], 3.0 + 0.001 * np.array(cycles))
    full = LoopTiming(period=0.001)
    for k in range(150):  # the robot's window fills at the 100th status
        full.add(k * 0.001, k * 0.001 + 1e-4, k * 0.001, min(1.0, k / 100) if k < 120 else 0.97)
    assert full.summary()["min_command_success_rate"] == pytest.approx(0.97)
    assert full.summary()["mean_command_success_rate"] == pytest.approx(
        np.mean([min(1.0, k / 100) if k < 120 else 0.97 for k in range(99, 150)]))
    assert full.summary()["longest_hold"] == 0
    exactly = LoopTiming(period=0.001)  # 100 statuses: the window is full at the last
    for k in range(100):
        exactly.add(k * 0.001, k * 0.001 + 1e-4, k * 0.001, 0.97 if k == 99 else k / 100)
    assert exactly.summary()["min_command_success_rate"] == pytest.approx(0.97)


def test_a_late_first_command_is_a_missed_deadline_and_a_late_last_one_is_not():
    """Robot cycles of 1 ms: a first command after 1.5 ms came after the second status
    (missed, held once); a last one's lateness holds nothing (no status follows it)."""
    def summary(latencies: list[float]) -> tuple[int, int, int]:
        timing = LoopTiming(period=0.001)
        for k, latency in enumerate(latencies):
            timing.add(10.0 + k * 0.001, 10.0 + k * 0.001 + latency, k * 0.001, 1.0)
        counts = timing.summary()
        return counts["missed_deadlines"], counts["held_commands"], counts["longest_hold"]

    assert summary([0.0015, 0.0002, 0.0002, 0.0002]) == (1, 1, 1)
    assert summary([0.0002, 0.0002, 0.0002, 0.0040]) == (0, 0, 0)


def test_the_control_step_commands_what_a_simulator_stepping_the_diagram_does():
    """franka_regulation's control diagram, a table and a state that move every sample:
    stepped by its discrete update (ControlStep) or advanced by a Simulator to just past
    each sample, the same torque (the table read 1 ns apart: 1e-8), the gravity
    compensation that of each new reading (a fixed input changed in place must tell the
    systems that cache on it), and with the robot's own gravity the torque less g(q)."""
    scenario = load_scenario("franka_regulation")
    setup = build_wire_experiment(scenario)
    step, robot_step = ControlStep(setup.control, 7), ControlStep(
        build_wire_experiment(scenario).control, 7, robot_gravity=True)
    other = build_wire_experiment(scenario)
    simulator = Simulator(other.control.diagram)
    context = simulator.get_mutable_context()
    table = 2.0 * np.sin(3.0 * setup.grid + np.arange(7)[:, None])
    for stepped in (step, robot_step):
        stepped.set_table(setup.grid, table)
    feedforward = other.control.feedforward
    feedforward.SetTable(feedforward.GetMyMutableContextFromRoot(context), setup.grid, table)
    model, port = setup.model, other.control.diagram.GetOutputPort("control")
    for k in range(40):
        t = k * setup.sample_period
        state = setup.initial_state + 0.05 * np.sin(0.3 * k + np.arange(14))
        other.control.diagram.GetInputPort("estimated_state").FixValue(context, state)
        if k == 0:
            simulator.Initialize()
            command, robot_command = step.start(state), robot_step.start(state)
        else:
            simulator.AdvanceTo(t + 1e-9)
            command, robot_command = step.step(t, state), robot_step.step(t, state)
        expected = port.Eval(context)
        np.testing.assert_allclose(command, expected, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(step.control(), command, rtol=0, atol=0)
        gravity = model.gravity(state[:7])
        np.testing.assert_allclose(robot_command, expected - gravity, rtol=1e-8, atol=1e-8)
        assert np.abs(gravity).max() > 1.0  # a reading whose gravity matters


def test_a_warm_started_control_step_repeats_its_trial_whatever_came_before():
    """franka_regulation warm-starts its Riccati solve from sample to sample; a trial's
    first sample is solved in full, so a second trial on the same ControlStep (its state
    holding the first trial's last solve, far from the start) commands what the first did,
    to the bit."""
    setup = build_wire_experiment(load_scenario("franka_regulation"))
    assert setup.scenario.controller.warm_start
    step = ControlStep(setup.control, 7, robot_gravity=True)
    step.set_table(setup.grid, np.zeros((7, setup.grid.size)))
    states = [setup.initial_state + 0.01 * k * np.sin(np.arange(14)) for k in range(30)]
    trials = []
    with path_override(KernelPath.NUMBA):  # the warm start's path
        for _ in range(2):
            commands = [step.start(states[0])]
            commands += [step.step(k * setup.sample_period, state)
                         for k, state in enumerate(states[1:], start=1)]
            trials.append(np.array(commands))
            held = setup.control.controller.held(
                setup.control.controller.GetMyContextFromRoot(step.context), "warm_start")
            assert held[:2].tolist() == [1.0, 1.0]  # the last sample was warm-started
    np.testing.assert_array_equal(trials[1], trials[0])


def test_the_quintic_path_rests_at_both_ends_and_its_rate_is_its_derivative():
    start, goal, duration = np.array([0.5, -1.0]), np.array([-0.25, 2.0]), 1.5
    np.testing.assert_array_equal(quintic_path(start, goal, duration, 0.0)[0], start)
    np.testing.assert_allclose(quintic_path(start, goal, duration, duration)[0], goal)
    for t in (0.0, duration, 2 * duration):
        np.testing.assert_allclose(quintic_path(start, goal, duration, t)[1], 0.0, atol=1e-15)
    np.testing.assert_array_equal(quintic_path(start, goal, duration, 3.0)[0], goal)
    step = 1e-6
    for t in (0.1, 0.6, 0.75, 1.3):
        ahead = quintic_path(start, goal, duration, t + step)[0]
        behind = quintic_path(start, goal, duration, t - step)[0]
        np.testing.assert_allclose(quintic_path(start, goal, duration, t)[1],
                                   (ahead - behind) / (2 * step), rtol=1e-7)
    middle = quintic_path(start, goal, duration, duration / 2)[0]
    np.testing.assert_allclose(middle, (start + goal) / 2)  # s(1/2) = 1/2, by symmetry


def test_rest_is_within_the_tolerances_inclusive():
    goal = np.array([1.0, 2.0])
    assert at_rest(np.array([1.001, 1.999, 0.05, -0.05]), goal, 0.001 + 1e-15, 0.05)
    assert not at_rest(np.array([1.0011, 2.0, 0.0, 0.0]), goal, 0.001, 0.05)
    assert not at_rest(np.array([1.0, 2.0, 0.0, 0.051]), goal, 0.001, 0.05)


def test_a_return_is_done_once_the_robot_has_rested_for_the_rest_time_without_a_break():
    timer = RestTimer(0.5)
    steps = [(0.0, False), (1.0, True), (1.3, True), (1.4, False), (2.0, True), (2.49, True),
             (2.5, True), (2.6, True)]
    assert [timer.done(t, resting) for t, resting in steps] == [
        False, False, False, False, False, False, True, True]  # 0.5 s from 2.0, not from 1.0


def test_the_return_move_brings_the_simulated_arm_to_rest_at_the_start():
    """On the regulation scenario's simulated plant (the literal inertias), sampled every
    2 ms with the command held: from 0.3 rad off on every joint to rest within the
    default tolerances after the path's 2 s."""
    scenario = load_scenario("regulation")
    setup = build_wire_experiment(scenario)
    robot, start = build_simulated_robot(scenario)
    simulator = Simulator(robot.diagram)
    context = simulator.get_mutable_context()
    robot.apply_plant_settings(context)
    offset = start.copy()
    offset[:3] += 0.3
    robot.reset_plant_state(robot.plant.GetMyMutableContextFromRoot(context), offset)
    actuation, state_port = robot.diagram.get_input_port(0), robot.diagram.GetOutputPort("state")
    actuation.FixValue(context, np.zeros(3))
    simulator.Initialize()
    wire, h = scenario.wire, 0.002
    move = ReturnMove(setup.model, offset[:3], start[:3], wire.return_duration,
                      wire.return_bandwidth)
    for k in range(round(4.0 / h)):
        actuation.FixValue(context, move.torque(k * h, state_port.Eval(context)))
        simulator.AdvanceTo((k + 1) * h)
    state = state_port.Eval(context)
    assert at_rest(state, start[:3], wire.rest_position_tolerance, wire.rest_velocity_tolerance)
    assert not at_rest(offset, start[:3], wire.rest_position_tolerance,
                       wire.rest_velocity_tolerance)


def _fr3_with_rotor_inertia() -> MultibodyPlant:
    """The shipped FR3 on a 1 ms discrete plant, each joint with the rotor inertia of
    Menagerie's franka_fr3 (armature 0.195 on joints 1-4, 0.074 on 5-7), which the
    description leaves out."""
    plant = MultibodyPlant(0.001)
    parser = Parser(plant)
    add_model_package(parser.package_map())
    parser.AddModels(url="package://drake_sdre/fr3.urdf")
    for index, armature in zip(plant.GetJointActuatorIndices(), [0.195] * 4 + [0.074] * 3,
                               strict=True):
        actuator = plant.get_joint_actuator(index)
        actuator.set_default_rotor_inertia(armature)
        actuator.set_default_gear_ratio(1.0)
    plant.Finalize()
    return plant


@pytest.mark.parametrize("floor, rests", [(0.0, False), (0.1, True)])
def test_the_return_move_rests_on_an_arm_heavier_than_its_model_only_with_a_floor(floor,
                                                                                 rests):
    """The FR3 with its rotor inertias (joint 7: 0.074 against the model's 1.2e-4 kg m^2)
    from 0.3 rad off on every joint: tuned to the model alone the PID's integral makes
    joint 7 unstable (Routh: k_d k_p > J k_i fails for J > 9 M), and 6 s later the arm is
    still moving far from the start; with wire.return_inertia_floor 0.1 it rests there."""
    model = ManipulatorModel.from_file("package://drake_sdre/fr3.urdf")
    plant = _fr3_with_rotor_inertia()
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    home = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    plant.SetPositions(context, home + 0.3)
    move = ReturnMove(model, home + 0.3, home, 2.0, 1.0, floor)
    actuation = plant.get_actuation_input_port()
    for k in range(6000):
        actuation.FixValue(context, move.torque(k * 1e-3, plant.GetPositionsAndVelocities(
            context)))
        simulator.AdvanceTo((k + 1) * 1e-3)
    state = plant.GetPositionsAndVelocities(context)
    assert at_rest(state, home, 1e-3, 0.05) is rests
    if not rests:
        assert np.abs(state[:7] - home).max() > 0.1


def test_the_return_move_refuses_a_bad_duration_or_bandwidth(literal_arm):
    with pytest.raises(ValueError, match="duration must be > 0"):
        ReturnMove(literal_arm, np.zeros(3), np.zeros(3), 0.0, 1.0)
    with pytest.raises(ValueError, match="bandwidth must be > 0"):
        ReturnMove(literal_arm, np.zeros(3), np.zeros(3), 1.0, float("nan"))
    with pytest.raises(ValueError, match="inertia floor must be >= 0"):
        ReturnMove(literal_arm, np.zeros(3), np.zeros(3), 1.0, 1.0, -0.1)


def test_the_return_moves_gains_take_the_inertia_floor(literal_arm):
    """At the path's end, 0.01 rad off on joint 1 and at rest: the command is g(q) plus
    3 omega^2 (M(q_b) + J I) e, J the floor."""
    goal = np.array([0.2, 0.3, -0.4])
    reading = np.r_[goal - [0.01, 0.0, 0.0], np.zeros(3)]
    omega = 2 * np.pi * 1.0
    for floor in (0.0, 0.5):
        move = ReturnMove(literal_arm, goal, goal, 1.0, 1.0, floor)
        expected = literal_arm.gravity(reading[:3]) + 3 * omega**2 * (
            literal_arm.mass_matrix(goal) + floor * np.eye(3)) @ (goal - reading[:3])
        np.testing.assert_allclose(move.torque(1.0, reading), np.clip(
            expected, -literal_arm.effort_limits(), literal_arm.effort_limits()), rtol=1e-12)


@pytest.mark.parametrize("override, words", [
    ({"wire.status_period": 0.0}, "wire.status_period must be > 0"),
    ({"wire.latency": -1e-3}, "wire.latency must be >= 0"),
    ({"wire.return_inertia_floor": -0.1}, "wire.return_inertia_floor must be >= 0"),
    ({"wire.command_channel": "PANDA_STATUS"},
     "wire.status_channel and wire.command_channel must differ"),
    ({"wire.status_channel": " "}, "wire.status_channel must name a channel"),
])
def test_bad_wire_settings_are_refused_by_name(override, words):
    with pytest.raises(ScenarioError, match=words):
        load_scenario("regulation", override)


def test_an_lcm_url_without_a_provider_is_refused_before_anything_runs(tmp_path):
    from drake_sdre.apps.cli import main

    with pytest.raises(ScenarioError, match="--lcm bogus://x: LCM has no such provider"):
        lcm_link("bogus://x")
    assert lcm_link("memq://").get_lcm_url() == "memq://"
    assert main(["serve", "regulation", "--lcm", "bogus://x", "--out",
                 str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()
    assert main(["sim-robot", "regulation", "--duration", "-1"]) == 2


def test_a_continuous_controller_is_sampled_at_the_status_period():
    setup = build_wire_experiment(load_scenario("regulation", {"wire.status_period": 0.004}))
    assert setup.sample_period == 0.004 == setup.control.controller.sample_period
    sampled = build_wire_experiment(load_scenario("vp_pendulum"))
    assert sampled.sample_period == load_scenario("vp_pendulum").controller.sample_period


def test_the_node_commands_what_the_sampled_controller_computes_in_process():
    """Given the in-process trial's states at its samples, the node's control diagram
    gives the in-process controller's u_S and r at each sample (the same systems)."""
    scenario = load_scenario("regulation", SHORT_REGULATION)
    experiment = build_experiment(scenario)
    experiment.rule = NoLearning()
    experiment.run()
    root = experiment.runner.simulator.get_context()
    state_log = experiment.controlled.loggers["state"].FindLog(root)
    feedback_log = experiment.controlled.loggers["feedback"].FindLog(root)
    setup = build_wire_experiment(scenario)
    node = ControllerNode(setup, DrakeLcm("memq://"))
    feedback = setup.control.diagram.GetOutputPort("feedback")
    scaling_log = experiment.controlled.loggers["scaling"].FindLog(root)
    table = np.zeros((3, experiment.runner.grid.size))
    node._set_table(experiment.runner.grid, table)
    instants = []
    for k in range(round(0.2 / 0.002)):
        t = k * 0.002
        instants.append(t)
        at = np.flatnonzero(np.isclose(state_log.sample_times(), t, rtol=0, atol=1e-12))
        state = state_log.data()[:, at[-1]]
        node._command(t, state, instants, table)
        after = np.searchsorted(feedback_log.sample_times(), t + 1e-12)  # held from t_k
        np.testing.assert_allclose(feedback.Eval(node._context),
                                   feedback_log.data()[:, after], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(node._outputs["scaling"].Eval(node._context),
                                   scaling_log.data()[:, after], rtol=1e-12)


def test_on_the_bench_clock_the_node_commands_what_the_controller_computes_in_process():
    """vp_experiment's trial 1 (irregular instants, the encoder): given the encoder's
    readings at the trial's instants, the node gives the in-process controller's u_S at
    each, and its total command holds the table's column of the sample."""
    scenario = load_scenario("vp_experiment", {"trials": 1})
    experiment = build_experiment(scenario)
    experiment.rule = NoLearning()
    rng = np.random.default_rng(3)
    table = rng.normal(0.0, 0.05, (1, experiment.runner.grid.size))
    experiment.runner.run(1, NoLearning(), initial_table=table)
    root = experiment.runner.simulator.get_context()
    sensed_log = experiment.controlled.loggers["sensed"].FindLog(root)
    feedback_log = experiment.controlled.loggers["feedback"].FindLog(root)
    setup = build_wire_experiment(scenario)
    node = ControllerNode(setup, DrakeLcm("memq://"))
    feedback = setup.control.diagram.GetOutputPort("feedback")
    instants = experiment.runner.trial_times(1)
    model = setup.model
    for k, t in enumerate(instants[:120]):
        after = np.searchsorted(sensed_log.sample_times(), t + 1e-12)
        reading = sensed_log.data()[:, after]
        command = node._command(t, reading, list(instants[:k + 1]), table)
        held = np.searchsorted(feedback_log.sample_times(), t + 1e-12)
        u_s = feedback.Eval(node._context)
        np.testing.assert_allclose(u_s, feedback_log.data()[:, held], rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(command, u_s + model.gravity(reading[:1]) + table[:, k],
                                   rtol=1e-12, atol=1e-12)


def test_the_node_clips_commands_past_the_effort_limits_and_counts_each():
    """A robot (on memq) that answers each command with its next status, at rest; a table
    of three times the effort limits: every command sent is the control diagram's torque
    clipped at the limits, each counted as clipped, and the trial goes on to its end (a
    command past a limit saturates; it is no divergence)."""
    scenario = load_scenario("regulation", SHORT_REGULATION)
    setup = build_wire_experiment(scenario)
    lcm = DrakeLcm("memq://")
    node = ControllerNode(setup, lcm, say=lambda line: None)
    limits = setup.model.effort_limits()
    period_us = round(setup.sample_period * 1e6)
    robot_utime = [1_000_000]

    def status() -> bytes:  # at rest
        return encode_status(_status(utime=robot_utime[0], robot_utime=robot_utime[0],
                                     velocity=np.zeros(3)))

    sent, commands = node.publish, []

    def publish_and_answer(message, torque):
        published = sent(message, torque)
        commands.append(decode_command(node._sent[-1], 3)[1])  # the bytes on the wire
        robot_utime[0] += period_us
        lcm.Publish(scenario.wire.status_channel, status())
        return published

    node.publish = publish_and_answer
    lcm.Publish(scenario.wire.status_channel, status())
    table = np.tile(3.0 * limits[:, None], (1, setup.grid.size))
    record, _ = node.run_trial(table, 1)
    assert record.status == "ok"
    assert len(commands) == round(0.2 / 0.002) + 1 == record.timing["statuses"]
    np.testing.assert_array_equal(commands, np.tile(limits, (len(commands), 1)))
    assert record.timing["clipped_commands"] == len(commands)


class _ScriptedController:
    """A clock for SimulatedRobot that steps 50 us a reading and, as it passes each
    scripted instant, publishes that command on the robot's own memq link: the controller
    of the test, on the robot's clock and nothing else."""

    def __init__(self, lcm: DrakeLcm, script: list[tuple[float, float, np.ndarray]]):
        self._lcm, self._script, self.now = lcm, sorted(script, key=lambda item: item[0]), 0.0

    def __call__(self) -> float:
        self.now += 5e-5
        while self._script and self._script[0][0] <= self.now:
            _, answered, torque = self._script.pop(0)
            self._lcm.Publish("COMMAND", encode_command(round(answered * 1e6), torque))
        return self.now


def test_the_robot_integrates_a_period_ahead_and_back_again_when_another_command_comes():
    """The arm at 10 ms: each status answered 2 ms after it, and the fourth period's answer
    overridden by a second command 5 ms after the status (after the robot integrated that
    period ahead). The statuses equal an offline simulation of the same torques applied at
    the same instants, and differ from one where the second command applied only at the
    period's end (what integrating ahead without going back would give)."""
    robot, initial_state = build_simulated_robot(load_scenario("regulation"))
    period, count = 0.01, 8
    torques = [np.array([0.3 * k, -0.2, 0.1 * (k % 3)]) for k in range(count)]
    script = [(k * period + 0.002, k * period, torques[k]) for k in range(count)]
    override = (3 * period + 0.005, 3 * period, np.array([2.0, 1.5, -1.0]))
    lcm = DrakeLcm("memq://")
    clock = _ScriptedController(lcm, [*script, override])
    statuses = []
    lcm.Subscribe("STATUS", lambda data: statuses.append(decode_status(data, 3)))
    simulated = SimulatedRobot(robot, initial_state, status_intervals(period), lcm,
                               status_channel="STATUS", command_channel="COMMAND",
                               watchdog_time=1.0, clock=clock)
    report = simulated.run(count * period)
    lcm.HandleSubscriptions(0)
    assert report.periods == count and report.held_commands == 0

    def offline(schedule):
        reference, state = build_simulated_robot(load_scenario("regulation"))
        simulator = Simulator(reference.diagram)
        context = simulator.get_mutable_context()
        reference.apply_plant_settings(context)
        reference.reset_plant_state(reference.plant.GetMyMutableContextFromRoot(context),
                                    state)
        actuation, port = reference.diagram.get_input_port(0), reference.diagram.GetOutputPort(
            "state")
        actuation.FixValue(context, np.zeros(3))
        simulator.Initialize()
        states = []
        for k in range(count):
            states.append(port.Eval(context).copy())
            for applies, torque in schedule:
                if k * period <= applies < (k + 1) * period:
                    simulator.AdvanceTo(applies)
                    actuation.FixValue(context, torque)
            simulator.AdvanceTo((k + 1) * period)
        return np.array(states)

    published = np.array([np.concatenate([status.position, status.velocity])
                          for status in statuses[:count]])
    schedule = [(applies, torque) for applies, _, torque in script]
    right = offline(sorted([*schedule, (override[0], override[2])], key=lambda item: item[0]))
    wrong = offline(sorted([*schedule, (4 * period - 1e-9, override[2])],
                           key=lambda item: item[0]))
    assert [status.robot_utime for status in statuses[:count]] == [
        round(k * period * 1e6) for k in range(count)]
    # Both integrate with the error-controlled RK3 at accuracy 1e-4, their steps cut at
    # other instants: 7e-4 apart here; the second command 5 ms late moves v by 0.065.
    mismatch = np.abs(published - right).max()
    assert mismatch <= 2e-3
    assert np.abs(published[4:] - wrong[4:]).max() > 10 * mismatch


def test_a_braked_robot_holds_its_joints_still_and_says_it_is_braked():
    """The arm at 10 ms, commanded in its first two periods only (a torque that moves it),
    its watchdog at 25 ms: it brakes, and every status after says REFLEX with the joints
    still (velocity 0) where they stopped."""
    robot, initial_state = build_simulated_robot(load_scenario("regulation"))
    period, count = 0.01, 10
    script = [(k * period + 0.002, k * period, np.array([3.0, -2.0, 1.0])) for k in range(2)]
    lcm = DrakeLcm("memq://")
    statuses = []
    lcm.Subscribe("STATUS", lambda data: statuses.append(decode_status(data, 3)))
    simulated = SimulatedRobot(robot, initial_state, status_intervals(period), lcm,
                               status_channel="STATUS", command_channel="COMMAND",
                               watchdog_time=0.025, clock=_ScriptedController(lcm, script))
    report = simulated.run(count * period)
    lcm.HandleSubscriptions(0)
    assert report.brakings == 1
    modes = [status.mode for status in statuses[:count]]
    assert modes[1] is RobotMode.MOVE and modes[-1] is RobotMode.REFLEX
    braked = [status for status in statuses[:count] if status.mode is RobotMode.REFLEX]
    assert len(braked) >= 4 and np.abs(statuses[1].velocity).max() > 1e-3  # it had moved
    for status in braked:
        np.testing.assert_array_equal(status.velocity, np.zeros(3))
        np.testing.assert_array_equal(status.position, braked[0].position)
