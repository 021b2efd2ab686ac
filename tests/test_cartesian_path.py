"""End-effector paths on any arm: the shapes and their timing (drake_sdre.model.cartesian_path)
against closed forms, and the joint trajectory by inverse kinematics
(drake_sdre.experiments.trajectory.path_trajectory) against the arm's forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from example_arms import example_arm_source

from drake_sdre.experiments.trajectory import path_trajectory, quintic_time_scaling
from drake_sdre.model.cartesian_path import circle_path, line_path, waypoint_path
from drake_sdre.model.dynamics import ManipulatorModel


def test_a_line_is_the_quintic_between_its_ends():
    start, target = np.array([0.1, 0.2, 0.3]), np.array([0.4, -0.2, 0.5])
    path = line_path(start, target, 2.0)
    times = np.linspace(0, 2.5, 26)
    s, _, _ = quintic_time_scaling(times, 2.0)
    np.testing.assert_allclose(path.positions(times), start + s[:, None] * (target - start),
                               rtol=0, atol=1e-15)
    np.testing.assert_array_equal(path.start, start)


def test_a_circle_keeps_its_radius_and_plane_and_closes():
    normal = np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    path = circle_path([0.5, 0.0, 0.4], 0.05, [2.0, 2.0, 2.0], 3.0)
    times = np.linspace(0, 3.0, 301)
    points = path.positions(times)
    np.testing.assert_allclose(np.linalg.norm(points - path.center, axis=1), 0.05, rtol=1e-12)
    np.testing.assert_allclose((points - path.center) @ normal, 0.0, atol=1e-15)
    np.testing.assert_allclose(points[0], [0.5, 0.0, 0.4], atol=1e-15)
    np.testing.assert_allclose(points[-1], [0.5, 0.0, 0.4], atol=1e-15)
    # a full turn: the angle swept is 2 pi, at rest at both ends (the quintic)
    steps = np.diff(points, axis=0)
    assert np.sum(np.linalg.norm(steps, axis=1)) == pytest.approx(2 * math.pi * 0.05, rel=1e-4)
    assert np.linalg.norm(steps[0]) < 1e-6 and np.linalg.norm(steps[-1]) < 1e-6
    # the centre lies along the plane's direction closest to -x from the start
    direction = (path.center - points[0]) / 0.05
    minus_x = np.array([-1.0, 0, 0]) - (np.array([-1.0, 0, 0]) @ normal) * normal
    np.testing.assert_allclose(direction, minus_x / np.linalg.norm(minus_x), atol=1e-15)


def test_waypoints_share_the_time_by_length_and_rest_at_each():
    points = np.array([[0.0, 0, 0], [0.3, 0, 0], [0.3, 0.1, 0]])
    path = waypoint_path(points, 4.0)
    np.testing.assert_allclose(path.positions([0.0, 3.0, 4.0, 5.0]),
                               [points[0], points[1], points[2], points[2]], atol=1e-15)
    half = path.positions([1.5, 3.5])
    np.testing.assert_allclose(half, [[0.15, 0, 0], [0.3, 0.05, 0]], atol=1e-15)
    near = path.positions([3.0 - 1e-4, 3.0 + 1e-4])
    assert np.linalg.norm(near[1] - near[0]) < 1e-8  # at rest at the waypoint


@pytest.mark.parametrize(("build", "message"), [
    (lambda: line_path([0, 0, 0], [0, 0, 0], 1.0), "a target other than its start"),
    (lambda: line_path([0, 0, 0], [1, 0, 0], 0.0), "duration must be > 0"),
    (lambda: circle_path([0, 0, 0], 0.0, [0, 0, 1], 1.0), "radius must be > 0"),
    (lambda: circle_path([0, 0, 0], 0.1, [0, 0, 0], 1.0), "normal must not be zero"),
    (lambda: waypoint_path([[0, 0, 0]], 1.0), "two or more points"),
    (lambda: waypoint_path([[0, 0, 0], [0, 0, 0]], 1.0), "the same point"),
    (lambda: waypoint_path([[0, 0, 0], [math.nan, 0, 0]], 1.0), "finite"),
])
def test_bad_paths_are_refused_by_name(build, message):
    with pytest.raises(ValueError, match=message):
        build()


@pytest.mark.parametrize(("name", "near"), [
    ("ur5", [0.3, 0.3, 0.3, 0.3, 0.3, 0.3]),
    ("panda", [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])])  # the Panda's ready pose
def test_the_joint_trajectory_puts_the_end_effector_on_the_path(name, near):
    """Forward kinematics of q_d follows the circle to 5e-6 m at every grid point, between
    knots too (the IK's box is 1e-6 m a coordinate, the spline adds ~2e-6 between knots);
    q_d stays within the joint limits; q'_d is q_d's derivative and q''_d q'_d's (central
    differences on the grid; to 1 % for q''_d, whose own derivative jumps at the knots)."""
    model = ManipulatorModel.from_file(example_arm_source(name))
    lower, upper = model.position_limits()
    near = np.asarray(near)
    path = circle_path(model.end_effector_position(near), 0.05, [0, 0, 1], 2.0)
    times = np.linspace(0.0, 2.5, 2501)
    trajectory = path_trajectory(model, path, times, near, knot_step=0.01)
    reached = model.end_effector_positions(trajectory.position).T
    assert np.abs(reached - path.positions(times)).max() < 5e-6
    assert np.all(trajectory.position >= lower[:, None] - 1e-12)
    assert np.all(trajectory.position <= upper[:, None] + 1e-12)
    step = times[1] - times[0]
    moving = slice(1, 1999)
    velocity = (trajectory.position[:, 2:2000] - trajectory.position[:, :1998]) / (2 * step)
    np.testing.assert_allclose(trajectory.velocity[:, moving], velocity,
                               atol=1e-5 * np.abs(velocity).max())
    acceleration = (trajectory.velocity[:, 2:2000]
                    - trajectory.velocity[:, :1998]) / (2 * step)
    np.testing.assert_allclose(trajectory.acceleration[:, moving], acceleration,
                               atol=1e-2 * np.abs(acceleration).max())
    assert np.all(trajectory.velocity[:, times >= 2.0] == 0)
    np.testing.assert_array_equal(trajectory.position[:, -1], trajectory.position[:, 2000])


def test_a_path_out_of_reach_names_the_time():
    model = ManipulatorModel.from_file(example_arm_source("ur5"))
    near = np.array([0.0, -1.2, 1.5, -1.8, -1.6, 0.0])
    start = model.end_effector_position(near)
    path = line_path(start, start + np.array([3.0, 0, 0]), 1.0)
    with pytest.raises(ValueError, match=r"at t = \d\.\d{4} s: the end effector .* cannot reach"):
        path_trajectory(model, path, np.linspace(0, 1, 101), near)
    with pytest.raises(ValueError, match="knot_step must be > 0"):
        path_trajectory(model, path, np.linspace(0, 1, 101), near, knot_step=0.0)


def test_a_circle_turns_counterclockwise_about_its_normal_whatever_the_normal():
    """(p - c) x p' . n > 0 along the turn; a normal along x takes y for the start's
    direction from the centre (the x axis cannot), and a short duration is accepted."""
    for normal, away in (([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]), ([2.0, 0.0, 0.0], [0.0, 1.0, 0.0])):
        path = circle_path([0.3, 0.2, 0.1], 0.04, normal, 0.5)
        np.testing.assert_allclose(path.axis_u, away, atol=1e-15)
        np.testing.assert_allclose(path.center, np.array([0.3, 0.2, 0.1]) - 0.04 * path.axis_u,
                                   atol=1e-15)
        times = np.linspace(0.01, 0.49, 49)
        points = path.positions(times)
        rates = (path.positions(times + 1e-6) - path.positions(times - 1e-6)) / 2e-6
        turning = np.cross(points - path.center, rates) @ (np.asarray(normal) / normal[
            int(np.argmax(np.abs(normal)))])
        assert np.all(turning > 0)
    with pytest.raises(ValueError, match="a target other than its start"):
        line_path([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], 1.0)
