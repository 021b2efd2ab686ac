"""The Context-free SDDRE evaluation: no Simulator, no Context, against independent numerics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drake_sdre.errors import RiccatiError
from drake_sdre.riccati import integrate_riccati_ode
from drake_sdre.scaling_law import RLaw, RLawOptions, scaling_rate, scaling_terms
from drake_sdre.sddre_evaluation import evaluate, scaling_dynamics
from drake_sdre.sddre_parameters import SDDREParameters

Q = 10.0 * np.diag([1, 1, 1, 2, 2, 2])
PARAMETERS = SDDREParameters(Q=Q, F=5 * Q, R0=np.eye(3), r0=1.1, rho1=1.5, rho2_bar=8.1675)


def test_evaluate_against_backward_integration(literal_arm, rng):
    x, r, time = rng.uniform(-1, 1, 6), 1.6, 3.2
    evaluation = evaluate(literal_arm, x, time, r, PARAMETERS)
    A, B = literal_arm.sdc(x[:3], x[3:])
    K = integrate_riccati_ode(A, B, Q, r * np.eye(3), 5 * Q, 4.0 - time)  # R = (R0 / r)^-1
    G = K[:3, 3:] @ np.linalg.inv(literal_arm.mass_matrix(x[:3]))
    np.testing.assert_allclose(evaluation.riccati_gain, K, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(evaluation.law_factor, G, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(evaluation.position_gain,
                               G @ (np.eye(3) / r) @ G.T / np.linalg.norm(G, 2),
                               rtol=1e-8, atol=1e-10)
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
