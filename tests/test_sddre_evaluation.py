"""The Context-free SDDRE evaluation: no Simulator, no Context, against independent numerics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drake_sdre.control.riccati import integrate_riccati_ode
from drake_sdre.control.scaling_law import RLaw, RLawOptions, scaling_rate, scaling_terms
from drake_sdre.control.sddre_evaluation import evaluate, scaling_dynamics
from drake_sdre.control.sddre_parameters import SDDREParameters
from drake_sdre.core.errors import RiccatiError

Q = 10.0 * np.diag([1, 1, 1, 2, 2, 2])
PARAMETERS = SDDREParameters(Q=Q, F=5 * Q, R0=np.eye(3), r0=1.1, rho1=1.5, rho2_bar=8.1675)


def test_evaluate_against_backward_integration(literal_arm, rng):
    x, r, time = rng.uniform(-1, 1, 6), 1.6, 3.2
    evaluation = evaluate(literal_arm, x, time, r, PARAMETERS)
    A, B = literal_arm.sdc(x[:3], x[3:])
    K = integrate_riccati_ode(A, B, Q, r * np.eye(3), 5 * Q, 4.0 - time)  # R = (R0 / r)^-1
    np.testing.assert_allclose(evaluation.riccati_gain, K, rtol=1e-8, atol=1e-10)
    # G = K12 M^-1 of that K: the integration's absolute error in K12 (~1e-11 max|K|) times
    # M^-1 is ~1e-8 of G's smaller entries, so G is held to the evaluation's own K12
    G = evaluation.riccati_gain[:3, 3:] @ np.linalg.inv(literal_arm.mass_matrix(x[:3]))
    np.testing.assert_allclose(evaluation.law_factor, G, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(evaluation.law_factor,
                               K[:3, 3:] @ np.linalg.inv(literal_arm.mass_matrix(x[:3])),
                               rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(evaluation.position_gain,
                               G @ (np.eye(3) / r) @ G.T / np.linalg.norm(G, 2),
                               rtol=1e-12, atol=1e-14)
    assert evaluation.time_to_go == pytest.approx(0.8)


def test_scaling_dynamics_is_the_law_of_the_evaluation(literal_arm, rng):
    x, r = rng.uniform(-1, 1, 6), 1.6
    evaluation = evaluate(literal_arm, x, 3.2, r, PARAMETERS)
    G_dot, e, e_dot = rng.uniform(-1, 1, (3, 3)), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    rate, terms = scaling_dynamics(PARAMETERS, evaluation, r, G_dot, e, e_dot, 0.025, 3.2)
    expected = scaling_rate(r, 1.1, 1.5, 8.1675,
                            scaling_terms(evaluation.law_factor, G_dot, np.eye(3)),
                            e, e_dot, 0.025, PARAMETERS.r_law)
    assert rate == pytest.approx(expected, rel=1e-12)
    assert rate == pytest.approx(terms.sum(), rel=1e-12)


def test_a_non_finite_state_names_the_time(literal_arm):
    with pytest.raises(RiccatiError, match=r"non-finite state at t = 1\.5 s"):
        evaluate(literal_arm, np.full(6, np.nan), 1.5, 1.1, PARAMETERS)


def test_an_undefined_r_law_names_the_time(literal_arm, rng):
    """A rank-deficient G (lambda_min(beta) = 0) with a G' that moves beta: [E16] is
    infinite under the literal law; the error names t and r."""
    evaluation = evaluate(literal_arm, rng.uniform(-1, 1, 6), 2.75, 1.1, PARAMETERS)
    singular = dataclasses.replace(evaluation, law_factor=np.diag([1.0, 2.0, 0.0]))
    literal = PARAMETERS.replace(r_law=RLawOptions(RLaw.LITERAL))
    with pytest.raises(RiccatiError, match=r"the r law is undefined at t = 2\.75 s .*r = 1\.1\)"):
        scaling_dynamics(literal, singular, 1.1, rng.uniform(-1, 1, (3, 3)),
                         rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), 0.025, 2.75)


def test_the_shared_svd_is_that_of_the_law_factor(literal_arm, rng):
    """The triple primed by evaluate is G's; a replaced G gets its own."""
    evaluation = evaluate(literal_arm, rng.uniform(-1, 1, 6), 2.0, 1.3, PARAMETERS)
    sigma, u, v = evaluation.law_factor_top
    G = evaluation.law_factor
    assert sigma == pytest.approx(np.linalg.norm(G, 2), rel=1e-13)
    np.testing.assert_allclose(G @ v, sigma * u, atol=1e-12)
    replaced = dataclasses.replace(evaluation, law_factor=np.diag([1.0, 2.0, 0.0]))
    assert replaced.law_factor_top[0] == pytest.approx(2.0)
    with_top = scaling_terms(G, G, np.eye(3), top_singular=evaluation.law_factor_top)
    without = scaling_terms(G, G, np.eye(3))
    assert with_top.gamma_dot == pytest.approx(without.gamma_dot, rel=1e-12)
    assert with_top.spectral_norm == pytest.approx(without.spectral_norm, rel=1e-14)


def test_the_inverse_riccati_weight_under_each_option():
    assert np.array_equal(PARAMETERS.riccati_weight_inverse(2.0), np.eye(3) / 2.0)
    nominal = PARAMETERS.replace(riccati_weight="nominal")
    assert np.array_equal(nominal.riccati_weight_inverse(2.0), np.eye(3) / 1.1)
    with pytest.raises(ValueError, match="scaling factor must be > 0, got -1"):
        PARAMETERS.riccati_weight_inverse(-1.0)
