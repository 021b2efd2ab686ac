"""The learning rules against hand computations on a tiny table."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre import (
    NewtonRule,
    NoLearning,
    NormOptimalRule,
    PDTypeRule,
    RegulationRule,
    TrackingRule,
)
from drake_sdre.experiments.settings import LearningKind
from drake_sdre.learning.trial_data import TrialData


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


def error_trial(position_error, velocity_error) -> TrialData:
    """N = 1: the given errors on a 1-ms grid, everything else zero."""
    zeros = np.zeros_like(position_error)
    k = position_error.shape[1]
    return TrialData(np.arange(k) * 0.001, position_error, velocity_error, zeros, zeros,
                     zeros, np.zeros((k, 1, 1)), np.zeros((k, 1, 1)), np.ones(k), np.ones(k),
                     np.zeros((2, k)))


def test_pd_type_rule_against_a_hand_computation():
    e = np.array([[1.0, 2.0, 3.0, 4.0]])
    e_dot = np.array([[0.5, 0.0, -0.5, 1.0]])
    table = np.array([[10.0, 10.0, 10.0, 10.0]])
    rule = PDTypeRule([[2.0]], [[4.0]], grid_step=0.001)
    # H - 2 e - 4 e' = 10 - (2, 4, 6, 8) - (2, 0, -2, 4)
    np.testing.assert_allclose(rule.update(table, error_trial(e, e_dot)),
                               [[6.0, 6.0, 6.0, -2.0]])
    ahead = PDTypeRule([[2.0]], [[0.0]], grid_step=0.001, lookahead=2)
    # e(t + 2 dt) = (3, 4, 4, 4) with the last value held
    np.testing.assert_allclose(ahead.update(table, error_trial(e, e_dot)),
                               [[4.0, 2.0, 2.0, 2.0]])


def test_q_filter_is_zero_phase_low_pass():
    rule = PDTypeRule([[1.0]], [[0.0]], grid_step=0.001, cutoff_hz=10.0)
    times = np.arange(4001) * 0.001
    constant = np.full((1, times.size), 3.0)
    np.testing.assert_allclose(rule.q_filter(constant), constant, rtol=1e-9)
    slow = np.sin(2 * np.pi * 1.0 * times)[None, :]
    fast = np.sin(2 * np.pi * 200.0 * times)[None, :]
    filtered_slow = rule.q_filter(slow)
    middle = slice(1000, 3000)
    assert np.abs(filtered_slow - slow)[:, middle].max() < 0.01  # no phase lag, no loss
    assert np.abs(rule.q_filter(fast))[:, middle].max() < 1e-3


def test_without_a_cutoff_the_q_filter_is_the_identity():
    rule = PDTypeRule([[1.0]], [[0.0]], grid_step=0.001)
    noisy = np.random.default_rng(1).normal(size=(1, 500))
    np.testing.assert_array_equal(rule.q_filter(noisy), noisy)


def test_each_rule_is_named_by_its_scenario_choice():
    """The name is what summary.json records and what a scenario's learning.rule selects."""
    rules = {"regulation": RegulationRule(0.3, 0.01),
             "tracking": TrackingRule(0.5, np.zeros((1, 2))),
             "pd_type": PDTypeRule([[1.0]], [[1.0]], grid_step=0.001), "none": NoLearning(),
             "norm_optimal": NormOptimalRule(None, np.arange(3.0), np.array([0, 2]),
                                             hold=False, tracking=False, position_weight=1.0,
                                             velocity_weight=0.0, input_weight=1.0),
             "newton": NewtonRule(None, np.array([0, 2]), 0.8)}
    assert set(rules) == {kind.value for kind in LearningKind}
    for choice, rule in rules.items():
        assert rule.name == choice


@pytest.mark.parametrize(("arguments", "message"), [
    (dict(gain_P=[[1.0, 0.0]], gain_D=[[1.0]]), r"Gamma_P must be a finite square matrix"),
    (dict(gain_P=[[1.0]], gain_D=[[1.0, 0.0], [0.0, 1.0]]), r"Gamma_D must be a finite square"),
    (dict(gain_P=[[np.nan]], gain_D=[[1.0]]), r"Gamma_P must be a finite square matrix"),
    (dict(gain_P=np.zeros((0, 0)), gain_D=np.zeros((0, 0))), r"Gamma_P must be a finite"),
    (dict(gain_P=2.0, gain_D=[[1.0]]), r"Gamma_P must be a finite square matrix, got \(\)"),
    (dict(grid_step=0.0), r"grid_step must be > 0, got 0.0"),
    (dict(grid_step=np.inf), r"grid_step must be > 0"),
    (dict(lookahead=-1), r"lookahead must be a whole number >= 0, got -1"),
    (dict(lookahead=1.5), r"lookahead must be a whole number >= 0, got 1.5"),
    (dict(cutoff_hz=-1.0), r"cutoff_hz must lie in \[0, 500\) Hz, got -1.0"),
    (dict(cutoff_hz=500.0), r"cutoff_hz must lie in \[0, 500\) Hz, got 500.0"),
])
def test_bad_pd_type_settings_name_the_problem(arguments, message):
    settings = dict(gain_P=[[1.0]], gain_D=[[1.0]], grid_step=0.001) | arguments
    gains = settings.pop("gain_P"), settings.pop("gain_D")
    with pytest.raises(ValueError, match=message):
        PDTypeRule(*gains, **settings)


def test_pd_type_settings_at_their_limits_are_accepted():
    rule = PDTypeRule([[1.0]], [[1.0]], grid_step=0.001, lookahead=0, cutoff_hz=499.0)
    assert (rule.lookahead, rule.cutoff_hz) == (0, 499.0)


def test_q_filter_attenuates_as_a_second_order_butterworth_run_twice():
    """filtfilt squares the gain: |H(f)|^2 = 1 / (1 + (f / f_c)^(2 n)), n = 2 by default."""
    cutoff = 10.0
    rule = PDTypeRule([[1.0]], [[0.0]], grid_step=0.001, cutoff_hz=cutoff)
    times = np.arange(8001) * 0.001
    for ratio in (0.5, 1.0, 2.0):
        signal = np.sin(2 * np.pi * ratio * cutoff * times)[None, :]
        amplitude = np.abs(rule.q_filter(signal)[:, 2000:6000]).max()
        assert amplitude == pytest.approx(1.0 / (1.0 + ratio**4), rel=0.02), ratio


def test_a_cutoff_below_one_hertz_still_filters():
    rule = PDTypeRule([[1.0]], [[0.0]], grid_step=0.001, cutoff_hz=0.5)
    times = np.arange(8001) * 0.001
    signal = np.sin(2 * np.pi * 5.0 * times)[None, :]
    assert np.abs(rule.q_filter(signal)[:, 2000:6000]).max() < 0.01


def test_a_one_sample_lookahead_shifts_by_one():
    rule = PDTypeRule([[1.0]], [[0.0]], grid_step=0.001, lookahead=1)
    np.testing.assert_array_equal(rule.shifted(np.array([[1.0, 2.0, 3.0]])), [[2.0, 3.0, 3.0]])
