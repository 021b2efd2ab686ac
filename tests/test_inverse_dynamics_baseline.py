"""Drake's InverseDynamicsController in the SDDRE's place (docs/method.md §16): its control
output against the computed-torque law on the controller's model, its gains, its refusals,
and the comparison series' table."""

from __future__ import annotations

import numpy as np
import pytest
from example_arms import arm_settings, example_arm_source
from pydrake.trajectories import PiecewisePolynomial

from drake_sdre.apps.study import run_named
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.results.tables import markdown_table, table_row
from drake_sdre.systems import InverseDynamicsBaseline


@pytest.mark.parametrize("with_acceleration", [False, True])
def test_the_control_is_computed_torque_less_gravity(with_acceleration):
    """control = M(q) (a_d + kp (q_d - q) + kd (v_d - v)) + c(q, v) + D_f v (Drake's
    controller includes the joint damping; the diagram adds g(q) itself); gains =
    [M kp; M kd]."""
    model = ManipulatorModel.from_file(example_arm_source("z1"))
    size = model.num_coordinates
    rng = np.random.default_rng(2)
    kp, kd = rng.uniform(10, 50, size), rng.uniform(1, 10, size)
    acceleration = rng.normal(size=size)
    trajectory = (PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.column_stack(
        [acceleration, acceleration])) if with_acceleration else None)
    baseline = InverseDynamicsBaseline(model, kp, kd, trajectory)
    context = baseline.CreateDefaultContext()
    q, v = rng.uniform(-0.5, 0.5, size), rng.normal(size=size)
    q_d, v_d = q + rng.normal(0, 0.1, size), rng.normal(size=size)
    baseline.get_input_port_estimated_state().FixValue(context, np.concatenate([q, v]))
    baseline.get_input_port_desired_state().FixValue(context, np.concatenate([q_d, v_d]))
    commanded = (acceleration if with_acceleration else 0) + kp * (q_d - q) + kd * (v_d - v)
    expected = model.mass_matrix(q) @ commanded + model.bias(q, v) + model.damping() @ v
    np.testing.assert_allclose(baseline.get_output_port_control().Eval(context), expected,
                               rtol=1e-10, atol=1e-10)
    gains = baseline.get_output_port_gains().Eval(context).reshape(2, size, size)
    np.testing.assert_allclose(gains[0], model.mass_matrix(q) * kp, rtol=1e-14)
    np.testing.assert_allclose(gains[1], model.mass_matrix(q) * kd, rtol=1e-14)


def test_bad_gains_are_refused():
    model = ManipulatorModel.from_file(example_arm_source("ur5"))
    with pytest.raises(ValueError, match="gains must be >= 0"):
        InverseDynamicsBaseline(model, -np.ones(6), np.ones(6))
    with pytest.raises(ValueError, match="kp"):
        InverseDynamicsBaseline(model, np.ones(5), np.ones(6))


def test_the_comparison_table_shows_the_first_and_last_error_peak_and_effort():
    trials = [{"trial": k, "status": "ok", "final_ee_error_m": value, "max_ee_error_m": None,
               "rms_ee_error_m": None, "max_scaling": None, "scaling_saturation_time_s": None,
               "wall_time_s": 2.0, "update_time_s": 0.25, "max_abs_torque": [3.0, peak],
               "effort_integral": effort, "final_joint_error": 0.0}
              for k, (value, peak, effort) in enumerate(
                  [(2e-3, 10.0, 100.0), (1e-3, 12.5, 150.0), (5e-4, 11.25, 125.5)], start=1)]
    table = markdown_table([table_row("arm: SDDRE", trials)], "comparison")
    row = table.splitlines()[2]
    assert row == ("| arm: SDDRE | final | 2.000 | 0.500 | 3 | 11.25 | 125.5 | 0.25 | 2.00 "
                   "| ok |")


def test_robot_comparison_runs_both_controllers_on_one_arm(tmp_path):
    """One trial of each variant on the UR5: the inverse dynamics controller's tracking
    error in trial 1 is the discretisation's alone (it feeds q''_d forward), far below the
    SDDRE's, whose feedback alone lags the path."""
    table = run_named("robot_comparison", arm_settings("ur5", trials=1), tmp_path / "out",
                      quiet=True)
    rows = {line.split(" | ")[0][2:]: line.split(" | ") for line in table.splitlines()[2:]}
    assert set(rows) == {"regulation: SDDRE, [E31]", "regulation: inverse dynamics, [E31]",
                         "tracking: SDDRE, norm-optimal",
                         "tracking: inverse dynamics, norm-optimal"}
    sddre, baseline = (float(rows[f"tracking: {kind}"][2]) for kind in
                       ("SDDRE, norm-optimal", "inverse dynamics, norm-optimal"))
    assert baseline < 0.1 < 1.0 < sddre
    assert all(line.endswith("| ok |") for line in table.splitlines()[2:])


def test_the_control_is_in_the_velocities_order_where_the_actuators_are_listed_reversed():
    """The SO-101's file lists its joints from the wrist down, so its actuators (added in
    the file's order) run against its velocities; the control is still M a (+ c + D v)."""
    model = ManipulatorModel.from_file(example_arm_source("so101"))
    size = model.num_coordinates
    actuation = model.actuation_matrix
    assert not np.array_equal(actuation, np.eye(size))  # the case this test is about
    baseline = InverseDynamicsBaseline(model, np.full(size, 100.0), np.zeros(size))
    context = baseline.CreateDefaultContext()
    q = np.full(size, 0.2)
    baseline.get_input_port_estimated_state().FixValue(context, np.concatenate([q, 0 * q]))
    baseline.get_input_port_desired_state().FixValue(context,
                                                     np.concatenate([q + 0.01, 0 * q]))
    np.testing.assert_allclose(baseline.get_output_port_control().Eval(context),
                               model.mass_matrix(q) @ np.ones(size), rtol=1e-9, atol=1e-12)


def test_a_built_inverse_dynamics_controller_is_not_retuned_to_another_bandwidth():
    """Drake's controller holds kp, kd from build: a scenario with another bandwidth is
    not a retune of it (a sweep rebuilds), while the SDDRE's weights are retuned."""
    from drake_sdre.experiments.build import build_experiment
    from drake_sdre.experiments.scenario_loading import load_scenario

    base = arm_settings("ur5", trials=1, t_final=0.2)
    for kind, retunable in (("inverse_dynamics", False), ("sddre", True)):
        experiment = build_experiment(load_scenario(
            "robot_regulation", {**base, "controller.kind": kind}))
        other = load_scenario("robot_regulation", {**base, "controller.kind": kind,
                                                   "controller.bandwidth": 0.5})
        assert experiment.can_retune(other) is retunable
