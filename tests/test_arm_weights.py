"""Weights sized to the arm (drake_sdre.control.arm_weights, docs/method.md §16), checked against
Drake's Riccati solver, the closed forms of a mass-spring-damper and the finite-horizon
gain; and the eigenvector form's scale-free condition."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from drake_sdre.control.arm_weights import (
    EFFORT_SHARE,
    arm_weights,
    effort_bandwidth,
    fastest_mode,
    mass_along_path,
    speed_bound,
)
from drake_sdre.control.gains import pd_type_gains
from drake_sdre.control.riccati import (
    RiccatiForm,
    care,
    integrate_riccati_ode,
    modes_condition,
    sddre_gain,
    solve_frozen_riccati,
)


def random_arm(size: int, seed: int, damped: bool = True,
               decades: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """A mass matrix with inertias spread over ``decades`` and a diagonal damping."""
    rng = np.random.default_rng(seed)
    basis, _ = np.linalg.qr(rng.normal(size=(size, size)))
    mass = basis @ np.diag(np.logspace(-decades, 0, size)) @ basis.T
    damping = np.diag(rng.uniform(0.0, 2.0, size)) if damped else np.zeros((size, size))
    return 0.5 * (mass + mass.T), damping


def sdc_pair(mass: np.ndarray, damping: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[E7] at rest (C = 0)."""
    size = mass.shape[0]
    mass_inverse = np.linalg.inv(mass)
    A = np.zeros((2 * size, 2 * size))
    A[:size, size:] = np.eye(size)
    A[size:, size:] = -mass_inverse @ damping
    return A, np.vstack([np.zeros((size, size)), mass_inverse])


@pytest.mark.parametrize(("size", "seed", "damped"), [(3, 0, False), (6, 1, True),
                                                      (7, 2, True)])
def test_f_is_the_nominal_loops_stabilising_riccati_solution(size, seed, damped):
    """Drake's CARE of the SDC pair at M = M̄ with the sized Q and R = r0 R0^-1 returns F."""
    mass, damping = random_arm(size, seed, damped)
    weights = arm_weights(mass, damping, bandwidth=1.7, damping_ratio=0.85)
    A, B = sdc_pair(mass, damping)
    K = care(A, B, weights.Q, weights.r0 * np.linalg.inv(weights.R0))
    np.testing.assert_allclose(K, weights.F, rtol=0, atol=1e-11 * np.abs(weights.F).max())
    assert np.linalg.eigvalsh(weights.Q).min() >= -1e-12 * np.abs(weights.Q).max()
    assert np.linalg.norm(weights.R0, 2) == pytest.approx(1.0, rel=1e-14)


def test_the_pd_type_gains_are_omega_squared_and_two_zeta_omega_times_the_effective_inertia():
    mass, damping = random_arm(6, 3)
    weights = arm_weights(mass, damping, bandwidth=2.0, damping_ratio=0.9)
    omega = 2 * math.pi * 2.0
    effective = mass + damping / (4 * 0.9 * omega)
    np.testing.assert_allclose(weights.effective_inertia, effective, rtol=1e-13)
    K_SP, K_SD = pd_type_gains(weights.F, mass, weights.R0 / weights.r0)
    np.testing.assert_allclose(K_SP, omega ** 2 * effective, rtol=1e-10)
    np.testing.assert_allclose(K_SD, 2 * 0.9 * omega * effective, rtol=1e-10)
    np.testing.assert_allclose(weights.position_gain, omega ** 2 * effective, rtol=1e-14)
    np.testing.assert_allclose(weights.velocity_gain, 1.8 * omega * effective, rtol=1e-14)


def test_every_undamped_joint_has_the_asked_frequency_and_damping_ratio():
    """With D_f = 0 the loop's 2N eigenvalues all have |lambda| = omega and
    Re lambda = -zeta omega, whatever the inertias (they span three decades here)."""
    mass, damping = random_arm(5, 4, damped=False)
    weights = arm_weights(mass, damping, bandwidth=0.5, damping_ratio=0.8)
    size = mass.shape[0]
    loop = np.block([[np.zeros((size, size)), np.eye(size)],
                     [-np.linalg.solve(mass, weights.position_gain),
                      -np.linalg.solve(mass, weights.velocity_gain)]])
    eigenvalues = np.linalg.eigvals(loop)
    omega = 2 * math.pi * 0.5
    np.testing.assert_allclose(np.abs(eigenvalues), omega, rtol=1e-6)
    np.testing.assert_allclose(eigenvalues.real, -0.8 * omega, rtol=1e-6)
    assert fastest_mode(mass, np.zeros((size, size)), damping, weights.position_gain,
                        weights.velocity_gain) == pytest.approx(omega, rel=1e-6)


def test_the_finite_horizon_gain_stays_at_f_on_the_nominal_model():
    """F = K_ss: K(tau) = F for every time to go, by the closed form and by integration."""
    mass, damping = random_arm(4, 5)
    weights = arm_weights(mass, damping, bandwidth=1.0)
    A, B = sdc_pair(mass, damping)
    R = weights.r0 * np.linalg.inv(weights.R0)
    scale = np.abs(weights.F).max()
    for tau in (0.0, 0.01, 0.5, 4.0):
        np.testing.assert_allclose(sddre_gain(A, B, weights.Q, R, weights.F, tau), weights.F,
                                   rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(integrate_riccati_ode(A, B, weights.Q, R, weights.F, 0.5),
                               weights.F, rtol=0, atol=1e-8 * scale)


def test_a_damped_joint_settles_at_a_rate_of_omega_over_one_plus_two_zeta_c():
    """One joint, m = 1e-3, d = 2 (the damping dominates): the loop
    m s^2 + (d + K_SD) s + K_SP has its slow root near -omega c / (1 + 2 zeta c),
    c = 1 / (4 zeta), and its fast one at (1 + 2 zeta c) d / m; the closed forms of
    the quadratic."""
    m, d, zeta = 1e-3, 2.0, 0.9
    weights = arm_weights(np.array([[m]]), np.array([[d]]), bandwidth=1.0,
                          damping_ratio=zeta)
    kp, kv = weights.position_gain[0, 0], weights.velocity_gain[0, 0]
    roots = np.sort(np.abs(np.roots([m, d + kv, kp])))
    omega, c = 2 * math.pi, 1 / (4 * zeta)
    assert roots[0] == pytest.approx(omega * c / (1 + 2 * zeta * c), rel=0.02)
    assert roots[1] == pytest.approx((1 + 2 * zeta * c) * d / m, rel=0.02)
    assert fastest_mode(np.array([[m]]), np.zeros((1, 1)), np.array([[d]]),
                        np.array([[kp]]), np.array([[kv]])) == pytest.approx(roots[1],
                                                                              rel=1e-12)
    open_loop = fastest_mode(np.array([[m]]), np.zeros((1, 1)), np.array([[d]]),
                             np.zeros((1, 1)))
    assert open_loop == pytest.approx(d / m, rel=1e-12)


def test_the_effort_bound_gives_the_binding_joint_its_share_of_the_headroom():
    mass, damping = random_arm(4, 6)
    step = np.array([0.3, -0.3, 0.2, 0.3])
    headroom = np.array([0.5, 2.0, np.inf, 1.0])
    omega = effort_bandwidth(mass, damping, step, headroom, 0.9)
    weights = arm_weights(mass, damping, bandwidth=100.0, effort_omega=omega)
    assert weights.omega == omega and weights.limited_by == "effort"
    command = np.abs(weights.position_gain @ step)
    used = command / headroom
    assert used.max() == pytest.approx(EFFORT_SHARE, rel=1e-12)
    assert effort_bandwidth(mass, damping, step, np.full(4, np.inf), 0.9) == math.inf
    assert effort_bandwidth(mass, damping, np.zeros(4), headroom, 0.9) == math.inf
    with pytest.raises(ValueError, match="gravity alone takes a joint's whole effort"):
        effort_bandwidth(mass, damping, step, np.array([0.5, -1.0, 1.0, 1.0]), 0.9)


def test_the_speed_bound_caps_omega_and_says_so():
    mass, damping = random_arm(3, 7)
    assert speed_bound(1e-3, 5e-3) == pytest.approx(200.0)
    assert speed_bound(0.0, 5e-3) == pytest.approx(40.0)
    weights = arm_weights(mass, damping, bandwidth=50.0, max_omega=100.0, effort_omega=200.0)
    assert weights.omega == 100.0 and weights.limited_by == "speed"
    free = arm_weights(mass, damping, bandwidth=2.0, max_omega=100.0, effort_omega=200.0)
    assert free.omega == pytest.approx(4 * math.pi) and free.limited_by is None
    with pytest.raises(ValueError, match="the sample period or tau_d must be > 0"):
        speed_bound(0.0, 0.0)


@pytest.mark.parametrize(("keyword", "value", "message"), [
    ("bandwidth", 0.0, "bandwidth must be finite and > 0 Hz"),
    ("bandwidth", math.nan, "bandwidth must be finite and > 0 Hz"),
    ("damping_ratio", 0.7, r"damping_ratio must be >= 1/sqrt\(2\)"),
    ("r0", 1.0, r"r0 must be > 1"),
])
def test_bad_settings_are_refused_by_name(keyword, value, message):
    mass, damping = random_arm(3, 8)
    settings = {"bandwidth": 1.0, "damping_ratio": 0.9, "r0": 1.1, keyword: value}
    with pytest.raises(ValueError, match=message):
        arm_weights(mass, damping, **settings)


def test_a_bad_mass_matrix_or_damping_is_refused_by_name():
    mass, damping = random_arm(3, 9)
    with pytest.raises(ValueError, match="mean_mass"):
        arm_weights(-mass, damping, 1.0)
    with pytest.raises(ValueError, match="damping"):
        arm_weights(mass, -np.eye(3), 1.0)
    with pytest.raises(ValueError, match="damping"):
        arm_weights(mass, np.eye(2), 1.0)


def test_mass_along_path_is_the_mean_over_the_poses():
    poses = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, -1.0]])

    def mass_matrix(q):
        return np.array([[1.0 + q[0], q[1]], [0.0, 2.0]])

    mean = mass_along_path(mass_matrix, poses)
    expected = np.array([[3.0, 0.5], [0.5, 2.0]])  # mean [[3, 1], [0, 2]], symmetrised
    np.testing.assert_allclose(mean, expected, rtol=1e-15)
    np.testing.assert_allclose(mass_along_path(mass_matrix, poses[0]),
                               [[1.0, 0.5], [0.5, 2.0]], rtol=1e-15)


def test_the_modes_condition_hardly_depends_on_the_states_scaling():
    """The arm of the sized weights whose inertias span four decades: its plain cond_F(V1)
    is above the eigenvector form's limit, the row-scaled one is not; a diagonal scaling of
    the state moves the plain one by more than 12x and the row-scaled one by less (row
    equilibration is within sqrt(2N) of the best diagonal scaling, van der Sluis); the
    eigenvector form is taken and matches the integration of [E5]."""
    mass, damping = random_arm(6, 10, damped=False, decades=4.0)
    weights = arm_weights(mass, damping, bandwidth=2.0)
    A, B = sdc_pair(mass, damping)
    R = weights.r0 * np.linalg.inv(weights.R0)

    def conditions(T):
        Ti = np.linalg.inv(T)
        A_s, B_s, Q_s = T @ A @ Ti, T @ B, Ti.T @ weights.Q @ Ti
        S = B_s @ np.linalg.solve(R, B_s.T)
        eigenvalues, vectors = np.linalg.eig(np.block([[A_s, -S], [-Q_s, -A_s.T]]))
        modes = vectors[:12, eigenvalues.real < 0]
        return np.linalg.cond(modes, "fro"), modes_condition(modes, np.linalg.inv(modes))

    plain, scaled = conditions(np.eye(12))
    assert plain > 2e3 > scaled
    rng = np.random.default_rng(11)
    for _ in range(5):
        plain_rescaled, rescaled = conditions(np.diag(10.0 ** rng.uniform(-2, 2, 12)))
        assert max(plain_rescaled / plain, plain / plain_rescaled) > 12
        assert max(rescaled / scaled, scaled / rescaled) < 12  # sqrt(2N) x sqrt(2N)
    solution = solve_frozen_riccati(A, B, weights.Q, R)
    assert solution.form is RiccatiForm.EIGENVECTOR
    F = 0.5 * weights.F
    reference = integrate_riccati_ode(A, B, weights.Q, R, F, 0.05)
    np.testing.assert_allclose(solution.gain(F, 0.05), reference, rtol=0,
                               atol=1e-9 * np.abs(reference).max())


def test_the_edges_of_the_settings_and_bounds():
    """The audit's survivors: zeta = 1/sqrt(2) exactly is accepted (Q22 >= 0 there), the
    default r0 is 1.1, a tie of the two caps is put down to the effort, a joint whose
    headroom is exactly zero is refused, an empty path is refused, and a zero step or an
    unlimited joint gives no bound without a division by zero."""
    mass, damping = random_arm(3, 12)
    edge = arm_weights(mass, damping, bandwidth=1.0, damping_ratio=1.0 / math.sqrt(2.0))
    assert np.linalg.eigvalsh(edge.Q).min() >= -1e-9 * np.abs(edge.Q).max()
    assert arm_weights(mass, damping, bandwidth=1.0).r0 == 1.1
    tie = arm_weights(mass, damping, bandwidth=10.0, max_omega=5.0, effort_omega=5.0)
    assert tie.omega == 5.0 and tie.limited_by == "effort"
    step = np.array([0.3, 0.3, 0.3])
    with pytest.raises(ValueError, match="gravity alone takes a joint's whole effort"):
        effort_bandwidth(mass, damping, step, np.array([1.0, 0.0, 1.0]), 0.9)
    with pytest.raises(ValueError, match="at least one pose"):
        mass_along_path(lambda q: mass, np.empty((0, 3)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert effort_bandwidth(mass, damping, np.zeros(3), np.ones(3), 0.9) == math.inf
        assert effort_bandwidth(mass, damping, step, np.full(3, np.inf), 0.9) == math.inf
