"""The loop linearised along the measured trial with frozen gains
(drake_sdre.learning.trial_linearization, docs/method.md §15 e): its Jacobians against central
differences of the forward dynamics, and its lifted prediction against two simulated
trials."""

from __future__ import annotations

import numpy as np
import pytest
from example_arms import arm_settings, example_arm_source

from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.learning.lifted_model import node_interpolation
from drake_sdre.learning.trial_linearization import FrozenGainLinearizer, frozen_gain_jacobians
from drake_sdre.model.dynamics import ManipulatorModel


def test_the_jacobians_are_those_of_the_forward_dynamics_with_frozen_gains():
    """x' = [v; M^-1 (u - c - g - D v)], u = -K_SP (q - q_d) - K_SD (v - v_d) + g(q) + H:
    A by central differences of that vector field in x, B = dx'/dH; the torque the
    Jacobians are given is u at x."""
    model = ManipulatorModel.from_file(example_arm_source("z1"))  # damped joints
    rng = np.random.default_rng(4)
    size = model.num_coordinates
    q, v = rng.uniform(-0.5, 0.5, size), rng.uniform(-1, 1, size)
    q_d, v_d, H = q + rng.normal(0, 0.1, size), rng.normal(0, 0.5, size), rng.normal(0, 1, size)
    basis = rng.normal(size=(size, size))
    K_SP, K_SD = basis @ basis.T + np.eye(size), 0.3 * (basis.T @ basis) + np.eye(size)

    def field(x, table):
        position, velocity = x[:size], x[size:]
        torque = (-K_SP @ (position - q_d) - K_SD @ (velocity - v_d)
                  + model.gravity(position) + table)
        acceleration = np.linalg.solve(
            model.mass_matrix(position),
            torque - model.bias(position, velocity) - model.gravity(position)
            - model.damping() @ velocity)
        return np.concatenate([velocity, acceleration])

    x = np.concatenate([q, v])
    torque = -K_SP @ (q - q_d) - K_SD @ (v - v_d) + model.gravity(q) + H
    A, B = frozen_gain_jacobians(model, q, v, torque, K_SP, K_SD)
    step = 1e-6
    expected_A = np.column_stack([(field(x + step * unit, H) - field(x - step * unit, H))
                                  / (2 * step) for unit in np.eye(2 * size)])
    expected_B = np.column_stack([(field(x, H + unit) - field(x, H - unit)) / 2
                                  for unit in np.eye(size)])
    np.testing.assert_allclose(A, expected_A, rtol=0, atol=2e-6 * np.abs(expected_A).max())
    # block by block: the position block is small beside the damping's velocity block
    position, velocity = A[size:, :size], A[size:, size:]
    np.testing.assert_allclose(position, expected_A[size:, :size], rtol=0,
                               atol=1e-6 * np.abs(expected_A[size:, :size]).max())
    np.testing.assert_allclose(velocity, expected_A[size:, size:], rtol=0,
                               atol=1e-6 * np.abs(expected_A[size:, size:]).max())
    np.testing.assert_allclose(B, expected_B, rtol=0, atol=1e-9 * np.abs(expected_B).max())


def test_the_lifted_prediction_matches_two_simulated_trials():
    """The UR5's robot_regulation (1 s): the final state's change predicted for a table
    change from the first trial's frozen-gain linearisation, against the change two
    trials give, within 5 % (measured 3 %: what the frozen gains leave out, their own
    change and r's)."""
    scenario = load_scenario("robot_regulation", arm_settings(
        "ur5", t_final=1.0, trials=1, **{"learning.rule": "norm_optimal",
                                         "learning.lifted_linearization": "frozen_gains"}))
    experiment = build_experiment(scenario)
    runner, loop = experiment.runner, experiment.model_loop
    assert isinstance(loop.linearizer, FrozenGainLinearizer)
    nodes = loop.nodes(0.04)
    table = np.zeros((6, runner.grid.size))
    _, before = runner.run_trial(table, 1)
    lifted = loop.linearize(table, nodes, before, node_step=0.04).lifted()[-12:]
    times = runner.grid[nodes]
    change = np.vstack([scale * np.exp(-((times - 0.8) / 0.1) ** 2)
                        for scale in (0.5, -0.4, 0.3, 0.2, -0.1, 0.05)])
    predicted = lifted @ change.T.ravel()
    _, after = runner.run_trial(table + change @ node_interpolation(runner.grid, nodes,
                                                                    False).T, 1)
    actual = np.concatenate([after.position[:, -1] - before.position[:, -1],
                             after.velocity[:, -1] - before.velocity[:, -1]])
    assert np.linalg.norm(predicted[:6] - actual[:6]) <= 0.05 * np.linalg.norm(actual[:6])
    assert np.linalg.norm(predicted[6:] - actual[6:]) <= 0.05 * np.linalg.norm(actual[6:])


def test_it_needs_the_trial_and_checks_its_nodes():
    model = ManipulatorModel.from_file(example_arm_source("ur5"))
    linearizer = FrozenGainLinearizer(model, np.linspace(0, 1, 11), hold=False)
    with pytest.raises(ValueError, match="needs the trial it runs along"):
        linearizer(np.zeros((6, 11)), np.array([0, 10]))


def test_under_computed_torque_the_loop_is_the_double_integrators_with_its_gains():
    """Drake's inverse dynamics controller cancels M a + c + D v: with K_SP = M kp and
    K_SD = M kd the loop is e'' = -kp e - kd e' + M^-1 H, so A = [[0, I], [-kp, -kd]]
    and B = [[0], [M^-1]] at any state."""
    model = ManipulatorModel.from_file(example_arm_source("z1"))
    size = model.num_coordinates
    rng = np.random.default_rng(5)
    q, v = rng.uniform(-0.5, 0.5, size), rng.normal(size=size)
    kp, kd = rng.uniform(10, 50, size), rng.uniform(1, 10, size)
    mass = model.mass_matrix(q)
    A, B = frozen_gain_jacobians(model, q, v, rng.normal(size=size), mass * kp, mass * kd,
                                 computed_torque=True)
    expected = np.block([[np.zeros((size, size)), np.eye(size)],
                         [-np.diag(kp), -np.diag(kd)]])
    np.testing.assert_allclose(A, expected, rtol=0, atol=1e-9 * kp.max())
    np.testing.assert_allclose(B[size:], np.linalg.inv(mass), rtol=1e-12)
    np.testing.assert_array_equal(B[:size], 0)


@pytest.mark.parametrize(("nodes", "refinement", "message"), [
    ([1, 10], None, "the nodes must be increasing grid indices from 0 to the last"),
    ([0, 9], None, "the nodes must be increasing grid indices from 0 to the last"),
    ([0, 5, 5, 10], None, "the nodes must be increasing grid indices from 0 to the last"),
    ([0], None, "the nodes must be increasing grid indices from 0 to the last"),
    ([0, 10], [0.0], "the refinement times must lie inside the trial"),
    ([0, 10], [1.0], "the refinement times must lie inside the trial"),
])
def test_bad_nodes_and_refinement_times_are_refused(nodes, refinement, message):
    model = ManipulatorModel.from_file(example_arm_source("ur5"))
    times = np.linspace(0, 1, 11)
    linearizer = FrozenGainLinearizer(model, times, hold=False)
    experiment = build_experiment(load_scenario("robot_regulation", arm_settings(
        "ur5", trials=1, t_final=1.0, grid_step=0.1)))
    _, trial = experiment.runner.run_trial(np.zeros((6, 11)), 1)
    with pytest.raises(ValueError, match=message):
        linearizer(np.zeros((6, 11)), np.array(nodes), refinement, trial)
    lifted = linearizer(np.zeros((6, 11)), np.array([0, 5, 10]), [0.04, 0.37, 0.93], trial)
    np.testing.assert_allclose(lifted.times, [0.0, 0.04, 0.37, 0.5, 0.93, 1.0])
    # between two samples the logs are interpolated linearly (np.interp, independently)
    for point, t in ((1, 0.04), (2, 0.37), (4, 0.93)):

        def at(signal, t=t):
            flat = signal if signal.ndim == 2 else signal.reshape(signal.shape[0], -1).T
            values = np.array([np.interp(t, trial.times, row) for row in flat])
            return values if signal.ndim == 2 else values.reshape(signal.shape[1:])

        A, B = frozen_gain_jacobians(model, at(trial.position), at(trial.velocity),
                                     at(trial.torque), at(trial.position_gain),
                                     at(trial.velocity_gain))
        np.testing.assert_allclose(lifted.state_matrices[point], A, rtol=0,
                                   atol=1e-9 * np.abs(A).max())
        np.testing.assert_allclose(lifted.input_matrices[point], B, rtol=1e-12, atol=1e-12)
