"""The source's other scenarios: tracking, model mismatch, the sampled VP pendulum, PD-type ILC."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_sdre.apps.study import run_named
from drake_sdre.control.scaling_law import RiccatiWeight
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment, check_scenario
from drake_sdre.experiments.scenario_loading import load_scenario, scenario_names
from drake_sdre.experiments.series import folder_name, load_series
from drake_sdre.experiments.settings import ControllerKind, resolve_setting
from drake_sdre.experiments.trajectory import cartesian_line, quintic_time_scaling

A, B = np.array([0.7, 0.3, 0.7]), np.array([-0.651, 0.57, 0.7])


@pytest.fixture(scope="module")
def line(literal_arm):
    times = np.linspace(0.0, 3.0, 3001)
    return cartesian_line(literal_arm, A, B, 3.0, times)


def test_line_trajectory_lies_on_the_line(line, literal_arm):
    s, _, _ = quintic_time_scaling(line.times, 3.0)
    for k in range(0, line.times.size, 50):
        expected = A + s[k] * (B - A)
        np.testing.assert_allclose(literal_arm.end_effector_position(line.position[:, k]),
                                   expected, atol=1e-6)


def test_line_velocity_and_acceleration_match_finite_differences(line):
    dt = line.times[1] - line.times[0]
    velocity_fd = (line.position[:, 2:] - line.position[:, :-2]) / (2 * dt)
    acceleration_fd = (line.velocity[:, 2:] - line.velocity[:, :-2]) / (2 * dt)
    scale_v, scale_a = np.abs(line.velocity).max(), np.abs(line.acceleration).max()
    assert np.abs(velocity_fd - line.velocity[:, 1:-1]).max() <= 1e-4 * scale_v
    assert np.abs(acceleration_fd - line.acceleration[:, 1:-1]).max() <= 1e-3 * scale_a


def test_line_starts_and_ends_at_rest(line):
    for k in (0, -1):
        np.testing.assert_allclose(line.velocity[:, k], 0.0, atol=1e-12)
        np.testing.assert_allclose(line.acceleration[:, k], 0.0, atol=1e-12)


def test_spline_reproduces_the_grid(line):
    spline = line.state_trajectory()
    for k in (0, 777, 1500, 3000):
        np.testing.assert_allclose(spline.value(line.times[k]).ravel(),
                                   np.concatenate([line.position[:, k], line.velocity[:, k]]),
                                   atol=1e-12)


def test_desired_torque_is_the_inverse_dynamics_of_the_model(line, literal_arm):
    torque = line.desired_torque(literal_arm)
    for k in (400, 1500):
        q, v, a = line.position[:, k], line.velocity[:, k], line.acceleration[:, k]
        plant, context = literal_arm.plant, literal_arm.context
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        # Drake's inverse dynamics without applied forces is M a + C v (no gravity, no
        # joint damping), so S_d = that + D_f v.
        inverse = plant.CalcInverseDynamics(context, a, MultibodyForces(plant))
        np.testing.assert_allclose(torque[:, k], inverse + 0.025 * v, rtol=1e-9, atol=1e-9)


def test_tracking_error_falls_over_trials():
    history = build_experiment(load_scenario("tracking", {"trials": 3})).run()
    assert [r.status for r in history.records] == ["ok"] * 3
    rms = [r.rms_ee_error_m for r in history.records]
    assert rms[2] < rms[1] < rms[0]
    assert all(r.max_ee_error_m >= r.rms_ee_error_m for r in history.records)


def test_payload_mismatch_uses_two_models_differing_by_the_payload(rng):
    experiment = build_experiment(load_scenario("payload_mismatch", {"trials": 1}))
    controller_model = experiment.controlled.controller_model
    plant_model = experiment.controlled.plant_model
    plant, context = plant_model.plant, plant_model.context
    for _ in range(3):
        q = rng.uniform(-2, 2, 3)
        plant.SetPositions(context, q)
        jacobian = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, plant_model.end_effector_frame, np.zeros(3),
            plant.world_frame(), plant.world_frame())
        np.testing.assert_allclose(plant_model.mass_matrix(q) - controller_model.mass_matrix(q),
                                   0.1 * jacobian.T @ jacobian, atol=1e-12)
    # ... and the simulated plant in the diagram carries the plant's payload.
    root = experiment.runner.simulator.get_mutable_context()
    experiment.controlled.apply_plant_settings(root)
    sim_context = experiment.controlled.plant.GetMyContextFromRoot(root)
    assert experiment.controlled.plant.GetBodyByName("payload").get_mass(sim_context) == 0.1


def test_friction_mismatch_sets_both_dampings():
    experiment = build_experiment(load_scenario("friction_mismatch", {"trials": 1}))
    np.testing.assert_array_equal(experiment.controlled.controller_model.damping(),
                                  0.025 * np.eye(3))
    root = experiment.runner.simulator.get_mutable_context()
    experiment.controlled.apply_plant_settings(root)
    plant = experiment.controlled.plant
    context = plant.GetMyContextFromRoot(root)
    dampings = [plant.GetJointByName(name).GetDampingVector(context)[0]
                for name in ("joint1", "joint2", "joint3")]
    assert dampings == [0.25, 0.25, 0.25]


def test_the_inverted_pendulum_is_held_upright_from_the_first_trial():
    """Unstable at theta = 0 (M theta'' = -g(theta) > 0 at 0.01 rad: it falls away); under
    the sampled SDDRE with learning every trial ends upright at rest and never swings
    beyond its start."""
    experiment = build_experiment(load_scenario("vp_pendulum_inverted", {"trials": 3}))
    model = experiment.controlled.controller_model
    assert model.gravity([0.01])[0] < 0
    history = experiment.run()
    for record, data in zip(history.records, history.data, strict=True):
        assert record.status == "ok"
        assert abs(data.position[0, -1]) < 1e-9 and abs(data.velocity[0, -1]) < 1e-9
        assert np.abs(data.position[0]).max() <= 0.6519 + 1e-9


def run_pendulum(sample_period: float, max_step: float = 0.1):
    scenario = load_scenario("vp_pendulum", {"trials": 1, "sample_period": sample_period})
    experiment = build_experiment(scenario)
    experiment.runner.simulator_config.max_step_size = max_step
    record, data = experiment.runner.run_trial(np.zeros((1, experiment.runner.grid.size)))
    log = experiment.controlled.loggers["feedback"].FindLog(
        experiment.runner.simulator.get_context())
    return record, data, log.sample_times(), log.data()[0]


def test_sampled_controller_holds_its_output_between_samples():
    period = 27 / 1024
    record, _, times, control = run_pendulum(period, max_step=1 / 1024)
    assert record.status == "ok"
    assert record.evaluations == 250  # 249 periodic samples in (0, t_f] + the one at t = 0
    samples = np.floor(times / period + 1e-9).astype(int)
    checked = 0
    for k in np.unique(samples)[:-1]:
        inside = (samples == k) & (times > k * period + 1e-12)
        values = control[inside]
        if values.size > 1:
            assert np.all(values == values[0]), k
            checked += 1
    assert checked > 100
    assert np.unique(control).size > 100  # it does change at the samples


def test_sampled_controller_approaches_the_continuous_one():
    _, continuous, _, _ = run_pendulum(0.0)
    deviations = []
    for period in (1 / 16, 1 / 64, 1 / 256):
        _, sampled, _, _ = run_pendulum(period)
        deviations.append(np.abs(sampled.position - continuous.position).max())
    assert deviations[0] > deviations[1] > deviations[2]
    assert deviations[2] < 0.2 * deviations[0]


def test_the_directional_g_rate_reaches_the_filter_result_in_fewer_evaluations():
    """Under the nominal weight both estimate G' along the motion at fixed r: the filtered
    one lags by tau_d, the directional one does not. One regulation trial each: final
    errors within 0.5 %, the directional one with at most 60 % of the Riccati solves."""
    records = {}
    for factor_rate in ("filter", "directional"):
        experiment = build_experiment(load_scenario("regulation", {
            "trials": 1, "riccati_weight": "nominal", "factor_rate": factor_rate}))
        assert experiment.controlled.controller.factor_rate == factor_rate
        table = np.zeros((experiment.runner.size, experiment.runner.grid.size))
        records[factor_rate] = experiment.runner.run_trial(table)[0]
    filtered, directional = records["filter"], records["directional"]
    assert directional.status == "ok"
    assert directional.final_ee_error_m == pytest.approx(filtered.final_ee_error_m, rel=5e-3)
    assert directional.evaluations <= 0.6 * filtered.evaluations


def test_a_discrete_plant_samples_the_controller_and_agrees_with_the_continuous_one():
    """A 1 ms discrete plant, the controller sampled at 1 ms: one regulation trial ends
    within 1 % of the continuous plant's final error."""
    records = {}
    for step in (0.0, 1e-3):
        experiment = build_experiment(load_scenario("regulation", {
            "trials": 1, "plant_time_step": step}))
        assert experiment.controlled.plant.time_step() == step
        assert experiment.controlled.controller.sample_period == step
        table = np.zeros((experiment.runner.size, experiment.runner.grid.size))
        records[step] = experiment.runner.run_trial(table)[0]
    assert records[1e-3].status == "ok" and records[1e-3].evaluations == 4000
    assert records[1e-3].final_ee_error_m == pytest.approx(records[0.0].final_ee_error_m,
                                                           rel=1e-2)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"learning": "pd_type"}, "ilc_gain_P must be 3x3"),
    ({"learning": "pd_type", "ilc_gain_P": [1, 1, 1], "ilc_gain_D": [1, 1, 1],
      "q_filter_cutoff": 600.0}, "cutoff_hz must lie in"),
    ({"learning": "tracking"}, "needs a trajectory"),
    ({"sample_period": -0.1}, "sample_period must be >= 0"),
    ({"trajectory_duration": 9.0}, "trajectory_duration must not exceed t_final"),
    ({"plant_damping": -1.0}, "damping must be finite and >= 0"),
    ({"factor_rate": "directional", "sample_period": 0.01},
     "factor_rate 'directional' is for the continuous controller"),
    ({"plant_time_step": -1e-3}, "model.plant_time_step must be >= 0"),
    ({"literal_inertias": False, "pendulum_com_distance": 0.2},
     "model.pendulum_com_distance needs a body named 'pendulum'"),
])
def test_bad_scenario_settings(overrides, message):
    with pytest.raises(ScenarioError, match=message):
        build_experiment(load_scenario("regulation", {"trials": 1, **overrides}))


@pytest.mark.parametrize("name", scenario_names())
def test_every_shipped_scenario_loads_and_checks(name):
    """Each scenario file, and each variant of each series, with the model loaded and every
    setting that needs it checked (check_scenario builds no diagram)."""
    series = load_series(name)
    if series is None:
        scenarios = [load_scenario(name)]
    else:
        scenarios = [load_scenario(variant.base, variant.overrides) for variant in series[1]]
        assert len(scenarios) >= 2
    for scenario in scenarios:
        check_scenario(scenario)
        assert isinstance(scenario.controller.riccati_weight, RiccatiWeight)
        assert isinstance(scenario.controller.kind, ControllerKind)


def test_a_multi_variant_series_runs_every_variant(tmp_path):
    out = tmp_path / "r_law_study"
    # Short trials, and r capped low so that the diverging variants stop at once.
    table = run_named("r_law_study", {"trials": 1, "t_final": 0.2, "max_scaling": 10.0}, out,
                      quiet=True)
    _, variants = load_series("r_law_study")
    rows = json.loads((out / "series.json").read_text())["rows"]
    assert [row["label"] for row in rows] == [variant.label for variant in variants]
    assert len(table.splitlines()) == 2 + len(variants)
    for row, variant in zip(rows, variants, strict=True):
        summary = json.loads((out / folder_name(variant.label) / "summary.json").read_text())
        for key, value in variant.overrides.items():
            stored = summary["config"]
            for part in resolve_setting(key).split("."):
                stored = stored[part]
            assert stored == value, (variant.label, key)
        assert summary["config"]["t_final"] == 0.2 and row["trials_run"] == 1


def test_the_arm_on_a_table_in_a_discrete_world_moves_as_the_arm_alone():
    """regulation_on_table: the world (arm, table, free box) on a 1 ms discrete plant,
    the controller's model the arm alone; against the arm alone on the same plant step."""
    world = build_experiment(load_scenario("regulation_on_table", {"trials": 2}))
    alone = build_experiment(load_scenario("regulation", {"trials": 1,
                                                          "plant_time_step": 1e-3}))
    history = world.run()
    reference = alone.run().records[0]
    assert [record.status for record in history.records] == ["ok", "ok"]
    assert history.records[0].final_ee_error_m == pytest.approx(reference.final_ee_error_m,
                                                                rel=1e-6)
    plant = world.controlled.plant
    context = plant.GetMyContextFromRoot(world.runner.simulator.get_context())
    box = plant.GetBodyByName("box")
    height = plant.EvalBodyPoseInWorld(context, box).translation()[2]
    assert height == pytest.approx(0.05, abs=2e-3)  # it rests on the table top at z = 0
    assert world.controlled.plant.num_velocities() == 9
