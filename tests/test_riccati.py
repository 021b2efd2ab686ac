"""sddre_gain and care against a numerical backward integration of the frozen Riccati ODE."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre.control.riccati import (
    MODAL_CONDITION_LIMIT,
    RiccatiError,
    RiccatiForm,
    care,
    integrate_riccati_ode,
    sddre_gain,
    solve_frozen_riccati,
)

TIMES_TO_GO = [0.0, 1e-3, 0.3, 2.0, 25.0]
FINAL_WEIGHT_CASES = ["above", "equal", "zero", "below"]
FORMS = list(RiccatiForm)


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


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("case", FINAL_WEIGHT_CASES)
def test_sddre_gain_matches_backward_integration_on_random_systems(case, form, rng):
    for _ in range(3):
        A, B, Q, R = random_problem(rng)
        assert solve_frozen_riccati(A, B, Q, R, form=form).form is form
        F = final_weight(case, care(A, B, Q, R, form=form), rng)
        for tau in TIMES_TO_GO:
            K = sddre_gain(A, B, Q, R, F, tau, form=form)
            assert relative_error(K, integrate_riccati_ode(A, B, Q, R, F, tau)) <= 1e-8, (case, tau)


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("case", FINAL_WEIGHT_CASES)
def test_sddre_gain_matches_backward_integration_on_the_arm(case, form, arm, rng):
    for A, B, Q, R in arm_problems(arm):
        assert solve_frozen_riccati(A, B, Q, R, form=form).form is form
        F = final_weight(case, care(A, B, Q, R, form=form), rng)
        for tau in TIMES_TO_GO:
            K = sddre_gain(A, B, Q, R, F, tau, form=form)
            assert relative_error(K, integrate_riccati_ode(A, B, Q, R, F, tau)) <= 1e-8, (case, tau)


@pytest.mark.parametrize("form", FORMS)
def test_scenario_final_weight_on_the_arm(form, arm):
    """F = 5 Q, the regulation scenario's weight, at the trial's time-to-go range."""
    for A, B, Q, R in arm_problems(arm):
        for tau in (0.0, 0.05, 1.0, 4.0):
            K = sddre_gain(A, B, Q, R, 5 * Q, tau, form=form)
            assert relative_error(K, integrate_riccati_ode(A, B, Q, R, 5 * Q, tau)) <= 1e-8


@pytest.mark.parametrize("form", FORMS)
def test_care_satisfies_the_algebraic_equation_and_stabilizes(form, rng):
    A, B, Q, R = random_problem(rng)
    K = care(A, B, Q, R, form=form)
    S = B @ np.linalg.solve(R, B.T)
    residual = A.T @ K + K @ A - K @ S @ K + Q
    assert np.abs(residual).max() <= 1e-9 * np.abs(K).max()
    assert np.linalg.eigvals(A - S @ K).real.max() < 0


@pytest.mark.parametrize("form", FORMS)
def test_gains_are_exactly_symmetric_and_limits_hold(form, rng):
    A, B, Q, R = random_problem(rng)
    K_ss = care(A, B, Q, R, form=form)
    F = final_weight("above", K_ss, rng)
    for tau in TIMES_TO_GO:
        K = sddre_gain(A, B, Q, R, F, tau, form=form)
        assert np.array_equal(K, K.T)
    assert np.array_equal(K_ss, K_ss.T)
    assert np.array_equal(sddre_gain(A, B, Q, R, F, np.inf, form=form), K_ss)
    np.testing.assert_array_equal(sddre_gain(A, B, Q, R, F, -1.0, form=form), F)
    np.testing.assert_array_equal(sddre_gain(A, B, Q, R, F, 0.0, form=form), F)
    np.testing.assert_allclose(sddre_gain(A, B, Q, R, F, 200.0, form=form), K_ss, rtol=1e-10)


def test_frozen_lyapunov_term_solves_its_equation(rng):
    A, B, Q, R = random_problem(rng)
    solution = solve_frozen_riccati(A, B, Q, R, form="robust")
    A_cl, D, S = solution.closed_loop, solution.lyapunov, solution.input_coupling
    assert np.abs(A_cl @ D + D @ A_cl.T - S).max() <= 1e-10 * np.abs(S).max()


def test_the_modal_terms_are_the_closed_loop_eigenpairs_and_the_lyapunov_solution(rng):
    """A_cl V1 = V1 Lambda with A_cl = A - S K_ss, Re Lambda < 0, and D = V1 D~ V1^H with
    D~_ij = S~_ij / z_ij solves A_cl D + D A_cl^T = S (D~ = -W~ at tau = inf)."""
    for _ in range(5):
        A, B, Q, R = random_problem(rng)
        modal = solve_frozen_riccati(A, B, Q, R)
        assert modal.form is RiccatiForm.EIGENVECTOR
        S = B @ np.linalg.solve(R, B.T)
        A_cl = A - S @ modal.steady_state
        V1, eigenvalues = modal.modes, modal.eigenvalues
        assert np.abs(A_cl @ V1 - V1 * eigenvalues).max() <= 1e-12 * np.abs(A_cl).max()
        assert eigenvalues.real.max() < 0
        np.testing.assert_allclose(modal.modes_inverse @ V1, np.eye(4), atol=1e-12)
        np.testing.assert_allclose(V1 @ modal.modal_coupling @ V1.conj().T, S, atol=1e-12)
        D = (V1 @ (modal.modal_coupling / modal.pair_sums) @ V1.conj().T).real
        assert np.abs(A_cl @ D + D @ A_cl.T - S).max() <= 1e-10 * np.abs(S).max()


@pytest.mark.parametrize("tau", TIMES_TO_GO)
def test_both_forms_give_the_same_gain(tau, arm, rng):
    for A, B, Q, R in arm_problems(arm):
        F = final_weight("above", care(A, B, Q, R), rng)
        modal = sddre_gain(A, B, Q, R, F, tau)
        robust = sddre_gain(A, B, Q, R, F, tau, form="robust")
        assert relative_error(modal, robust) <= 1e-11


def double_integrator(q2: float):
    """x'' = u with Q = diag(1, q2), R = 1: closed-loop poles are the roots of
    s^2 + sqrt(q2 + 2) s + 1, a double pole at -1 (a defective A_cl) for q2 = 2."""
    return (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
            np.diag([1.0, q2]), np.eye(1))


def test_a_defective_closed_loop_switches_to_the_robust_form():
    A, B, Q, R = double_integrator(2.0)
    solution = solve_frozen_riccati(A, B, Q, R)
    assert solution.form is RiccatiForm.ROBUST
    F = 5 * Q
    for tau in TIMES_TO_GO:
        assert relative_error(solution.gain(F, tau),
                              integrate_riccati_ode(A, B, Q, R, F, tau)) <= 1e-8


def stable_modes_condition(A, B, Q, R) -> float:
    """cond_F of the top halves of the Hamiltonian's stable eigenvectors with their rows
    scaled to unit norm (numpy's eig and cond, independently of riccati.modes_condition)."""
    S = B @ np.linalg.solve(R, B.T)
    eigenvalues, vectors = np.linalg.eig(np.block([[A, -S], [-Q, -A.T]]))
    modes = vectors[: A.shape[0], eigenvalues.real < 0]
    return float(np.linalg.cond(modes / np.linalg.norm(modes, axis=1)[:, None], "fro"))


def test_the_switch_is_the_condition_of_the_modes():
    """Approaching the defective case the eigenvectors align and cond_F(V1) grows; the
    eigenvector form is used exactly where cond_F(V1) <= MODAL_CONDITION_LIMIT, and every
    gain on the way matches the integration to 1e-9 (the eigenvector form's alone would
    not: 8e-8 at q2 = 2 + 1e-9)."""
    forms = []
    for exponent in range(1, 13):
        A, B, Q, R = double_integrator(2.0 + 10.0 ** -exponent)
        solution = solve_frozen_riccati(A, B, Q, R)
        forms.append(solution.form)
        condition = stable_modes_condition(A, B, Q, R)
        expected = (RiccatiForm.EIGENVECTOR if condition <= MODAL_CONDITION_LIMIT
                    else RiccatiForm.ROBUST)
        assert solution.form is expected, (exponent, condition)
        for tau in (0.3, 2.0):
            assert relative_error(solution.gain(5 * Q, tau),
                                  integrate_riccati_ode(A, B, Q, R, 5 * Q, tau)) <= 1e-9
    switch = forms.index(RiccatiForm.ROBUST)
    assert switch >= 2 and forms[switch:] == [RiccatiForm.ROBUST] * (len(forms) - switch)


def test_an_undetectable_weight_still_has_its_stabilizing_solution_in_the_eigenvector_form():
    """The unstable mode is controllable but unseen by Q: Drake's solver refuses it, while
    the stabilizing solution exists (K = diag(2, 1/2)) and the eigenvector form returns it."""
    A = np.diag([1.0, -1.0])
    B = np.array([[1.0], [0.0]])
    K = care(A, B, np.diag([0.0, 1.0]), np.eye(1))
    np.testing.assert_allclose(K, np.diag([2.0, 0.5]), atol=1e-14)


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


@pytest.mark.parametrize("form", FORMS)
def test_unstabilizable_pair_is_a_riccati_error(form):
    """The eigenvector form finds V1 singular and hands over to the robust one, which names
    the cause."""
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(RiccatiError, match="not stabilizable"):
        care(A, B, np.eye(2), np.eye(1), form=form)


@pytest.mark.parametrize("form", FORMS)
def test_no_stabilizing_solution_on_the_imaginary_axis_is_a_riccati_error(form):
    """An undamped oscillator unseen by Q and uncontrolled: Hamiltonian eigenvalues +-i."""
    A = np.array([[0.0, 1.0], [-1.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    with pytest.raises(RiccatiError, match="no stabilizing solution"):
        care(A, 0.0 * B, np.zeros((2, 2)), np.eye(1), form=form)


def test_undetectable_weight_is_a_riccati_error_in_the_robust_form():
    A = np.diag([1.0, -1.0])
    B = np.array([[1.0], [0.0]])
    with pytest.raises(RiccatiError, match="not detectable"):
        sddre_gain(A, B, np.diag([0.0, 1.0]), np.eye(1), np.eye(2), 1.0, form="robust")


def test_an_unknown_form_is_refused(rng):
    A, B, Q, R = random_problem(rng)
    with pytest.raises(ValueError, match="form must be one of eigenvector, robust; got 'schur'"):
        care(A, B, Q, R, form="schur")


@pytest.mark.parametrize("form", FORMS)
def test_a_given_R_inverse_alone_suffices_without_validation(form, rng):
    """R = None with R^-1 given: the robust form inverts it only when it runs."""
    A, B, Q, R = random_problem(rng)
    with_R = solve_frozen_riccati(A, B, Q, R, form=form)
    without = solve_frozen_riccati(A, B, Q, None, validate=False, R_inverse=np.linalg.inv(R),
                                   form=form)
    np.testing.assert_allclose(without.steady_state, with_R.steady_state, rtol=1e-12)
    with pytest.raises(ValueError, match="R is required"):
        solve_frozen_riccati(A, B, Q, None, R_inverse=np.linalg.inv(R))


@pytest.mark.parametrize("broken", ["A", "B"])
def test_an_unvalidated_solve_refuses_a_non_finite_a_or_b_alone(broken, rng):
    """The controller's hot path skips validation; one non-finite matrix of the two is
    enough for the RiccatiError (not a LAPACK failure further on)."""
    A, B, Q, R = random_problem(rng)
    if broken == "A":
        A = A.copy()
        A[0, 0] = np.inf
    else:
        B = B.copy()
        B[-1, -1] = np.nan
    for form in FORMS:
        with pytest.raises(RiccatiError, match="A, B have a non-finite entry"):
            solve_frozen_riccati(A, B, Q, None, validate=False, R_inverse=np.linalg.inv(R),
                                 form=form)


@pytest.mark.parametrize("form", list(RiccatiForm))
def test_weights_that_overflow_the_solve_name_the_solvers_reason(form):
    """Q = 1e300 I on a damped double integrator: Drake's CARE returns, its closed loop
    overflows, and the Lyapunov solve refuses; the eigenvector form falls back to the same
    route. The error carries the solver's own first line."""
    A, B = np.array([[0.0, 1.0], [0.0, -0.1]]), np.array([[0.0], [1.0]])
    with pytest.raises(RiccatiError) as raised:
        care(A, B, 1e300 * np.eye(2), np.eye(1), form=form)
    assert str(raised.value) == (
        "the closed loop of the algebraic Riccati solution is not stable (no stabilizing "
        "solution): RealContinuousLyapunovEquation(): Solution is not unique!")
