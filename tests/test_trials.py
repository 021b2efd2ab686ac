"""The trial loop on the real regulation scenario: learning, repeatability, accuracy, files."""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np
import pytest
from pydrake.systems.framework import EventStatus

from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.trials import DivergenceBounds, KeptLogs, TrialHistory, TrialRunner
from drake_sdre.model.kinematics import SphericalArmGeometry
from drake_sdre.results.store import summary, write_results
from drake_sdre.results.tables import markdown_table, table_row


@pytest.fixture(scope="module")
def regulation_runs():
    """The regulation scenario, 3 trials, run twice on one built diagram."""
    experiment = build_experiment(load_scenario("regulation", {"trials": 3}))
    return experiment, experiment.run(), experiment.run()


def test_regulation_final_error_falls(regulation_runs):
    _, history, _ = regulation_runs
    assert [record.status for record in history.records] == ["ok"] * 3
    errors = history.final_errors()
    assert errors[1] < errors[0] and errors[2] < errors[1]


def test_identical_runs_give_identical_numbers(regulation_runs):
    _, first, second = regulation_runs
    np.testing.assert_array_equal(first.final_errors(), second.final_errors())
    for a, b in zip(first.data, second.data, strict=True):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.scaling, b.scaling)
    np.testing.assert_array_equal(first.last_good_table, second.last_good_table)


def test_logs_are_on_the_grid_and_end_at_rest_near_the_target(regulation_runs):
    experiment, history, _ = regulation_runs
    data = history.data[-1]
    assert data.times[0] == 0.0 and data.times[-1] == 4.0 and data.times.size == 4001
    assert np.all(np.isfinite(data.position)) and np.all(np.isfinite(data.position_gain))
    np.testing.assert_allclose(data.position[:, 0], experiment.runner._initial_state[:3])
    assert np.linalg.norm(data.final_velocity_error) < 0.05
    r_max = experiment.scenario.r_law.r_max_over_r0 * experiment.scenario.controller.resolved_r0()
    assert np.nanmax(data.scaling) <= r_max * (1 + 1e-6)


def test_history_round_trips_through_disk(regulation_runs, tmp_path):
    _, history, _ = regulation_runs
    history.save(tmp_path / "history.npz")
    loaded = TrialHistory.load(tmp_path / "history.npz")
    np.testing.assert_array_equal(loaded.final_errors(), history.final_errors())
    np.testing.assert_array_equal(loaded.tables[2], history.tables[2])
    np.testing.assert_array_equal(loaded.data[1].velocity_gain, history.data[1].velocity_gain)
    assert loaded.records == history.records
    assert [record.trial for record in loaded.records] == [1, 2, 3]
    np.testing.assert_array_equal(loaded.grid, history.grid)
    np.testing.assert_array_equal(loaded.last_good_table, history.last_good_table)
    assert loaded.last_good_table.shape == (3, 4001)


@pytest.mark.parametrize("kept, logged", [("first_last", [1, 3]), ("none", []),
                                          ("all", [1, 2, 3])])
def test_a_history_keeps_the_logs_asked_for_and_every_record(regulation_runs, tmp_path,
                                                             kept, logged):
    _, history, _ = regulation_runs
    history.save(tmp_path / "history.npz", KeptLogs(kept))
    loaded = TrialHistory.load(tmp_path / "history.npz")
    assert loaded.records == history.records
    assert loaded.trials_with_logs() == logged
    for number, data, table in zip(logged, loaded.data, loaded.tables, strict=True):
        np.testing.assert_array_equal(data.position, history.data[number - 1].position)
        np.testing.assert_array_equal(table, history.tables[number - 1])
    np.testing.assert_array_equal(loaded.last_good_table, history.last_good_table)
    # a history read back with fewer logs saves what it holds
    loaded.save(tmp_path / "again.npz")
    assert TrialHistory.load(tmp_path / "again.npz").trials_with_logs() == logged


def test_a_history_without_a_last_good_table_round_trips(regulation_runs, tmp_path):
    _, history, _ = regulation_runs
    partial = TrialHistory(grid=history.grid, records=history.records[:1],
                           tables=history.tables[:1], data=history.data[:1])
    partial.save(tmp_path / "history.npz")
    loaded = TrialHistory.load(tmp_path / "history.npz")
    assert loaded.last_good_table is None
    assert loaded.records == partial.records


def test_summary_follows_the_schema(regulation_runs, tmp_path):
    experiment, history, _ = regulation_runs
    folder = write_results(tmp_path / "out", experiment.scenario, history)
    document = json.loads((folder / "summary.json").read_text())
    assert document == json.loads(json.dumps(summary(experiment.scenario, history)))
    assert document["scenario"] == "regulation"
    assert document["config"]["controller"]["rho2_bar"] == pytest.approx(27 / 4 * 1.1**2)
    assert len(document["config"]["controller"]["F"]) == 6
    for index, trial in enumerate(document["trials"], start=1):
        assert trial["trial"] == index and trial["status"] == "ok"
        assert isinstance(trial["final_ee_error_m"], float) and trial["final_ee_error_m"] > 0
        assert isinstance(trial["final_joint_error"], float)
        assert trial["rms_ee_error_m"] is None
        assert len(trial["max_abs_torque"]) == 3
        assert trial["wall_time_s"] > 0
    for name in ("history.npz", "final_error.png", "scaling.png", "lyapunov.png",
                 "lyapunov_rate.png", "end_effector_error.png", "torques.png"):
        assert (folder / name).stat().st_size > 0


def test_tightening_the_integrator_tenfold_changes_results_by_under_one_percent():
    """docs/method.md §11 e, on two learning trials of the regulation."""
    records = {}
    for accuracy in (1e-4, 1e-5):
        scenario = load_scenario("regulation", {"trials": 2, "accuracy": accuracy})
        records[accuracy] = build_experiment(scenario).run().records
    for coarse, fine in zip(records[1e-4], records[1e-5], strict=True):
        assert coarse.final_ee_error_m == pytest.approx(fine.final_ee_error_m, rel=0.01)
        assert coarse.max_scaling == pytest.approx(fine.max_scaling, rel=0.01)
        np.testing.assert_allclose(coarse.max_abs_torque, fine.max_abs_torque, rtol=0.01)


def test_a_diverging_trial_is_recorded_and_the_history_kept(regulation_runs):
    experiment, _, _ = regulation_runs
    controlled = experiment.controlled
    runner = TrialRunner(controlled, experiment.runner._initial_state, 4.0,
                         experiment.runner.grid, bounds=DivergenceBounds(max_abs_torque=5.0))
    history = runner.run(3, experiment.rule)
    assert len(history.records) == 1
    assert history.records[0].status.startswith("diverged at t = ")
    assert "|u| exceeded 5" in history.records[0].status
    np.testing.assert_array_equal(history.last_good_table, 0.0)
    # A given first table is the one the first trial runs with.
    first_table = np.full((3, runner.grid.size), 0.5)
    started = runner.run(2, experiment.rule, initial_table=first_table.tolist())
    np.testing.assert_array_equal(started.tables[0], first_table)
    assert started.tables[0].dtype == float and started.records[0].trial == 1
    with pytest.raises(ValueError, match="trials must be >= 1, got 0"):
        runner.run(0, experiment.rule)


def test_pd_baseline_runs_through_the_same_loop():
    history = build_experiment(load_scenario("regulation_pd", {"trials": 2})).run()
    assert [record.status for record in history.records] == ["ok", "ok"]
    np.testing.assert_array_equal(history.data[0].position_gain[0], np.eye(3))
    np.testing.assert_array_equal(history.data[0].velocity_gain[-1], 2 * np.eye(3))
    assert np.all(np.isnan(history.data[0].scaling))
    assert math.isnan(history.records[0].max_scaling)  # no r under PD


def test_pd_history_round_trips_with_its_missing_scaling(tmp_path):
    history = build_experiment(load_scenario("regulation_pd", {"trials": 1})).run()
    history.save(tmp_path / "history.npz")
    loaded = TrialHistory.load(tmp_path / "history.npz")
    assert math.isnan(loaded.records[0].max_scaling)
    assert loaded.records[0].final_ee_error_m == history.records[0].final_ee_error_m
    row = table_row("pd", loaded)  # the series table reads the loaded history
    assert row["max_scaling"] is None
    assert "| — | " in markdown_table([row], "first_last")


class _SlowThenFailingRule:
    """A rule that takes 50 ms and adds 1 to the table, then fails with ``error``."""

    def __init__(self, error: Exception):
        self.calls, self.error = 0, error

    def update(self, table, data):
        self.calls += 1
        time.sleep(0.05)
        if self.calls == 2:
            raise self.error
        return table + 1.0


@pytest.mark.parametrize("error", [
    ArithmeticError("the final error's sensitivity is singular\nmore detail"),
    RuntimeError("the final error's sensitivity is singular\n(a Drake failure's text)")])
def test_a_failed_update_ends_the_run_keeping_its_trials_and_each_update_is_timed(error):
    experiment = build_experiment(load_scenario("regulation_pd", {"trials": 4,
                                                                  "t_final": 0.5}))
    history = experiment.runner.run(4, _SlowThenFailingRule(error))
    statuses = [record.status for record in history.records]
    assert statuses == ["ok", "learning failed: the final error's sensitivity is singular"]
    assert all(record.update_time_s >= 0.05 for record in history.records)
    np.testing.assert_array_equal(history.tables[1], np.ones_like(history.tables[0]))
    np.testing.assert_array_equal(history.last_good_table, history.tables[1])
    assert np.all(np.isfinite(history.data[1].position))  # the trial itself is kept


@pytest.mark.parametrize(("bounds", "reason", "logger"), [
    (DivergenceBounds(max_abs_velocity=0.5), "|v| exceeded 0.5", "state"),
    (DivergenceBounds(max_scaling=1.5), "r exceeded 1.5", "scaling")])
def test_the_monitor_stops_a_trial_where_the_logs_cross_its_bound(regulation_runs, bounds,
                                                                  reason, logger):
    experiment, _, _ = regulation_runs
    runner = TrialRunner(experiment.controlled, experiment.runner._initial_state, 4.0,
                         experiment.runner.grid, bounds=bounds)
    record, _ = runner.run_trial(np.zeros((3, runner.grid.size)))
    assert reason in record.status
    stopped = float(record.status.split("t = ")[1].split(" s")[0])
    # Independent: the raw log of every integrator step; only its last sample is beyond
    # the bound, and that sample is where the trial stopped.
    log = experiment.controlled.loggers[logger].FindLog(runner.simulator.get_context())
    if logger == "state":
        values, bound = np.abs(log.data()[3:]).max(axis=0), bounds.max_abs_velocity
    else:
        values, bound = log.data()[0], bounds.max_scaling
    assert np.all(values[:-1] <= bound) and values[-1] > bound
    assert 0.1 < stopped < 4.0
    assert log.sample_times()[-1] == pytest.approx(stopped, abs=1e-4)


def test_first_saturation_time_is_where_r_stops_rising(regulation_runs):
    experiment, history, _ = regulation_runs
    r_max = experiment.scenario.r_law.r_max_over_r0 * experiment.scenario.controller.resolved_r0()
    for record, data in zip(history.records, history.data, strict=True):
        k = int(np.searchsorted(data.times, record.scaling_saturation_time_s))
        assert data.times[k] == record.scaling_saturation_time_s
        assert np.all(np.diff(data.scaling[:k]) >= 0) and data.scaling[k - 1] < r_max
        np.testing.assert_allclose(data.scaling[k:], r_max, rtol=1e-12)


def test_tracking_rms_and_max_are_those_of_the_logged_error():
    experiment = build_experiment(load_scenario("tracking", {"trials": 1}))
    history = experiment.run()
    record, data = history.records[0], history.data[0]
    # Independent: the closed-form forward kinematics of the arm, not the plant's.
    geometry = SphericalArmGeometry()
    error = np.array([np.linalg.norm(geometry.forward(data.position[:, k])
                                     - geometry.forward(data.desired_position[:, k]))
                      for k in range(data.times.size)])
    assert record.rms_ee_error_m == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-9)
    assert record.max_ee_error_m == pytest.approx(error.max(), rel=1e-9)
    assert record.final_ee_error_m == pytest.approx(error[-1], rel=1e-9)


@pytest.mark.parametrize(("changes", "message"), [
    (dict(t_final=0.0), r"t_final must be > 0, got 0.0"),
    (dict(t_final=-4.0), r"t_final must be > 0, got -4.0"),
    (dict(t_final=np.inf), r"t_final must be > 0, got inf"),
    (dict(initial_state=np.zeros(5)), r"the initial state must be 6 finite numbers, got \[0"),
    (dict(initial_state=[np.nan, 0, 0, 0, 0, 0]), r"the initial state must be 6 finite numbers"),
    (dict(grid=np.linspace(0.1, 4.0, 40)), r"the grid must run from 0 to t_final"),
    (dict(grid=np.linspace(0.0, 3.0, 40)), r"the grid must run from 0 to t_final"),
])
def test_bad_runner_arguments_name_the_problem(regulation_runs, changes, message):
    experiment, _, _ = regulation_runs
    arguments = dict(initial_state=experiment.runner._initial_state, t_final=4.0,
                     grid=experiment.runner.grid) | changes
    with pytest.raises(ValueError, match=message):
        TrialRunner(experiment.controlled, **arguments)


def test_a_runner_with_its_defaults_runs_a_short_regulation_trial(regulation_runs):
    """Below one second, from the scenario's x(0) given as a list; no tracking metrics."""
    experiment, _, _ = regulation_runs
    runner = TrialRunner(experiment.controlled, experiment.runner._initial_state.tolist(), 0.5,
                         np.linspace(0.0, 0.5, 501))
    assert runner.tracking is False and runner.scaling_limit is None
    history = runner.run(1, experiment.rule)
    record, data = history.records[0], history.data[0]
    assert record.status == "ok" and record.trial == 1
    assert record.rms_ee_error_m is None and record.max_ee_error_m is None
    assert record.scaling_saturation_time_s is None  # no r limit without a scaling_limit
    assert data.times[-1] == 0.5 and data.position.shape == (3, 501)
    np.testing.assert_array_equal(data.position[:, 0], experiment.runner._initial_state[:3])
    assert runner.run_trial(history.last_good_table)[0].trial == 1  # the default number


def test_each_trial_counts_its_own_evaluations_and_wall_time():
    """A controller sampled every 10 ms solves once per sample in [0, t_f): 50 in a 0.5 s
    trial, every trial afresh; the wall time is that of the trial's own simulation."""
    experiment = build_experiment(load_scenario("regulation", {
        "trials": 2, "t_final": 0.5, "controller.sample_period": 0.01}))
    start = time.perf_counter()
    history = experiment.run()
    elapsed = time.perf_counter() - start
    assert [record.evaluations for record in history.records] == [50, 50]
    walls = [record.wall_time_s for record in history.records]
    assert all(wall > 0 for wall in walls) and sum(walls) < elapsed


def test_the_monitor_flags_values_beyond_its_bounds_and_not_at_them(regulation_runs):
    """The monitor called on a state set by hand: each bound is "exceeded" only strictly
    above it."""
    experiment, _, _ = regulation_runs
    controlled = experiment.controlled
    runner = TrialRunner(controlled, experiment.runner._initial_state, 0.5,
                         np.linspace(0.0, 0.5, 501))
    runner.run(1, experiment.rule)  # a valid Context to start from (r, filter, logs)
    root = runner.simulator.get_mutable_context()
    plant_context = controlled.plant.GetMyMutableContextFromRoot(root)
    velocity = np.array([0.3, -1.2, 0.4])
    controlled.plant.SetVelocities(plant_context, velocity)
    torque = np.max(np.abs(controlled.torque_sum.get_output_port().Eval(
        controlled.torque_sum.GetMyContextFromRoot(root))))
    r = controlled.controller.get_output_port_scaling().Eval(
        controlled.controller.GetMyContextFromRoot(root))[0]
    exact = DivergenceBounds(max_abs_velocity=1.2, max_abs_torque=torque, max_scaling=r)
    for name, value in dataclasses.asdict(exact).items():
        runner.bounds = exact
        assert runner._monitor(root).severity() == EventStatus.Severity.kSucceeded, name
        runner.bounds = dataclasses.replace(exact, **{name: value * (1 - 1e-9)})
        status = runner._monitor(root)
        assert status.severity() == EventStatus.Severity.kFailed, name
        assert "exceeded" in status.message(), name


def test_a_diverged_trial_leaves_the_grid_after_its_end_empty(regulation_runs):
    experiment, _, _ = regulation_runs
    runner = TrialRunner(experiment.controlled, experiment.runner._initial_state, 4.0,
                         experiment.runner.grid, bounds=DivergenceBounds(max_abs_torque=5.0))
    data = runner.run(1, experiment.rule).data[0]
    logged = np.all(np.isfinite(data.position), axis=0)
    assert logged[0] and not logged[-1]
    end = np.flatnonzero(logged)[-1]
    assert np.all(logged[:end + 1]) and np.all(np.isnan(data.position[:, end + 1:]))
    assert np.all(np.isnan(data.torque[:, end + 1:]))


def test_the_logged_lyapunov_and_r_rates_are_those_of_the_logged_trial(regulation_runs):
    """V [E18] from the logged errors, gains and the model's M; the logged r is the integral
    of its logged rate terms (trapezoids on the grid, up to where r first saturates)."""
    experiment, history, _ = regulation_runs
    data, record = history.data[0], history.records[0]
    model = experiment.controlled.controller_model
    e = data.position - data.desired_position
    e_dot = data.velocity - data.desired_velocity
    for k in (0, 500, 1500, 3000, 4000):
        mass = model.mass_matrix(data.position[:, k])
        V = 0.5 * (e_dot[:, k] @ mass @ e_dot[:, k] + e[:, k] @ data.position_gain[k] @ e[:, k])
        assert data.lyapunov[k] == pytest.approx(V, rel=1e-2 if k else 1e-9), k
    end = (int(np.searchsorted(data.times, record.scaling_saturation_time_s)) - 1
           if record.scaling_saturation_time_s is not None else data.times.size - 1)
    rates = data.scaling_rates.sum(axis=0)[:end + 1]
    rise = float(np.sum(0.5 * (rates[1:] + rates[:-1])) * (data.times[1] - data.times[0]))
    assert end > 100 and data.scaling[end] - data.scaling[0] > 0.05
    assert rise == pytest.approx(data.scaling[end] - data.scaling[0], rel=1e-2)


def test_effort_limits_saturate_the_plant_bound_the_table_and_are_recorded(tmp_path):
    """The 3-DoF arm with 5 N m actuators: the commanded torque goes past the limit (that is
    saturation, recorded per joint, and no divergence even with the torque bound at 6 N m);
    Drake applies at most the limit; the learned table stays within it."""
    from drake_sdre.model.model_files import model_path

    urdf = tmp_path / "weak_arm.urdf"
    urdf.write_text(model_path("spherical_3dof.urdf").read_text().replace(
        'effort="1000"', 'effort="5"'))
    experiment = build_experiment(load_scenario("regulation", {
        "model.file": str(urdf), "trials": 2, "t_final": 1.0,
        "divergence.max_abs_torque": 6.0, "learning.beta_R": 0.9, "learning.alpha_L": 0.9}))
    history = experiment.run()
    assert [record.status for record in history.records] == ["ok", "ok"]
    first = history.records[0]
    assert max(first.max_abs_torque) > 6.0  # commanded beyond the limit and the bound
    data = history.data[0]
    at_limit = np.abs(data.torque) >= 5.0
    expected = np.sum(np.diff(data.times) * at_limit[:, :-1], axis=1)
    np.testing.assert_allclose(first.effort_limit_time_s, expected)
    assert max(first.effort_limit_time_s) > 0.05
    assert np.abs(history.last_good_table).max() <= 5.0
    plant = experiment.controlled.plant
    context = plant.GetMyContextFromRoot(experiment.runner.simulator.get_context())
    assert np.abs(plant.get_net_actuation_output_port().Eval(context)).max() <= 5.0


def test_the_stored_figures_are_the_logged_trials_in_metres(regulation_runs, tmp_path):
    """summary.json's numbers against what the stored history logged, recomputed with the
    arm's closed-form kinematics (independent of Drake's): metres, radians, N m."""
    experiment, history, _ = regulation_runs
    folder = write_results(tmp_path / "out", experiment.scenario, history)
    trials = json.loads((folder / "summary.json").read_text())["trials"]
    stored = TrialHistory.load(folder / "history.npz")
    geometry = SphericalArmGeometry()
    for trial, data in zip(trials, stored.data, strict=True):
        end = data.position[:, -1]
        target = data.desired_position[:, -1]
        distance = np.linalg.norm(geometry.forward(end) - geometry.forward(target))
        assert trial["final_ee_error_m"] == pytest.approx(distance, rel=1e-9)
        assert 1e-4 < trial["final_ee_error_m"] < 0.1  # metres: the trials end mm away
        assert trial["final_joint_error"] == pytest.approx(np.linalg.norm(end - target),
                                                           rel=1e-12)
        assert trial["final_velocity_error"] == pytest.approx(
            np.linalg.norm(data.velocity[:, -1] - data.desired_velocity[:, -1]), rel=1e-12)
        assert trial["max_abs_torque"] == pytest.approx(np.max(np.abs(data.torque), axis=1),
                                                        rel=1e-12)
        assert trial["max_scaling"] == pytest.approx(np.nanmax(data.scaling), rel=1e-12)


def test_every_trial_starts_at_r0_with_the_filter_at_g(regulation_runs):
    """r(0) = r0 and z(0) = G(x(0)) in every trial, not where the trial before ended: the
    logged r at t = 0 is r0, and the first term of r' [E16], which the filtered G'
    = (G - z) / tau_d drives, is exactly 0 there."""
    experiment, history, _ = regulation_runs
    r0 = experiment.scenario.controller.resolved_r0()
    for data in history.data:
        assert data.times[0] == 0.0
        assert data.scaling[0] == r0
        assert data.scaling_rates[0, 0] == 0.0
    assert history.data[0].scaling[-1] != r0  # r moved during the trial: the reset matters
    assert np.abs(history.data[0].scaling_rates[0, 1:]).max() > 0


def test_a_record_counts_values_at_a_limit_as_at_it(regulation_runs):
    """The record's limit figures on the edge itself, from the trial's data with the torque
    and the position moved to their limits: a torque at its effort limit is at the limit,
    a position at its joint limit is inside, one past it is outside."""
    experiment, history, _ = regulation_runs
    runner, model = experiment.runner, experiment.controlled.plant_model
    data = history.data[0]
    limits, (lower, upper) = model.effort_limits(), model.position_limits()
    at_limit = dataclasses.replace(data, torque=np.tile(limits[:, None], data.times.size))
    record = runner._record(1, "ok", at_limit, 1.0, None)
    np.testing.assert_allclose(record.effort_limit_time_s, data.times[-1] - data.times[0])
    edges = data.position.copy()
    edges[0, 3], edges[0, 5] = lower[0], upper[0]
    assert runner._record(1, "ok", dataclasses.replace(data, position=edges), 1.0,
                          None).outside_joint_limits == []
    edges[0, 5] = np.nextafter(upper[0], np.inf)
    assert runner._record(1, "ok", dataclasses.replace(data, position=edges), 1.0,
                          None).outside_joint_limits == [model.joint_names()[0]]
    before = np.nextafter(lower[0], -np.inf)
    edges[0, 5] = upper[0]
    edges[0, 7] = before
    assert runner._record(1, "ok", dataclasses.replace(data, position=edges), 1.0,
                          None).outside_joint_limits == [model.joint_names()[0]]


@pytest.mark.parametrize("state, torque, scaling, reason", [
    ([0.0, 0.0, 1.0, -2.0], [3.0, -3.0], 2.0, None),  # every bound met, inclusive
    ([np.nan, 0.0, 0.0, 0.0], [0.0, 0.0], None, "non-finite state or torque"),
    ([0.0, 0.0, 0.0, 0.0], [np.inf, 0.0], None, "non-finite state or torque"),
    ([5.0, 0.0, 0.0, 2.5], [0.0, 0.0], None, "|v| exceeded 2"),  # q is not bounded
    ([0.0, 0.0, 0.0, 0.0], [0.0, 3.5], None, "|u| exceeded 3"),
    ([0.0, 0.0, 0.0, 0.0], [50.0, 0.0], None, None),  # clipped at its effort limit, 3
    ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0], np.nan, "r exceeded 2"),
])
def test_the_divergence_bounds_name_the_first_exceeded(state, torque, scaling, reason):
    bounds = DivergenceBounds(max_abs_velocity=2.0, max_abs_torque=3.0, max_scaling=2.0)
    limits = np.array([3.0, 10.0])
    assert bounds.exceeded(np.array(state), np.array(torque), limits, scaling) == reason
