"""The model-based learning rules (docs/method.md §15): the lifted model's parts against
independent computations, the rules' first update on a linear plant against the closed-form
optimum, and the arm's fall in a few trials."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.learning.lifted_model import (
    LiftedTrial,
    end_refinement,
    hold_transition,
    linear_transition,
    newton_step,
    node_interpolation,
    norm_optimal_step,
)
from drake_sdre.learning.rules import NewtonRule, NormOptimalRule

# Two horizontal sliders, one on the other, with viscous damping: M constant, no gravity
# along the joints, so under PD with gravity compensation the closed loop is linear and
# time-invariant, z' = A z + B u with A = [[0, I], [-M^-1 Kp, -M^-1 (Kd + D)]], B = [0; M^-1].
SLIDERS = """<?xml version="1.0"?>
<robot name="sliders">
  <link name="carriage"><inertial><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="slide"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="x" type="prismatic"><parent link="world"/><child link="carriage"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="50" velocity="10"/>
    <dynamics damping="0.8"/></joint>
  <joint name="y" type="prismatic"><parent link="carriage"/><child link="slide"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" velocity="10"/>
    <dynamics damping="0.3"/></joint>
  <transmission type="SimpleTransmission" name="tx"><actuator name="mx"/><joint name="x"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>
  <transmission type="SimpleTransmission" name="ty"><actuator name="my"/><joint name="y"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>
</robot>
"""
MASS = np.array([[2.5, 0.0], [0.0, 0.5]])
DAMPING = np.diag([0.8, 0.3])
KP, KD = np.diag([40.0, 25.0]), np.diag([6.0, 3.0])


def _closed_loop() -> tuple[np.ndarray, np.ndarray]:
    inverse = np.linalg.inv(MASS)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-inverse @ KP, -inverse @ (KD + DAMPING)]])
    return A, np.vstack([np.zeros((2, 2)), inverse])


def _ode_response(A, B, times, inputs):
    """z(t) at ``times`` for z' = A z + B u(t), u linear between ``times`` (scipy's
    integrator at tight tolerance: independent of the matrix exponentials)."""
    def rate(t, z):
        return A @ z + B @ np.array([np.interp(t, times, row) for row in inputs])
    solution = scipy.integrate.solve_ivp(rate, (times[0], times[-1]), np.zeros(A.shape[0]),
                                         t_eval=times, method="DOP853", rtol=1e-13,
                                         atol=1e-16,
                                         max_step=np.diff(times).min() / 4)
    return solution.y


def test_one_interval_is_solved_exactly_for_a_linear_and_a_held_input():
    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    start, end, step = rng.normal(size=2), rng.normal(size=2), 0.3
    state = rng.normal(size=4)
    for last, (phi, gamma0, gamma1) in ((end, linear_transition(A, B, step)),
                                        (start, hold_transition(A, B, step))):
        exact = scipy.integrate.solve_ivp(
            lambda t, z, last=last: A @ z + B @ (start + (last - start) * t / step),
            (0, step), state, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
        assert np.allclose(phi @ state + gamma0 @ start + gamma1 @ last, exact,
                           rtol=1e-9, atol=1e-11)


def test_the_lifted_map_of_a_time_invariant_loop_equals_its_response():
    """G dc for a random node input equals the integrated response at every node."""
    A, B = _closed_loop()
    times = np.linspace(0.0, 1.0, 21)
    inputs = np.random.default_rng(5).normal(size=(2, times.size))
    expected = _ode_response(A, B, times, inputs)
    # the same nodes, once as the only points and once with points between them
    finer = np.union1d(times, [0.01, 0.33, 0.97, 0.985])
    for points in (times, finer):
        trial = LiftedTrial(points, np.repeat(A[None], points.size, axis=0),
                            np.repeat(B[None], points.size, axis=0), np.eye(4), hold=False,
                            nodes=np.searchsorted(points, times))
        lifted = trial.lifted() @ inputs.T.ravel()
        assert np.allclose(lifted.reshape(times.size, 4).T, expected, rtol=1e-8, atol=1e-10)


def test_the_interpolation_spreads_node_values_onto_the_grid():
    grid = np.linspace(0.0, 1.0, 11)
    nodes = np.array([0, 4, 10])
    linear = node_interpolation(grid, nodes, hold=False)
    assert np.allclose(linear @ np.array([1.0, 3.0, 0.0]), np.interp(grid, grid[nodes],
                                                                    [1.0, 3.0, 0.0]))
    held = node_interpolation(grid, nodes, hold=True)
    assert np.array_equal(held @ np.array([1.0, 3.0, 0.0]), [1.0] * 4 + [3.0] * 6 + [0.0])


def test_the_end_refinement_spaces_its_points_a_tenth_of_the_time_to_go():
    points = end_refinement(4.0, 0.001, 0.04)
    to_go = 4.0 - points
    assert np.all(np.diff(points) > 0) and to_go[0] == pytest.approx(0.4)
    graded = to_go[to_go >= 0.001]
    np.testing.assert_allclose(-np.diff(graded) / graded[:-1], 0.1)
    assert graded[-1] < 0.001 / 0.9  # down to one grid step
    np.testing.assert_allclose(to_go[to_go < 0.001], 0.001 * 0.5 ** np.arange(1, 7))
    # a trial shorter than node_step / 0.1: graded from t = 0 on, t = 0 itself left out
    short = end_refinement(0.3, 0.01, 0.04)
    assert short[0] == pytest.approx(0.3 - 0.27) and short[-1] < 0.3


def test_the_norm_optimal_step_is_the_least_squares_optimum():
    """Against the stacked least-squares problem [sqrt(Q) G; sqrt(R)] dc ~ [-sqrt(Q) e; 0]."""
    rng = np.random.default_rng(7)
    lifted, error = rng.normal(size=(12, 8)), rng.normal(size=12)
    error_weight, input_weight = rng.uniform(0, 2, size=12), rng.uniform(0.1, 1, size=8)
    stacked = np.vstack([np.sqrt(error_weight)[:, None] * lifted, np.diag(np.sqrt(input_weight))])
    target = np.concatenate([-np.sqrt(error_weight) * error, np.zeros(8)])
    expected = np.linalg.lstsq(stacked, target, rcond=None)[0]
    assert np.allclose(norm_optimal_step(lifted, error, error_weight, input_weight), expected,
                       rtol=1e-10, atol=1e-12)


def test_a_singular_sensitivity_is_refused_by_name():
    with pytest.raises(ValueError, match="sensitivity to the table is singular"):
        newton_step(np.zeros((2, 2)), np.ones(2), 0.8)


def _sliders(tmp_path, **settings):
    path = tmp_path / "sliders.urdf"
    path.write_text(SLIDERS)
    return load_scenario("regulation", {
        "model.file": str(path), "model.literal_inertias": False, "motion.start": [],
        "motion.target": [], "motion.initial_position": [0.0, 0.0],
        "motion.target_position": [0.05, -0.03], "controller.kind": "pd",
        "controller.Kp": np.diag(KP).tolist(), "controller.Kd": np.diag(KD).tolist(),
        "t_final": 1.0, "grid_step": 0.01, "learning.lifted_node_step": 0.05,
        "simulator.accuracy": 1e-8, "learning.norm_input_weight": 1e-3, **settings})


def _closed_form_lifted(rule_nodes, grid) -> np.ndarray:
    """G at the nodes from the analytic A and B, each interval by the ODE solver."""
    A, B = _closed_loop()
    times = grid[rule_nodes]
    columns = []
    for j in range(times.size):
        for i in range(2):
            unit = np.zeros((2, times.size))
            unit[i, j] = 1.0
            columns.append(_ode_response(A, B, times, unit).T.ravel())
    return np.array(columns).T


def _first_trial(tmp_path, rule: str, kind: type):
    """The sliders with ``rule``: (scenario, experiment, its rule, a zero table, trial 1's
    data)."""
    scenario = _sliders(tmp_path, **{"learning.rule": rule})
    experiment = build_experiment(scenario)
    assert isinstance(experiment.rule, kind)
    table = np.zeros((2, experiment.runner.grid.size))
    _, data = experiment.runner.run_trial(table, 1)
    return scenario, experiment, experiment.rule, table, data


def test_norm_optimal_first_update_equals_the_closed_form_optimum_on_a_linear_plant(tmp_path):
    scenario, experiment, rule, table, data = _first_trial(tmp_path, "norm_optimal",
                                                           NormOptimalRule)
    runner = experiment.runner
    nodes = experiment.model_loop.nodes(scenario.learning.lifted_node_step)
    lifted = _closed_form_lifted(nodes, runner.grid)[-4:]
    error = np.concatenate([data.sensed_position_error[:, -1],
                            data.sensed_velocity_error[:, -1]])
    steps = np.diff(runner.grid[nodes])
    node_weights = 0.5 * (np.append(steps, 0) + np.insert(steps, 0, 0))
    learning = scenario.learning
    expected = norm_optimal_step(
        lifted, error, np.repeat([learning.norm_position_weight,
                                  learning.norm_velocity_weight], 2),
        learning.norm_input_weight * np.repeat(node_weights, 2)).reshape(-1, 2).T
    change = rule.update(table, data) - table
    assert np.allclose(change[:, nodes], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_newton_first_update_equals_the_closed_form_step_on_a_linear_plant(tmp_path):
    """S = C_q A^-1 (e^{A t_f} - I) B: the final position's response to a constant input."""
    scenario, _, rule, table, data = _first_trial(tmp_path, "newton", NewtonRule)
    A, B = _closed_loop()
    sensitivity = (np.linalg.solve(A, scipy.linalg.expm(A * scenario.t_final) - np.eye(4))
                   @ B)[:2]
    expected = -scenario.learning.newton_step * np.linalg.solve(
        sensitivity, data.sensed_position_error[:, -1])
    change = rule.update(table, data) - table
    assert np.allclose(change, expected[:, None], rtol=1e-9)


@pytest.mark.parametrize("rule", ["norm_optimal", "newton"])
def test_on_the_linear_plant_the_final_error_falls_every_trial(tmp_path, rule):
    experiment = build_experiment(_sliders(tmp_path, **{"learning.rule": rule}))
    history = experiment.runner.run(4, experiment.rule)
    errors = [np.abs(data.sensed_position_error[:, -1]).max() for data in history.data]
    assert all(record.status == "ok" for record in history.records)
    assert np.all(np.diff(errors) < 0), errors


def test_the_lifted_model_predicts_the_nonlinear_arms_response_to_a_table_change():
    """Regulation of the 3-DoF arm: G dc against two full simulations (integrator accuracy
    1e-6, so that their difference is the response and not the integrator's error), the
    trial with the table and with the table changed by a small smooth dc: the change of the
    final position predicted within 0.1 % (0.044 % here), of the final velocity within 3 %
    (1.6 %; 19 % without the points graded towards t_f, docs/method.md §15)."""
    experiment = build_experiment(load_scenario("regulation", {
        "learning.rule": "norm_optimal", "simulator.accuracy": 1e-6}))
    runner, loop = experiment.runner, experiment.model_loop
    node_step = experiment.scenario.learning.lifted_node_step
    nodes = loop.nodes(node_step)
    times = runner.grid[nodes]
    change = np.vstack([scale * np.exp(-((times - 3.5) / 0.3) ** 2)
                        for scale in (0.02, -0.015, 0.01)])
    table = np.zeros((3, runner.grid.size))
    lifted = loop.linearize(table, nodes, node_step=node_step).lifted()[-6:]
    predicted = lifted @ change.T.ravel()
    _, before = runner.run_trial(table, 1)
    _, after = runner.run_trial(table + change @ node_interpolation(runner.grid, nodes,
                                                                    False).T, 1)
    actual = np.concatenate([after.position[:, -1] - before.position[:, -1],
                             after.velocity[:, -1] - before.velocity[:, -1]])
    miss = np.abs(predicted - actual)
    assert miss[:3].max() <= 1e-3 * np.abs(actual[:3]).max(), (predicted, actual)
    assert miss[3:].max() <= 0.03 * np.abs(actual[3:]).max(), (predicted, actual)


def test_newton_refuses_a_tracking_scenario():
    with pytest.raises(ScenarioError, match="learning 'newton' is for regulation"):
        build_experiment(load_scenario("tracking", {"learning.rule": "newton"}))


@pytest.mark.parametrize("key, value, words", [
    ("learning.norm_input_weight", 0.0, "norm_input_weight must be finite and > 0"),
    ("learning.norm_position_weight", -1.0, "norm_position_weight must be finite and >= 0"),
    ("learning.lifted_node_step", 0.0, "lifted_node_step must be > 0"),
])
def test_bad_norm_optimal_settings_are_refused_by_name(key, value, words):
    with pytest.raises(ScenarioError, match=words):
        build_experiment(load_scenario("regulation", {"learning.rule": "norm_optimal",
                                                      key: value}))


@pytest.mark.parametrize("scenario, bar", [("regulation", 1e-5), ("payload_mismatch", 1e-5)])
def test_norm_optimal_regulation_ends_below_a_hundredth_of_a_millimetre_in_five_trials(
        scenario, bar):
    """The issue's bar: 5 trials, below 0.01 mm, falling every trial (the source's rule
    needs about 17 for that on regulation)."""
    experiment = build_experiment(load_scenario(scenario, {"learning.rule": "norm_optimal"}))
    history = experiment.runner.run(5, experiment.rule)
    errors = [record.final_ee_error_m for record in history.records]
    assert all(record.status == "ok" for record in history.records)
    assert np.all(np.diff(errors) < 0), errors
    assert errors[-1] < bar, errors


def test_norm_optimal_tracking_beats_the_source_rules_tenth_trial_in_five():
    """The 5th trial's largest end-effector error over the trial below 0.0245 mm, what
    [E33] reaches after 10 trials (docs/method.md §13)."""
    experiment = build_experiment(load_scenario("tracking", {"learning.rule": "norm_optimal"}))
    history = experiment.runner.run(5, experiment.rule)
    assert all(record.status == "ok" for record in history.records)
    maxima = [record.max_ee_error_m for record in history.records]
    assert maxima[-1] < 0.0245e-3, maxima


@pytest.mark.parametrize("rule", ["norm_optimal", "newton"])
def test_the_model_based_rules_bring_the_vp_bench_below_one_encoder_count(rule):
    """The bench (rotor and servo, friction, a 10000-count encoder, drawn sample instants)
    against a model loop that has none of them and runs on the nominal clock: no trial
    ends above the first, and the 4th ends below one count (2 pi / 10000 rad)."""
    experiment = build_experiment(load_scenario("vp_experiment", {"learning.rule": rule}))
    history = experiment.runner.run(4, experiment.rule)
    assert all(record.status == "ok" for record in history.records)
    errors = [record.final_joint_error for record in history.records]
    assert max(errors[1:]) < errors[0] and errors[-1] < 2 * np.pi / 10000, errors


def test_the_model_loops_lifted_trial_depends_on_its_table_alone():
    """The same table linearised fresh, and again after another table's call (whose
    integrator would leave its step size behind), gives the same matrices: what a run
    resumed in a new process learns equals what the run never stopped learns."""
    scenario = load_scenario("regulation", {"controller.sample_period": 0.002,
                                            "t_final": 0.2, "learning.rule": "norm_optimal"})
    loop, step = build_experiment(scenario).model_loop, scenario.learning.lifted_node_step
    nodes = loop.nodes(step)
    table = np.zeros((3, loop.linearizer.table_times.size))
    fresh = loop.linearize(table, nodes, node_step=step).lifted()
    loop.linearize(table + 20.0, nodes, node_step=step)
    np.testing.assert_array_equal(loop.linearize(table, nodes, node_step=step).lifted(),
                                  fresh)
