"""Inverse kinematics of the 3-DoF arm, checked with Drake's forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre.model.kinematics import Elbow, SphericalArmGeometry

SCENARIO_POINTS = [(0.7, 0.0, 0.7), (0.0, -0.4, 0.3), (0.7, 0.3, 0.7), (-0.651, 0.57, 0.7)]


@pytest.mark.parametrize("elbow", Elbow)
def test_inverse_kinematics_reaches_the_scenario_points(arm, elbow):
    geometry = SphericalArmGeometry()
    for point in SCENARIO_POINTS:
        q = geometry.inverse(point, elbow)
        np.testing.assert_allclose(arm.end_effector_position(q), point, atol=1e-12)
        assert (q[2] < 0) if elbow == "elbow_up" else (q[2] > 0)


def test_elbow_up_puts_the_elbow_above_the_shoulder_tip_line(arm):
    geometry = SphericalArmGeometry()
    for point in SCENARIO_POINTS:
        up, down = geometry.inverse(point, "elbow_up"), geometry.inverse(point, "elbow_down")
        elbow_height_up = geometry.d1 + geometry.a2 * np.sin(up[1])
        elbow_height_down = geometry.d1 + geometry.a2 * np.sin(down[1])
        assert elbow_height_up > elbow_height_down


def test_inverse_kinematics_round_trips_random_poses(arm, rng):
    geometry = SphericalArmGeometry()
    poses = 0
    while poses < 20:
        q = np.array([rng.uniform(-3, 3), rng.uniform(-1.4, 1.4), rng.uniform(0.2, 2.8)])
        if geometry.a2 * np.cos(q[1]) + geometry.a3 * np.cos(q[1] + q[2]) < 0.05:
            continue  # the tip behind the joint-1 axis: IK answers with q1 + pi (r >= 0)
        poses += 1
        point = arm.end_effector_position(q)
        for elbow in Elbow:
            np.testing.assert_allclose(
                arm.end_effector_position(geometry.inverse(point, elbow)), point, atol=1e-12)
        np.testing.assert_allclose(geometry.inverse(point, "elbow_down"), q, atol=1e-9)


@pytest.mark.parametrize(("point", "elbow", "message"), [
    ((2.0, 0.0, 0.6), "elbow_up", "out of reach"),
    ((0.05, 0.0, 0.6), "elbow_up", "out of reach"),
    ((0.0, 0.0, 1.0), "elbow_up", "joint-1 axis"),
    ((0.7, 0.0, 0.7), "sideways", "elbow must be one of"),
    ((0.7, 0.0), "elbow_up", "position must be a vector of 3 entries"),
])
def test_bad_targets_name_the_problem(point, elbow, message):
    with pytest.raises(ValueError, match=message):
        SphericalArmGeometry().inverse(point, elbow)
