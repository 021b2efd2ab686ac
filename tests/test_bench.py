"""The simulated bench (docs/method.md §10, vp_experiment): rotor, servo, friction, encoder,
irregular sampling, each alone against its closed form, then wired into the trial loop."""

from __future__ import annotations

import dataclasses
import itertools
import math
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_sdre.control.sddre_evaluation import evaluate
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.trials import TrialHistory
from drake_sdre.model.sample_timing import SampleTiming
from drake_sdre.model.vp_hardware import BenchEffects, PivotFriction, RotorActuator, quantize_angle
from drake_sdre.systems import (
    CoulombFriction,
    Encoder,
    FeedforwardSource,
    PitchCommand,
    PitchServo,
    RotorTorque,
)

ROTOR = RotorActuator()
COUNT = 2 * math.pi / 10000  # vp_experiment's encoder: 10000 counts per revolution


# --- the rotor ------------------------------------------------------------------------------

def test_thrust_slope_is_the_lift_constant_at_the_pwm_speed():
    omega = 0.66 * 1150.0
    assert ROTOR.rotor_speed == pytest.approx(omega, rel=1e-15)
    assert ROTOR.thrust_slope == pytest.approx(3.32e-6 * omega**2 / math.radians(10), rel=1e-14)


def test_rotor_torque_is_linear_in_pitch_each_side_of_the_offset():
    offset, slope = ROTOR.zero_pitch_offset, ROTOR.lever_arm * ROTOR.thrust_slope
    assert ROTOR.torque(offset) == 0.0
    for pitch in (0.0, 0.05, -0.2, 0.4):
        ratio = 1.0 if pitch >= offset else 0.85
        assert ROTOR.torque(pitch) == pytest.approx(ratio * slope * (pitch - offset), rel=1e-14)


def test_the_ideal_rotor_inverts_the_pitch_command_exactly():
    ideal = dataclasses.replace(ROTOR, negative_pitch_ratio=1.0, zero_pitch_offset=0.0)
    for torque in (-2.0, -0.3, 0.0, 0.7, 2.5):
        assert ideal.torque(ideal.pitch_command(torque)) == pytest.approx(torque, abs=1e-15)


def test_the_rotor_holds_the_initial_angle_with_a_margin():
    holding = 0.870 * 9.81 * 0.29 * math.sin(0.6519)  # m g r_c sin(theta_0), models/README.md
    assert holding == pytest.approx(1.50, abs=0.005)
    assert 1.5 < ROTOR.torque_limit / holding < 2.5


def test_servo_rate_is_the_clipped_lag():
    assert ROTOR.servo_rate(0.0, 0.05) == pytest.approx(0.05 / 0.025)
    assert ROTOR.servo_rate(0.0, 0.3) == ROTOR.servo_rate_limit
    assert ROTOR.servo_rate(0.0, -0.3) == -ROTOR.servo_rate_limit
    # beyond the range the target is the range's end
    assert ROTOR.servo_rate(ROTOR.pitch_limit, 1.0) == 0.0


@pytest.mark.parametrize("field, value", [("lift_constant", 0.0), ("pitch_limit", -0.1),
                                          ("pwm_fraction", 1.2), ("servo_rate_limit", math.nan),
                                          ("zero_pitch_offset", math.inf)])
def test_bad_rotor_settings_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        RotorActuator(**{field: value})


def test_the_rotor_settings_edge_values_are_accepted():
    """A full-power rotor (pwm_fraction = 1) and no zero-pitch offset are valid settings."""
    full = RotorActuator(pwm_fraction=1.0, zero_pitch_offset=0.0)
    assert full.rotor_speed == full.full_power_speed
    assert full.torque(0.0) == 0.0


def test_the_rotor_is_for_a_robot_of_one_actuated_joint():
    BenchEffects(actuator=ROTOR).check_robot(np.eye(1))
    BenchEffects(friction=PivotFriction()).check_robot(np.eye(3))  # no rotor: any robot
    for actuation in (np.eye(2), np.eye(3), np.array([[0.5]])):
        with pytest.raises(ValueError, match="one actuated joint"):
            BenchEffects(actuator=ROTOR).check_robot(actuation)


def simulate_servo(command: float, t_end: float, accuracy: float = 1e-10) -> float:
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource([command]))
    servo = builder.AddSystem(PitchServo(ROTOR))
    builder.Connect(source.get_output_port(), servo.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    simulator.Initialize()
    simulator.AdvanceTo(t_end)
    context = simulator.get_context()
    return servo.get_output_port().Eval(servo.GetMyContextFromRoot(context))[0]


def test_servo_within_its_rate_limit_is_a_first_order_lag():
    command = 0.05  # initial rate 2 rad/s < 8 rad/s
    for t in (0.01, 0.05, 0.2):
        expected = command * (1 - math.exp(-t / ROTOR.servo_time_constant))
        assert simulate_servo(command, t) == pytest.approx(expected, rel=1e-6)


def test_servo_slews_at_its_rate_limit_then_lags():
    command = 0.4  # (0.4 - 0) / 0.025 = 16 rad/s > 8 rad/s: a ramp until 0.4 - beta = 0.2
    assert simulate_servo(command, 0.02) == pytest.approx(8.0 * 0.02, rel=1e-6)
    t_switch = 0.2 / 8.0
    expected = command - 0.2 * math.exp(-(0.06 - t_switch) / ROTOR.servo_time_constant)
    assert simulate_servo(command, 0.06) == pytest.approx(expected, rel=1e-5)


def test_servo_stops_at_its_range():
    assert simulate_servo(1.0, 1.0) == pytest.approx(ROTOR.pitch_limit, rel=1e-8)


def test_pitch_command_and_rotor_torque_systems_follow_the_numerics():
    command, rotor = PitchCommand(ROTOR), RotorTorque(ROTOR)
    for system, function, value in ((command, ROTOR.pitch_command, 1.3),
                                    (rotor, ROTOR.torque, -0.12)):
        context = system.CreateDefaultContext()
        system.get_input_port().FixValue(context, [value])
        assert system.get_output_port().Eval(context)[0] == function(value)


# --- friction and the encoder -----------------------------------------------------------------

def test_coulomb_friction_opposes_the_velocity():
    friction = CoulombFriction(1, PivotFriction(0.02, 0.01))
    context = friction.CreateDefaultContext()
    for velocity in (-1.0, -0.005, 0.0, 0.003, 2.0):
        friction.get_input_port().FixValue(context, [0.3, velocity])
        expected = -0.02 * math.tanh(velocity / 0.01)
        assert friction.get_output_port().Eval(context)[0] == pytest.approx(expected, abs=1e-17)
    with pytest.raises(ValueError, match="coulomb_torque"):
        PivotFriction(-0.1)
    assert np.array_equal(PivotFriction(0.0).torque(np.array([-1.0, 2.0])), [0.0, 0.0])


def test_quantize_angle_rounds_to_whole_counts():
    angles = np.array([0.0, 0.4 * COUNT, 0.6 * COUNT, -2.51 * COUNT, 1.0])
    quantized = quantize_angle(angles, 10000)
    assert np.allclose(quantized / COUNT, np.round(angles / COUNT), atol=1e-9)
    assert np.all(np.abs(quantized - angles) <= COUNT / 2 + 1e-15)


def encoder_on_a_ramp(instants, tick, schedule="instants"):
    """An encoder reading q = 0.37 t + 0.1; its readings at each of ``instants``. With a
    tick, its samples are scheduled at ``instants``, at ``schedule`` (an array), or left
    at the default (``schedule=None``: every h)."""
    ramp = PiecewisePolynomial.FirstOrderHold([0.0, 10.0], [[0.1, 3.8], [0.37, 0.37]])
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(ramp))
    encoder = builder.AddSystem(Encoder(1, 10000, 0.03125, tick))
    builder.Connect(source.get_output_port(), encoder.get_input_port_state())
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    encoder_context = encoder.GetMyMutableContextFromRoot(context)
    if tick > 0 and schedule is not None:
        encoder.SetSampleInstants(encoder_context,
                                  instants if isinstance(schedule, str) else schedule)
    simulator.Initialize()
    readings, midway = [], []
    for start, end in itertools.pairwise(instants):
        readings.append(encoder.get_output_port().Eval(encoder_context).copy())
        simulator.AdvanceTo(0.5 * (start + end))
        midway.append(encoder.get_output_port().Eval(encoder_context).copy())
        simulator.AdvanceTo(end)
        simulator.AdvancePendingEvents()  # the sample at ``end`` (x+ at t = end)
    readings.append(encoder.get_output_port().Eval(encoder_context).copy())
    return np.array(readings), np.array(midway)


@pytest.mark.parametrize("tick", [0.0, 2.0**-10])
def test_encoder_reads_quantized_angles_and_their_backward_difference(tick):
    instants = (np.arange(9) * 0.03125 if tick == 0
                else np.array([0, 20, 51, 80, 101, 140, 161, 190]) * tick)
    readings, midway = encoder_on_a_ramp(instants, tick)
    angles = quantize_angle(0.1 + 0.37 * instants, 10000)
    assert np.array_equal(readings[:, 0], angles)
    velocities = np.concatenate([[0.0], np.diff(angles) / np.diff(instants)])
    assert np.allclose(readings[:, 1], velocities, rtol=1e-13, atol=0)
    assert np.array_equal(midway, readings[:-1])  # held between samples


@pytest.mark.parametrize("arguments, message", [
    ((0, 100, 0.01), "size must be >= 1"),
    ((1, 0, 0.01), "counts_per_revolution must be a whole number >= 1"),
    ((1, 2.5, 0.01), "counts_per_revolution must be a whole number >= 1"),
    ((1, 100, 0.0), "the sample period must be finite and > 0"),
    ((1, 100, math.inf), "the sample period must be finite and > 0"),
    ((1, 100, math.nan), "the sample period must be finite and > 0"),
    ((1, 100, 0.01, -1e-3), "sample_tick must be finite and >= 0"),
    ((1, 100, 0.01, math.inf), "sample_tick must be finite and >= 0"),
    ((1, 100, 0.0105, 0.001), "the sample period 0.0105 is not a whole number of ticks"),
    ((1, 100, 0.01 * (1 + 1e-7), 0.001), "the sample period 0.010000001")])
def test_bad_sampled_system_settings_are_refused(arguments, message):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        Encoder(*arguments)


def test_sampled_system_edge_settings_are_accepted():
    assert Encoder(1, 1, 0.01).counts_per_revolution == 1
    for period in (0.01, 0.01 * (1 + 1e-10)):  # a whole number of ticks, to rounding
        assert Encoder(1, 100, period, 0.001).sample_tick == 0.001
    encoder = Encoder(1, 4096, 2.0**-5, 2.0**-10)
    context = encoder.CreateDefaultContext()
    encoder.SetSampleInstants(context, [0.0])  # the sample at t = 0 alone
    encoder.SetSampleInstants(context, [0.0, 2.0**-5 * (1 + 1e-12)])  # on a tick, rounded
    for instants, message in (([0.0, 2.0**-5, 2.0**-5], "increase"),
                              ([0.0, 2.0**-5 + 1e-10], "whole number of ticks"),
                              ([], "start at 0")):
        with pytest.raises(ValueError, match=message):
            encoder.SetSampleInstants(context, instants)


def test_a_scheduled_encoder_reads_at_its_instants_only():
    """Every h by default (a tick clock), at the instants it is given otherwise, and
    never after the last of them."""
    tick = 2.0**-10
    regular, _ = encoder_on_a_ramp(np.arange(5) * 2.0**-5, 0.0)
    by_default, _ = encoder_on_a_ramp(np.arange(5) * 2.0**-5, tick, schedule=None)
    np.testing.assert_array_equal(by_default, regular)
    instants = np.array([0, 20, 51]) * tick
    readings, _ = encoder_on_a_ramp(np.r_[instants, 80 * tick], tick, schedule=instants)
    np.testing.assert_array_equal(readings[-1], readings[-2])  # no sample after 51 ticks


def test_a_regular_system_refuses_a_schedule():
    encoder = Encoder(1, 4096, 0.03)
    with pytest.raises(RuntimeError, match="sample_tick"):
        encoder.SetSampleInstants(encoder.CreateDefaultContext(), [0.0, 0.03])


@pytest.mark.parametrize("instants, message", [([0.01, 0.05], "start at 0"),
                                               ([0.0, 0.05, 0.04], "increase"),
                                               ([0.0, 0.0301], "whole number of ticks")])
def test_bad_sample_instants_are_refused(instants, message):
    encoder = Encoder(1, 4096, 2.0**-5, 2.0**-10)
    with pytest.raises(ValueError, match=message):
        encoder.SetSampleInstants(encoder.CreateDefaultContext(), instants)


def test_a_period_off_the_tick_is_refused():
    with pytest.raises(ValueError, match="whole number of ticks"):
        Encoder(1, 4096, 0.03, 2.0**-10)


def test_zero_order_hold_feedforward_holds_each_column():
    source = FeedforwardSource(1, [0.0, 0.1, 0.25], [[1.0, -2.0, 5.0]], zero_order_hold=True)
    context = source.CreateDefaultContext()
    for time, expected in ((0.0, 1.0), (0.099, 1.0), (0.1, -2.0), (0.2, -2.0), (0.3, -2.0)):
        context.SetTime(time)
        assert source.get_output_port().Eval(context)[0] == expected


# --- the sample timing ------------------------------------------------------------------------

def test_sample_instants_are_whole_ticks_in_range_and_repeatable():
    timing = SampleTiming()
    instants = timing.instants(3)
    intervals = np.diff(instants)
    assert instants[0] == 0.0 and instants.size == 251
    assert np.array_equal(instants / timing.tick, np.round(instants / timing.tick))
    assert np.all(intervals >= timing.min_interval - timing.tick / 2)
    assert np.all(intervals <= timing.max_interval + timing.tick / 2)
    assert np.array_equal(instants, SampleTiming().instants(3))
    assert not np.array_equal(instants, timing.instants(4))
    assert not np.array_equal(instants, SampleTiming(seed=2).instants(3))


def test_trial_means_spread_about_the_mean():
    timing = SampleTiming()
    means = np.array([np.mean(timing.intervals(trial)) for trial in range(1, 201)])
    # a trial's mean: uniform over mean +- trial_spread, plus sigma / sqrt(250) of jitter
    margin = 4 * timing.step_spread / math.sqrt(timing.samples) + timing.tick / 2
    assert np.all(np.abs(means - timing.mean) <= timing.trial_spread + margin)
    assert abs(np.mean(means) - timing.mean) < 3 * timing.trial_spread / math.sqrt(3 * 200)
    assert np.std(means) > 0.5 * timing.trial_spread / math.sqrt(3)


def test_sample_intervals_are_the_documented_draws():
    """The intervals against the module's rule, drawn here from the same generator: mu_i
    uniform, then mu_i + step_spread xi clipped and rounded to ticks."""
    timing = SampleTiming()
    for trial in (1, 7):
        generator = np.random.default_rng([timing.seed, trial])
        trial_mean = generator.uniform(timing.mean - timing.trial_spread,
                                       timing.mean + timing.trial_spread)
        drawn = trial_mean + timing.step_spread * generator.standard_normal(timing.samples)
        expected = np.round(np.clip(drawn, timing.min_interval, timing.max_interval)
                            / timing.tick) * timing.tick
        assert np.array_equal(timing.intervals(trial), expected)


def test_the_sample_timings_edge_values_are_accepted():
    one = SampleTiming(samples=1)
    assert one.instants(1).shape == (2,)
    still = SampleTiming(trial_spread=0.0, step_spread=0.0)  # every interval the mean's
    assert np.array_equal(still.intervals(2), np.full(250, np.round(0.028 * 1024) / 1024))
    tick = 2.0**-6
    fixed = SampleTiming(min_interval=tick, max_interval=tick, tick=tick)  # all equal
    assert np.array_equal(fixed.intervals(3), np.full(250, tick))


@pytest.mark.parametrize("changes, message", [
    ({"samples": 0}, "samples must be a whole number >= 1"),
    ({"samples": 2.5}, "samples must be a whole number >= 1"),
    ({"mean": -0.01}, "mean must be finite and > 0"),
    ({"mean": 0.0}, "mean must be finite and > 0"),
    ({"mean": math.inf}, "mean must be finite and > 0"),
    ({"tick": math.nan}, "tick must be finite and > 0"),
    ({"min_interval": 0.05}, "need tick <= min_interval <= max_interval"),
    ({"tick": 0.03}, "need tick <= min_interval <= max_interval"),
    ({"trial_spread": 0.03}, "trial_spread must be smaller than mean"),
    ({"trial_spread": 0.028}, "trial_spread must be smaller than mean"),
    ({"trial_spread": -0.001}, "trial_spread must be finite and >= 0"),
    ({"step_spread": math.nan}, "step_spread must be finite and >= 0"),
    ({"step_spread": math.inf}, "step_spread must be finite and >= 0")])
def test_bad_sample_timings_are_refused(changes, message):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        SampleTiming(**changes)


# --- wired into the trial loop ---------------------------------------------------------------

ALL_OFF = {"bench.actuator": False, "bench.coulomb_torque": 0.0, "bench.encoder_counts": 0,
           "bench.irregular_sampling": False}


def run(name: str, **overrides):
    experiment = build_experiment(load_scenario(name, overrides))
    return experiment, experiment.run()


def held_log(experiment, name: str, instants: np.ndarray) -> np.ndarray:
    """A held signal's log read from each instant on (the first entry after it)."""
    log = experiment.controlled.loggers[name].FindLog(experiment.runner.simulator.get_context())
    indices = np.searchsorted(log.sample_times(), instants, side="right")
    return log.data()[:, np.minimum(indices, log.sample_times().size - 1)]


@pytest.fixture(scope="module")
def bench_trial():
    """One trial of vp_experiment: the experiment and its history."""
    return run("vp_experiment", trials=1)


def test_the_controller_acts_on_this_samples_encoder_reading(bench_trial):
    experiment, history = bench_trial
    data = history.data[0]
    instants = data.times[:-1]
    feedback = held_log(experiment, "feedback", instants)[0]
    expected = (-data.position_gain[:-1, 0, 0] * data.sensed_position_error[0, :-1]
                - data.velocity_gain[:-1, 0, 0] * data.sensed_velocity_error[0, :-1])
    assert np.allclose(feedback, expected, rtol=1e-12, atol=1e-14)
    assert np.array_equal(data.sensed_position[0], quantize_angle(data.position[0], 10000))


def test_the_gains_count_samples_and_r_integrates_the_elapsed_interval(bench_trial):
    experiment, history = bench_trial
    data, scenario = history.data[0], experiment.scenario
    controller = experiment.controlled.controller
    parameters = controller.GetParameters(controller.GetMyContextFromRoot(
        experiment.runner.simulator.get_context()))
    h = scenario.controller.sample_period
    r_used = np.concatenate([[parameters.r0], data.scaling[:-1]])  # r is held as r_(k+1)
    for k in (0, 7, 120, 249):
        state = np.array([data.sensed_position[0, k], data.sensed_velocity[0, k]])
        reference = evaluate(experiment.controlled.controller_model, state, k * h, r_used[k],
                             parameters)
        assert np.allclose(data.position_gain[k], reference.position_gain, rtol=1e-12)
    intervals = np.diff(data.times)
    steps = np.diff(r_used)[1:]  # r_(k+1) - r_k for k >= 1
    rates = data.scaling_rates[:, 1:-1].sum(axis=0)
    free = (r_used[2:] > parameters.r0) & (r_used[2:] < 2 * parameters.r0 * (1 - 1e-12))
    assert free.sum() > 50
    assert np.allclose(steps[free], (intervals[:-1] * rates)[free], rtol=1e-10, atol=1e-15)


def test_all_bench_effects_off_is_the_ideal_pendulum_exactly():
    _, ideal = run("vp_pendulum", trials=2)
    _, off = run("vp_experiment", trials=2, **ALL_OFF)
    assert [r.final_joint_error for r in off.records] == [
        r.final_joint_error for r in ideal.records]
    for mine, theirs in zip(off.data, ideal.data, strict=True):
        assert mine.sensed_position is None and mine.actuator_command is None
        for name, value in theirs.arrays().items():
            assert np.array_equal(mine.arrays()[name], value, equal_nan=True), name


@pytest.fixture(scope="module")
def ideal_trial():
    """vp_pendulum's first trial."""
    return run("vp_pendulum", trials=1)[1].data[0]


@pytest.mark.parametrize("effect", [{"bench.actuator": True}, {"bench.coulomb_torque": 0.02},
                                    {"bench.encoder_counts": 10000},
                                    {"bench.irregular_sampling": True}])
def test_each_bench_effect_alone_moves_the_motion_off_the_ideal(effect, ideal_trial):
    _, history = run("vp_experiment", trials=1, **{**ALL_OFF, **effect})
    data = history.data[0]
    assert history.records[0].status == "ok"
    ideal = np.interp(data.times, ideal_trial.times, ideal_trial.position[0])
    assert 1e-3 < np.max(np.abs(data.position[0] - ideal)) < 0.3
    assert history.records[0].final_joint_error < 0.05


@pytest.fixture(scope="module")
def bench_run():
    """vp_experiment's ten trials."""
    return run("vp_experiment")[1]


def test_vp_experiment_final_error_falls_over_ten_trials(bench_run):
    errors = np.array([abs(data.position_error[0, -1]) for data in bench_run.data])
    assert [record.status for record in bench_run.records] == ["ok"] * 10
    assert abs(bench_run.data[0].sensed_position_error[0, -1]) >= 3 * COUNT  # resolved
    # A constant torque bias b decays as (1 - beta_R K / (K + m g r_c)) ~ 0.92 per trial
    # under [E31] (docs/method.md §10): after nine updates to about 0.45 of trial 1's.
    assert errors[-1] < 0.6 * errors[0]


def test_vp_experiment_trials_last_different_times(bench_run):
    durations = np.array([data.times[-1] for data in bench_run.data])
    assert np.unique(durations).size == 10
    assert all(data.times.size == 251 for data in bench_run.data)
    means = durations / 250
    assert np.all((means > 0.026 - 0.001) & (means < 0.030 + 0.001))


def test_the_same_seed_gives_the_same_numbers_and_another_seed_others():
    _, first = run("vp_experiment", trials=2)
    _, again = run("vp_experiment", trials=2)
    _, other = run("vp_experiment", trials=2, **{"bench.seed": 2})
    for mine, theirs in zip(first.data, again.data, strict=True):
        for name, value in mine.arrays().items():
            assert np.array_equal(theirs.arrays()[name], value, equal_nan=True), name
    assert first.data[0].times[-1] != other.data[0].times[-1]


def test_the_inverted_pendulum_on_the_bench_ends_every_trial_upright():
    _, history = run("vp_experiment_inverted", trials=3)
    assert [record.status for record in history.records] == ["ok"] * 3
    assert all(abs(data.position[0, -1]) < 0.02 for data in history.data)


@pytest.mark.parametrize(("name", "overrides", "message"), [
    ("vp_experiment", {"controller.sample_period": 0.0}, "need a sampled controller"),
    ("vp_experiment", {"t_final": 6.0}, "t_final must be samples x"),
    ("vp_experiment", {"bench.encoder_counts": -1}, "encoder_counts must be >= 0"),
    ("vp_experiment", {"bench.sample_tick": 0.001}, "not a whole number"),
    ("vp_experiment", {"bench.pitch_limit": -1.0}, "pitch_limit must be finite"),
    ("regulation", {"bench.actuator": True}, "one actuated joint"),
])
def test_bad_bench_settings_are_refused(name, overrides, message):
    with pytest.raises(ScenarioError, match=message):
        build_experiment(load_scenario(name, {"trials": 1, **overrides}))


def test_running_vp_experiment_writes_the_sources_three_figures(tmp_path):
    from drake_sdre.apps.study import run_named

    run_named("vp_experiment", {"trials": 2}, tmp_path, quiet=True)
    for name in ("sample_intervals.png", "angle_error.png", "servo_command.png"):
        assert (tmp_path / name).stat().st_size > 10_000, name
    history = TrialHistory.load(tmp_path / "history.npz")
    assert history.data[1].sensed_position.shape == (1, 251)
    assert np.array_equal(history.grid, np.arange(251.0))


def test_a_batch_over_seeds_retunes_one_diagram_to_the_fresh_result():
    experiment = build_experiment(load_scenario("vp_experiment", {"trials": 1}))
    experiment.run()
    reseeded = load_scenario("vp_experiment", {"trials": 1, "bench.seed": 7})
    assert experiment.can_retune(reseeded)
    experiment.retune(reseeded)
    retuned = experiment.run()
    _, fresh = run("vp_experiment", trials=1, **{"bench.seed": 7})
    assert np.array_equal(retuned.data[0].times, fresh.data[0].times)
    assert np.array_equal(retuned.data[0].position, fresh.data[0].position)
    assert not experiment.can_retune(load_scenario("vp_experiment", {"bench.samples": 200,
                                                                     "t_final": 200 * 27 / 1024}))


def test_check_scenario_refuses_the_rotor_on_the_arm():
    from drake_sdre.experiments.build import check_scenario

    with pytest.raises(ScenarioError, match="one actuated joint"):
        check_scenario(load_scenario("regulation", {"bench.actuator": True}))
