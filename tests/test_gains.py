"""PD-type gains [E15] and the scaling-factor law [E16], [E34]."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from drake_sdre.control.gains import (
    lyapunov_function,
    pd_type_gains,
    position_factor,
    spectral_norm,
    symmetric_gain,
    top_singular_triple,
    untransformed_gains,
)
from drake_sdre.control.riccati import sddre_gain
from drake_sdre.control.scaling_law import (
    NormOption,
    RLaw,
    RLawOptions,
    effective_scaling,
    r_law_time_to_go,
    rho1_rate,
    rho2_rate,
    riccati_input_weight,
    riccati_weight_inverse,
    scaling_rate,
    scaling_terms,
)

Q_ARM = 10.0 * np.diag([1, 1, 1, 2, 2, 2])
R0 = np.eye(3)
R0_SCALE = 1.1


def arm_gain(arm, q, v, tau, F=5 * Q_ARM):
    A, B = arm.sdc(q, v)
    return sddre_gain(A, B, Q_ARM, riccati_input_weight(R0, R0_SCALE, R0_SCALE), F, tau)


def random_states(rng, count=6):
    return [(rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)) for _ in range(count)]


def test_pd_type_gains_match_the_formula_computed_another_way(literal_arm, rng):
    R_inv = R0 / 1.7
    for q, v in random_states(rng, 3):
        K = arm_gain(literal_arm, q, v, 1.0)
        M_inv = scipy.linalg.inv(literal_arm.mass_matrix(q))
        K12, K22 = K[:3, 3:], K[3:, 3:]
        expected_sp = (K12 @ M_inv @ R_inv @ M_inv @ K12.T
                       / scipy.linalg.svdvals(K12 @ M_inv)[0])
        expected_sd = (K22.T @ M_inv @ R_inv @ M_inv @ K22
                       / scipy.linalg.svdvals(K22 @ M_inv)[0])
        K_SP, K_SD = pd_type_gains(K, literal_arm.mass_matrix(q), R_inv)
        np.testing.assert_allclose(K_SP, expected_sp, rtol=1e-12)
        np.testing.assert_allclose(K_SD, expected_sd, rtol=1e-12)


def test_pd_type_gains_are_symmetric_positive_definite_over_states_and_times(literal_arm, rng):
    for q, v in random_states(rng):
        M = literal_arm.mass_matrix(q)
        for tau in (0.02, 0.3, 1.0, 4.0, math.inf):
            K_SP, K_SD = pd_type_gains(arm_gain(literal_arm, q, v, tau), M, R0 / R0_SCALE)
            for gain in (K_SP, K_SD):
                np.testing.assert_array_equal(gain, gain.T)
                assert np.linalg.eigvalsh(gain)[0] > 0, (q, v, tau)


def test_position_gain_vanishes_at_final_time_with_block_diagonal_final_weight(literal_arm):
    """K(t_f) = F with F12 = 0, so G = 0 and K_SP = 0 (docs/method.md §5, the known behaviour)."""
    q, v = np.array([0.2, 0.4, -0.9]), np.array([0.1, 0.2, 0.3])
    K_SP, K_SD = pd_type_gains(arm_gain(literal_arm, q, v, 0.0), literal_arm.mass_matrix(q), R0)
    np.testing.assert_array_equal(K_SP, 0.0)
    assert np.linalg.eigvalsh(K_SD)[0] > 0


def test_untransformed_gains_equal_the_riccati_feedback(arm, rng):
    R_inv = R0 / R0_SCALE
    for q, v in random_states(rng, 3):
        A, B = arm.sdc(q, v)
        K = sddre_gain(A, B, Q_ARM, np.linalg.inv(R_inv), 5 * Q_ARM, 0.7)
        X1, X2 = untransformed_gains(K, arm.mass_matrix(q), R_inv)
        e, e_dot = rng.standard_normal(3), rng.standard_normal(3)
        np.testing.assert_allclose(-X1 @ e - X2 @ e_dot,
                                   -R_inv @ B.T @ K @ np.concatenate([e, e_dot]), rtol=1e-10)


def test_position_gain_is_beta_over_r_gamma(literal_arm, rng):
    r = 2.3
    for q, v in random_states(rng, 3):
        K = arm_gain(literal_arm, q, v, 0.8)
        M = literal_arm.mass_matrix(q)
        G = position_factor(K, M)
        terms = scaling_terms(G, np.zeros((3, 3)), R0)
        K_SP, _ = pd_type_gains(K, M, R0 / r)
        np.testing.assert_allclose(K_SP, terms.beta / (r * terms.spectral_norm), rtol=1e-12)


def smooth_curve(rng, size=3):
    """G(t) = expm(t L) G0 + t^2 G2 and its exact derivative."""
    L, G0, G2 = (rng.standard_normal((size, size)) for _ in range(3))

    def G(t):
        return scipy.linalg.expm(t * L) @ G0 + t**2 * G2

    def G_dot(t):
        return L @ scipy.linalg.expm(t * L) @ G0 + 2 * t * G2

    return G, G_dot


@pytest.mark.parametrize(("norm", "order"), [(NormOption.SPECTRAL, 2),
                                              (NormOption.FROBENIUS, "fro")])
def test_beta_and_gamma_rates_match_finite_differences(norm, order, rng):
    G, G_dot = smooth_curve(rng)
    weight = np.diag([1.0, 0.5, 2.0])
    h = 1e-5
    for t in (0.0, 0.3, 0.9):
        terms = scaling_terms(G(t), G_dot(t), weight, norm)
        beta_fd = (G(t + h) @ weight @ G(t + h).T - G(t - h) @ weight @ G(t - h).T) / (2 * h)
        gamma_fd = (np.linalg.norm(G(t + h), order) - np.linalg.norm(G(t - h), order)) / (2 * h)
        np.testing.assert_allclose(terms.beta_dot, beta_fd, rtol=1e-7, atol=1e-8)
        assert terms.gamma == pytest.approx(np.linalg.norm(G(t), order), rel=1e-12)
        assert terms.gamma_dot == pytest.approx(gamma_fd, rel=1e-7, abs=1e-8)
        assert terms.spectral_norm == pytest.approx(np.linalg.norm(G(t), 2), rel=1e-12)


@pytest.mark.parametrize("norm", list(NormOption))
def test_rho1_term_for_one_coordinate_is_the_log_rate_of_g(norm):
    g, g_dot, r, rho1 = -0.7, 0.35, 1.4, 1.5
    terms = scaling_terms([[g]], [[g_dot]], [[2.0]], norm)
    assert rho1_rate(r, rho1, terms) == pytest.approx(rho1 * r * abs(g_dot / g), rel=1e-12)


def test_rho1_term_at_a_singular_beta():
    G, G_dot = np.diag([1.0, 0.0]), np.array([[0.0, 0.0], [1.0, 0.0]])
    terms = scaling_terms(G, G_dot, np.eye(2))
    np.testing.assert_allclose(terms.beta_dot, [[0.0, 1.0], [1.0, 0.0]])
    assert rho1_rate(1.1, 1.5, terms) == math.inf
    assert rho1_rate(1.1, 1.5, terms, eigenvalue_floor=0.01) == pytest.approx(1.5 * 1.1 / 0.01)
    assert rho1_rate(1.1, 0.0, terms) == 0.0
    zero = scaling_terms(np.zeros((2, 2)), G_dot, np.eye(2))
    assert rho1_rate(1.1, 1.5, zero) == 0.0


def test_the_eigenvalue_floor_scales_with_the_norm_of_beta():
    """beta = diag(4, 0) (R0 = 4 I): lambda_min is floored at eps ||beta||_2 = 4 eps, and
    the numerator ||beta' - (gamma'/gamma) beta||_2 = ||4 [[0, 1], [1, 0]]|| = 4."""
    G, G_dot = np.diag([1.0, 0.0]), np.array([[0.0, 0.0], [1.0, 0.0]])
    terms = scaling_terms(G, G_dot, 4.0 * np.eye(2))
    assert rho1_rate(1.1, 1.5, terms, eigenvalue_floor=0.01) == pytest.approx(
        1.5 * 1.1 * 4.0 / (0.01 * 4.0), rel=1e-12)


@pytest.mark.parametrize("norm", list(NormOption))
def test_gamma_and_its_rate_are_zero_at_a_zero_factor(norm):
    terms = scaling_terms(np.zeros((2, 2)), np.array([[0.3, 0.1], [0.0, -0.2]]), np.eye(2),
                          norm)
    assert terms.gamma == 0.0 and terms.gamma_dot == 0.0


def test_the_r_that_acts_is_capped_at_r_max_only_under_saturation():
    saturation = RLawOptions(RLaw.SATURATION, r_max_over_r0=2.0)
    assert effective_scaling(3.0, 1.1, saturation) == pytest.approx(2.2, rel=1e-15)
    assert effective_scaling(1.5, 1.1, saturation) == 1.5
    for law in (RLaw.LITERAL, RLaw.CONSTANT):
        assert effective_scaling(3.0, 1.1, RLawOptions(law)) == 3.0


def test_rho2_term_against_a_hand_computation():
    terms = scaling_terms(np.diag([2.0, 1.0]), np.zeros((2, 2)), np.eye(2))
    # -5 * 2 * 2 / (1 + 4) * 0.025 * 9 * (2 - 1.1) / 2 = -0.405
    rate = rho2_rate(2.0, 1.1, 5.0, terms, [1.0, 0.0], [0.0, 3.0], 0.025)
    assert rate == pytest.approx(-0.405, rel=1e-12)
    assert rho2_rate(1.1, 1.1, 5.0, terms, [1.0, 0.0], [0.0, 3.0], 0.025) == 0.0
    assert rho2_rate(2.0, 1.1, 0.0, terms, [1.0, 0.0], [0.0, 3.0], 0.025) == 0.0


def test_scaling_rate_under_each_law():
    G, G_dot = np.diag([1.0, 0.5]), np.array([[0.2, 0.1], [0.0, -0.3]])
    terms = scaling_terms(G, G_dot, np.eye(2))
    arguments = dict(r0=1.1, rho1=1.5, rho2_bar=0.0, terms=terms, e=[0.1, 0.0],
                     e_dot=[0.0, 0.2], damping_min=0.025)
    literal = scaling_rate(r=1.5, options=RLawOptions(RLaw.LITERAL), **arguments)
    assert literal == pytest.approx(rho1_rate(1.5, 1.5, terms)) and literal > 0
    assert scaling_rate(r=1.5, options=RLawOptions(RLaw.CONSTANT), **arguments) == 0.0
    saturation = RLawOptions(RLaw.SATURATION, r_max_over_r0=2.0 / 1.1)
    assert scaling_rate(r=1.5, options=saturation, **arguments) == pytest.approx(literal)
    assert scaling_rate(r=2.0, options=saturation, **arguments) == 0.0
    # below r_max = 2.0 (r_max_over_r0 r0), the law leaves the rate alone
    assert scaling_rate(r=1.8, options=saturation, **arguments) == pytest.approx(
        scaling_rate(r=1.8, options=RLawOptions(RLaw.LITERAL), **arguments))
    floored = RLawOptions(RLaw.EIGENVALUE_FLOOR, eigenvalue_floor=0.5)
    assert scaling_rate(r=1.5, options=floored, **arguments) == pytest.approx(
        rho1_rate(1.5, 1.5, terms, eigenvalue_floor=0.5))
    assert scaling_rate(r=1.5, options=floored, **arguments) < literal


def test_time_to_go_floor():
    options = RLawOptions(RLaw.TIME_TO_GO_FLOOR, time_to_go_floor=0.25)
    assert r_law_time_to_go(0.1, options) == 0.25
    assert r_law_time_to_go(1.0, options) == 1.0
    assert r_law_time_to_go(0.1, RLawOptions(RLaw.LITERAL)) == 0.1


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(law="clamp"), "r_law must be one of literal, saturation"),
    (dict(norm="nuclear"), "norm must be one of spectral, frobenius; got 'nuclear'"),
    (dict(r_max_over_r0=1.0), "r_max_over_r0 must be finite and > 1"),
    (dict(eigenvalue_floor=0.0), "eigenvalue_floor must be finite and > 0"),
    (dict(time_to_go_floor=math.nan), "time_to_go_floor must be finite and > 0"),
])
def test_bad_r_law_options_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        RLawOptions(**kwargs)


def test_riccati_input_weight_options():
    np.testing.assert_allclose(riccati_input_weight(np.eye(2) * 2, 3.0, 1.5, "nominal"),
                               np.eye(2) * 0.75)
    np.testing.assert_allclose(riccati_input_weight(np.eye(2) * 2, 3.0, 1.5, "current"),
                               np.eye(2) * 1.5)
    with pytest.raises(ValueError, match="scaling factor must be > 0"):
        riccati_input_weight(np.eye(2), -1.0, 1.5, "current")
    np.testing.assert_array_equal(riccati_weight_inverse(np.eye(2) * 2, 3.0, 1.5, "nominal"),
                                  np.eye(2) * 2 / 1.5)
    np.testing.assert_array_equal(riccati_weight_inverse(np.eye(2) * 2, 3.0, 1.5, "current"),
                                  np.eye(2) * 2 / 3.0)
    with pytest.raises(ValueError, match=r"scaling factor must be > 0, got 0\.0"):
        riccati_weight_inverse(np.eye(2), 0.0, 1.5, "current")


def test_lyapunov_function_against_a_hand_computation():
    M, K_SP = np.diag([2.0, 1.0]), np.diag([3.0, 4.0])
    # (2 * 1 + 1 * 4 + 3 * 1 + 4 * 0.25) / 2 = 5
    assert lyapunov_function([1.0, 0.5], [1.0, 2.0], M, K_SP) == pytest.approx(5.0)
    assert lyapunov_function(np.array([1.0, 0.5]), np.array([1.0, 2.0]), M, K_SP,
                             validate=False) == pytest.approx(5.0)


@pytest.mark.parametrize(("call", "message"), [
    (lambda: pd_type_gains(np.eye(5), np.eye(3), np.eye(3)), "K must be 6x6"),
    (lambda: pd_type_gains(np.eye(6), np.eye(3), np.eye(2)), "R_inv must be 3x3"),
    (lambda: pd_type_gains(np.eye(6), np.ones((3, 2)), np.eye(3)), "M must be a non-empty"),
    (lambda: scaling_terms(np.eye(2), np.eye(3), np.eye(2)), "G_dot must be 2x2"),
    (lambda: rho2_rate(2.0, 1.1, 1.0, scaling_terms(np.eye(2), np.eye(2), np.eye(2)),
                       [1.0], [0.0, 1.0], 0.1), "e must be a vector of 2 entries"),
])
def test_bad_shapes_name_the_problem(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_top_singular_triple_and_a_given_norm(rng):
    G = rng.standard_normal((3, 3))
    sigma, u, v = top_singular_triple(G)
    assert sigma == pytest.approx(np.linalg.svd(G, compute_uv=False)[0], rel=1e-14)
    np.testing.assert_allclose(G @ v, sigma * u, atol=1e-13)
    assert spectral_norm(G) == pytest.approx(sigma, rel=1e-14)
    R_inv = np.diag([1.0, 2.0, 0.5])
    np.testing.assert_allclose(symmetric_gain(G, R_inv, sigma), symmetric_gain(G, R_inv),
                               rtol=1e-14)
    np.testing.assert_array_equal(symmetric_gain(np.zeros((3, 3)), R_inv), 0.0)
