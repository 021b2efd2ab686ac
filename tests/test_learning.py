"""The learning rules against hand computations on a tiny table."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre.learning import NoLearning, RegulationRule, TrackingRule
from drake_sdre.trial_data import TrialData


def tiny_trial() -> TrialData:
    """N = 2, K = 3 grid points; final errors e(t_f) = (1, -2), e'(t_f) = (0.5, 0)."""
    times = np.array([0.0, 0.5, 1.0])
    position = np.array([[0.0, 0.5, 1.0], [0.0, -1.0, -2.0]])
    velocity = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    position_gain = np.array([np.diag([1.0, 2.0]), np.diag([3.0, 4.0]), np.zeros((2, 2))])
    velocity_gain = np.array([np.eye(2), [[0.0, 1.0], [1.0, 0.0]], np.diag([2.0, 0.0])])
    zeros = np.zeros((2, 3))
    return TrialData(times, position, velocity, zeros, zeros, zeros, position_gain,
                     velocity_gain, np.ones(3), np.zeros(3), np.zeros((2, 3)))


def test_regulation_rule_against_a_hand_computation():
    trial = tiny_trial()
    table = np.array([[1.0, 0.0, -1.0], [2.0, 2.0, 2.0]])
    # W(t) = -K_SP(t) (1, -2) - K_SD(t) (0.5, 0):
    #   t0: -(1, -4) - (0.5, 0) = (-1.5, 4);  t1: -(3, -8) - (0, 0.5) = (-3, 7.5);
    #   t2: -(0, 0) - (1, 0) = (-1, 0).
    W = np.array([[-1.5, -3.0, -1.0], [4.0, 7.5, 0.0]])
    beta, alpha = 0.3, 0.01
    expected = table - beta * alpha * (alpha * table - W / alpha)
    rule = RegulationRule(beta, alpha)
    np.testing.assert_allclose(rule.correction(trial), W)
    np.testing.assert_allclose(rule.update(table, trial), expected, rtol=1e-14)
    # With W's position term only: t0: (-1, 4), t1: (-3, 8), t2: (0, 0).
    position_only = RegulationRule(beta, alpha, position_only=True)
    np.testing.assert_allclose(position_only.correction(trial),
                               [[-1.0, -3.0, 0.0], [4.0, 8.0, 0.0]])


def test_regulation_rule_fixed_point_is_w_over_alpha_squared():
    trial = tiny_trial()
    rule = RegulationRule(0.3, 0.01)
    fixed = rule.correction(trial) / 0.01**2
    np.testing.assert_allclose(rule.update(fixed, trial), fixed, rtol=1e-12)


def test_tracking_rule_against_a_hand_computation():
    desired = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, -4.0]])
    table = np.array([[3.0, 2.0, 1.0], [2.0, 0.0, 0.0]])
    rule = TrackingRule(0.5, desired)
    np.testing.assert_allclose(rule.update(table, tiny_trial()),
                               [[2.0, 2.0, 2.0], [1.0, 0.0, -2.0]])
    with pytest.raises(ValueError, match="S_d is"):
        TrackingRule(0.5, desired[:, :2]).update(table, tiny_trial())


def test_no_learning_keeps_the_table():
    table = np.arange(6.0).reshape(2, 3)
    np.testing.assert_array_equal(NoLearning().update(table, tiny_trial()), table)


@pytest.mark.parametrize(("make", "message"), [
    (lambda: RegulationRule(0.0, 0.01), r"beta_R must lie in \(0, 1\)"),
    (lambda: RegulationRule(0.3, 1.0), r"alpha_L must lie in \(0, 1\)"),
    (lambda: TrackingRule(1.5, np.zeros((1, 2))), r"beta_T must lie in \(0, 1\)"),
])
def test_bad_learning_constants(make, message):
    with pytest.raises(ValueError, match=message):
        make()
