"""Any arm from one command: robot_regulation on real arm descriptions, scenario files of
the user's, weights sized to the model, default and Cartesian motions, joint limits."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from example_arms import arm_settings, example_arm_source, example_robot_data

from drake_sdre.control.arm_weights import arm_weights, effort_bandwidth
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment, check_scenario
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.inverse_kinematics import solve_position
from drake_sdre.results.tables import falls_every_trial


def test_without_a_bandwidth_the_weights_are_the_sources_sized_to_n_joints():
    settings = arm_settings("ur5", **{"controller.bandwidth": 0.0,
                                      "model.plant_time_step": 0.0})
    experiment = build_experiment(load_scenario("robot_regulation", settings))
    controller = experiment.scenario.controller
    np.testing.assert_array_equal(controller.Q, np.diag([10.0] * 6 + [20.0] * 6))
    np.testing.assert_array_equal(controller.R0, np.eye(6))
    np.testing.assert_array_equal(controller.resolved_final_weight(), 5 * np.asarray(controller.Q))
    assert controller.resolved_r0() == 1.1 and experiment.arm_weights is None
    config = experiment.scenario.as_config()["controller"]
    assert np.asarray(config["Q"]).shape == (12, 12) and config["r0"] == 1.1


def test_the_bandwidth_sizes_q_r0_and_f_from_the_mass_matrix_along_the_motion():
    """robot_regulation's weights are those of arm_weights for M averaged over nine poses of
    the straight path from the start to the target, the damping, the effort limits less
    gravity and the 1 ms period: recomputed here from the model alone."""
    experiment = build_experiment(load_scenario("robot_regulation", arm_settings("panda")))
    model = experiment.controlled.controller_model
    start = experiment.runner._initial_state[:7]
    source = experiment.controlled.desired_source
    target = source.get_output_port().Eval(source.CreateDefaultContext())[:7]
    poses = [start + s * (target - start) for s in np.linspace(0, 1, 9)]
    mean_mass = sum(model.mass_matrix(q) for q in poses) / 9
    headroom = model.effort_limits() - np.max(np.abs([model.gravity(q) for q in poses]), axis=0)
    effort = effort_bandwidth(mean_mass, model.damping(), start - target, headroom, 0.9)
    expected = arm_weights(mean_mass, model.damping(), 2.0, 0.9, 1.1,
                           max_omega=0.5 * 0.2 / 1e-3, effort_omega=effort)
    controller = experiment.scenario.controller
    np.testing.assert_allclose(controller.Q, expected.Q, rtol=1e-12, atol=0)
    np.testing.assert_allclose(controller.R0, expected.R0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(controller.resolved_final_weight(), expected.F, rtol=1e-12,
                               atol=0)
    assert experiment.arm_weights.limited_by == "effort"  # the Panda's joint 2 at 87 N m
    assert experiment.arm_weights.omega == pytest.approx(effort, rel=1e-12)
    assert experiment.arm_weights.omega < 2 * np.pi * 2.0
    with pytest.raises(ScenarioError, match=r"controller.bandwidth sizes Q, R0 and F to the "
                                            r"arm; it excludes Q, R0"):
        check_scenario(load_scenario("robot_regulation", arm_settings(
            "panda", **{"controller.Q": [1.0] * 14, "controller.R0": [1.0] * 7})))


def test_the_default_motion_is_the_default_pose_plus_a_step_clipped_into_the_limits():
    experiment = build_experiment(load_scenario("robot_regulation", arm_settings("panda")))
    model = experiment.controlled.controller_model
    lower, upper = model.position_limits()
    start = experiment.runner._initial_state[:7]
    source = experiment.controlled.desired_source
    target = source.get_output_port().Eval(source.CreateDefaultContext())[:7]
    np.testing.assert_array_equal(start, np.clip(np.zeros(7), lower, upper))
    np.testing.assert_array_equal(target, np.clip(start + 0.3, lower, upper))
    assert start[3] == upper[3] == pytest.approx(-0.0698)  # joint 4: 0 is above its limits
    assert target[3] == upper[3]


def test_a_start_or_target_outside_the_joint_limits_names_the_joint():
    settings = arm_settings("panda", **{"motion.initial_position": [0.0, 0.0, 0.0, 0.5, 0, 1, 0],
                                        "motion.target_position": [0.0] * 7})
    with pytest.raises(ScenarioError, match="motion.initial_position: joint 'panda_joint4' at "
                                            r"0.5 is outside its limits \[-3.0718, -0.0698\]"):
        check_scenario(load_scenario("robot_regulation", settings))


def test_cartesian_start_and_target_by_inverse_kinematics_on_any_arm():
    model = ManipulatorModel.from_file(example_arm_source("ur5"), end_effector="ee_link")
    near = np.array([0.0, -1.2, 1.5, -1.8, -1.6, 0.0])
    point = model.end_effector_position(near) + np.array([0.05, -0.1, 0.08])
    q = solve_position(model, point, near)
    np.testing.assert_allclose(model.end_effector_position(q), point, atol=2e-6)
    lower, upper = model.position_limits()
    assert np.all(q >= lower) and np.all(q <= upper)
    with pytest.raises(ValueError, match=r"cannot reach \[3\.0, 0\.0, 0\.0\]"):
        solve_position(model, [3.0, 0.0, 0.0], near)
    settings = arm_settings("ur5", **{"model.end_effector": "ee_link", "trials": 1,
                                      "t_final": 0.2, "motion.start": point.tolist(),
                                      "motion.target": (point + 0.05).tolist()})
    experiment = build_experiment(load_scenario("robot_regulation", settings))
    start = experiment.runner._initial_state[:6]
    np.testing.assert_allclose(model.end_effector_position(start), point, atol=2e-6)
    with pytest.raises(ScenarioError, match=r"need model\.end_effector"):
        settings = arm_settings("ur5", **{"motion.start": [0.3, 0, 0.3],
                                          "motion.target": [0.3, 0.1, 0.3]})
        check_scenario(load_scenario("robot_regulation", settings))


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_regulation_on_a_real_arm_falls_every_trial(name):
    """[E31] on the UR5 and the Panda (fingers locked): ten short trials, the final error
    falling every one."""
    scenario = load_scenario("robot_regulation", arm_settings(name, t_final=1.0))
    history = build_experiment(scenario).run()
    errors = [record.final_ee_error_m for record in history.records]
    assert [record.status for record in history.records] == ["ok"] * 10
    assert falls_every_trial([record.status for record in history.records], errors)


def test_run_takes_a_scenario_file_of_the_users(tmp_path):
    share = example_robot_data()
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "arm.yaml").write_text(
        "base: robot_regulation\n"
        f"model:\n  file: {share}/robots/ur_description/urdf/ur5_robot.urdf\n"
        f"  packages: {{example-robot-data: {share}}}\n"
        "trials: 2\nt_final: 0.3\n")
    (folder / "shorter.yaml").write_text("base: arm.yaml\nt_final: 0.2\n")
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "drake_sdre.apps.cli", "run",
                             str(folder / "shorter.yaml"), "--out", str(out), "--quiet"],
                            capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "shorter"
    assert summary["config"]["t_final"] == 0.2 and len(summary["trials"]) == 2
    assert summary["config"]["model"]["actuate"] == "all"  # from robot_regulation
    missing = subprocess.run([sys.executable, "-m", "drake_sdre.apps.cli", "run",
                              str(folder / "absent.yaml")], capture_output=True, text=True,
                             timeout=120)
    assert missing.returncode == 2
    assert missing.stderr.strip() == f"drake-sdre: scenario file {folder / 'absent.yaml'} " \
                                     "not found"


@pytest.mark.parametrize(("settings", "message"), [
    ({"motion.path": "spiral"}, r"motion.path must be one of line, circle, waypoints"),
    ({"motion.trajectory_duration": 0.0}, r"motion.path needs motion.trajectory_duration > 0"),
    ({"motion.path": "line"}, r"motion.path line needs motion.target"),
    ({"motion.path": "waypoints"}, r"motion.path waypoints needs motion.waypoints"),
    ({"motion.path_knot_step": 0.0}, r"motion.path_knot_step must be > 0"),
    ({"motion.circle_radius": 5.0}, r"trajectory: at t = .* cannot reach"),
    ({"controller.kind": "inverse_dynamics", "controller.bandwidth": 0.0},
     r"controller inverse_dynamics takes its gains from controller.bandwidth"),
])
def test_bad_path_settings_are_refused_by_name(settings, message):
    with pytest.raises(ScenarioError, match=message):
        check_scenario(load_scenario("robot_tracking", arm_settings("ur5", **settings)))


def test_a_line_and_waypoints_from_a_given_pose():
    """motion.initial_position is the pose the path starts near; the line ends at its
    target and the waypoints are visited in order."""
    near = [0.0, -1.2, 1.5, -1.8, -1.6, 0.0]
    model = ManipulatorModel.from_file(example_arm_source("ur5"))
    start = model.end_effector_position(near)
    line_end = (start + np.array([0.05, 0, 0])).tolist()
    for extra in ({"motion.path": "line", "motion.target": line_end},
                  {"motion.path": "waypoints",
                   "motion.waypoints": [(start + np.array([0.03, 0, 0])).tolist(),
                                        (start + np.array([0.03, 0.03, 0])).tolist()]}):
        experiment = build_experiment(load_scenario("robot_tracking", arm_settings(
            "ur5", trials=1, **{"motion.initial_position": near, **extra})))
        trajectory = experiment.trajectory
        reached = model.end_effector_positions(trajectory.position[:, [0, -1]]).T
        np.testing.assert_allclose(reached[0], start, atol=1e-5)  # IK accepts 10 um
        end = extra.get("motion.target") or extra["motion.waypoints"][-1]
        np.testing.assert_allclose(reached[1], end, atol=1e-5)


def test_a_retuned_bandwidth_and_linearisation_give_the_numbers_of_a_fresh_build():
    """controller.bandwidth and learning.lifted_linearization are tunables: one built
    diagram switched to another bandwidth and to the frozen-gain norm-optimal rule gives
    what a fresh build gives, trial for trial."""
    base = arm_settings("ur5", trials=2, t_final=0.5)
    experiment = build_experiment(load_scenario("robot_regulation", base))
    experiment.run()
    tuned = load_scenario("robot_regulation", {
        **base, "controller.bandwidth": 0.5, "learning.rule": "norm_optimal",
        "learning.lifted_linearization": "frozen_gains"})
    experiment.retune(tuned)
    assert experiment.arm_weights.omega == pytest.approx(2 * np.pi * 0.5)
    retuned, fresh = experiment.run(), build_experiment(tuned).run()
    for a, b in zip(retuned.data, fresh.data, strict=True):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.torque, b.torque)


def test_a_trajectory_without_a_path_on_another_arm_names_what_it_needs():
    settings = arm_settings("ur5", **{"motion.trajectory_duration": 1.0})
    with pytest.raises(ScenarioError, match=r"^a Cartesian trajectory needs the 3-DoF arm, "
                                            r"start and target, or motion.path"):
        check_scenario(load_scenario("robot_regulation", settings))
