"""sddre_gain and care against a numerical backward integration of the frozen Riccati ODE."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre.riccati import (
    RiccatiError,
    care,
    integrate_riccati_ode,
    sddre_gain,
    solve_frozen_riccati,
)

TIMES_TO_GO = [0.0, 1e-3, 0.3, 2.0, 25.0]
FINAL_WEIGHT_CASES = ["above", "equal", "zero", "below"]


def final_weight(case: str, K_ss: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    n = K_ss.shape[0]
    if case == "above":
        L = rng.standard_normal((n, n))
        return K_ss + L @ L.T + np.eye(n)
    if case == "equal":
        return K_ss.copy()
    if case == "zero":
        return np.zeros((n, n))
    return 0.5 * K_ss


def random_problem(rng, n=4, m=2):
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    L = rng.standard_normal((n, n))
    Q = L @ L.T + 0.1 * np.eye(n)
    P = rng.standard_normal((m, m))
    R = P @ P.T + 0.5 * np.eye(m)
    return A, B, Q, R


def arm_problems(arm):
    Q = 10.0 * np.diag([1, 1, 1, 2, 2, 2])
    R = np.linalg.inv(np.eye(3) / 1.1)
    states = [(np.zeros(3), np.zeros(3)),
              (np.array([0.3, 0.8, -1.2]), np.array([0.5, -1.0, 2.0])),
              (np.array([-1.5, 0.1, 2.5]), np.array([-2.0, 0.3, -0.7]))]
    return [(*arm.sdc(q, v), Q, R) for q, v in states]


def relative_error(K, reference):
    """Frobenius relative error (absolute where the reference is exactly zero: F = 0, tau = 0)."""
    scale = np.linalg.norm(reference)
    return np.linalg.norm(K - reference) / (scale if scale > 0 else 1.0)


@pytest.mark.parametrize("case", FINAL_WEIGHT_CASES)
def test_sddre_gain_matches_backward_integration_on_random_systems(case, rng):
    for _ in range(3):
        A, B, Q, R = random_problem(rng)
        F = final_weight(case, care(A, B, Q, R), rng)
        for tau in TIMES_TO_GO:
            K = sddre_gain(A, B, Q, R, F, tau)
            assert relative_error(K, integrate_riccati_ode(A, B, Q, R, F, tau)) <= 1e-8, (case, tau)


@pytest.mark.parametrize("case", FINAL_WEIGHT_CASES)
def test_sddre_gain_matches_backward_integration_on_the_arm(case, arm, rng):
    for A, B, Q, R in arm_problems(arm):
        F = final_weight(case, care(A, B, Q, R), rng)
        for tau in TIMES_TO_GO:
            K = sddre_gain(A, B, Q, R, F, tau)
            assert relative_error(K, integrate_riccati_ode(A, B, Q, R, F, tau)) <= 1e-8, (case, tau)


def test_scenario_final_weight_on_the_arm(arm):
    """F = 5 Q, the regulation scenario's weight, at the trial's time-to-go range."""
    for A, B, Q, R in arm_problems(arm):
        for tau in (0.0, 0.05, 1.0, 4.0):
            K = sddre_gain(A, B, Q, R, 5 * Q, tau)
            assert relative_error(K, integrate_riccati_ode(A, B, Q, R, 5 * Q, tau)) <= 1e-8


def test_care_satisfies_the_algebraic_equation_and_stabilizes(rng):
    A, B, Q, R = random_problem(rng)
    K = care(A, B, Q, R)
    S = B @ np.linalg.solve(R, B.T)
    residual = A.T @ K + K @ A - K @ S @ K + Q
    assert np.abs(residual).max() <= 1e-9 * np.abs(K).max()
    assert np.linalg.eigvals(A - S @ K).real.max() < 0


def test_gains_are_exactly_symmetric_and_limits_hold(rng):
    A, B, Q, R = random_problem(rng)
    K_ss = care(A, B, Q, R)
    F = final_weight("above", K_ss, rng)
    for tau in TIMES_TO_GO:
        K = sddre_gain(A, B, Q, R, F, tau)
        assert np.array_equal(K, K.T)
    assert np.array_equal(K_ss, K_ss.T)
    assert np.array_equal(sddre_gain(A, B, Q, R, F, np.inf), K_ss)
    np.testing.assert_allclose(sddre_gain(A, B, Q, R, F, -1.0), F, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(sddre_gain(A, B, Q, R, F, 200.0), K_ss, rtol=1e-10)


def test_frozen_lyapunov_term_solves_its_equation(rng):
    A, B, Q, R = random_problem(rng)
    solution = solve_frozen_riccati(A, B, Q, R)
    A_cl, D, S = solution.closed_loop, solution.lyapunov, solution.input_coupling
    assert np.abs(A_cl @ D + D @ A_cl.T - S).max() <= 1e-10 * np.abs(S).max()


@pytest.mark.parametrize(("change", "message"), [
    (lambda A, B, Q, R, F: (A, B, Q + np.triu(np.ones_like(Q), 1), R, F), "Q must be symmetric"),
    (lambda A, B, Q, R, F: (A, B, -Q, R, F), "Q must be positive semidefinite"),
    (lambda A, B, Q, R, F: (A, B, Q, -R, F), "R must be positive definite"),
    (lambda A, B, Q, R, F: (A, B, Q, np.zeros_like(R), F), "R must be positive definite"),
    (lambda A, B, Q, R, F: (A, B, Q, R, -F), "F must be positive semidefinite"),
    (lambda A, B, Q, R, F: (A, B, Q, R, F[:-1, :-1]), "F must be 4x4"),
    (lambda A, B, Q, R, F: (A, B[:-1], Q, R, F), "B must be 4xm"),
    (lambda A, B, Q, R, F: (A[:, :-1], B, Q, R, F), "A must be a non-empty square"),
    (lambda A, B, Q, R, F: (A, B, Q[:-1, :-1], R, F), "Q must be 4x4"),
    (lambda A, B, Q, R, F: (A, B, Q, R[:1, :1], F), "R must be 2x2"),
    (lambda A, B, Q, R, F: (A * np.nan, B, Q, R, F), "A has a non-finite entry"),
])
def test_bad_inputs_name_the_problem(change, message, rng):
    A, B, Q, R = random_problem(rng)
    arguments = change(A, B, Q, R, np.eye(4))
    with pytest.raises(ValueError, match=message):
        sddre_gain(*arguments, 1.0)


def test_nan_time_to_go_is_refused(rng):
    A, B, Q, R = random_problem(rng)
    with pytest.raises(ValueError, match="time_to_go is NaN"):
        sddre_gain(A, B, Q, R, np.eye(4), float("nan"))


def test_unstabilizable_pair_is_a_riccati_error():
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(RiccatiError, match="not stabilizable"):
        care(A, B, np.eye(2), np.eye(1))


def test_undetectable_weight_is_a_riccati_error():
    A = np.diag([1.0, -1.0])
    B = np.array([[1.0], [0.0]])
    with pytest.raises(RiccatiError, match="not detectable"):
        sddre_gain(A, B, np.diag([0.0, 1.0]), np.eye(1), np.eye(2), 1.0)
