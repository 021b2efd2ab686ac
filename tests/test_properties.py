"""Property tests (hypothesis) of the numerics on random SPD inputs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_sdre.control.gains import pd_type_gains, spectral_norm
from drake_sdre.control.riccati import care, sddre_gain
from drake_sdre.control.scaling_law import scaling_terms

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def spd(rng, n, floor=0.1):
    L = rng.standard_normal((n, n))
    return L @ L.T + floor * np.eye(n)


def problem(seed, n=4, m=2):
    rng = np.random.default_rng(seed)
    return (rng.standard_normal((n, n)), rng.standard_normal((n, m)), spd(rng, n),
            spd(rng, m, 0.5), rng)


@settings(max_examples=40, deadline=None)
@given(SEEDS)
def test_care_solves_its_equation(seed):
    A, B, Q, R, _ = problem(seed)
    K = care(A, B, Q, R)
    S = B @ np.linalg.solve(R, B.T)
    assert np.abs(A.T @ K + K @ A - K @ S @ K + Q).max() <= 1e-7 * max(1.0, np.abs(K).max())
    assert np.linalg.eigvalsh(K)[0] > 0  # Q > 0: the stabilizing solution is PD


@settings(max_examples=40, deadline=None)
@given(SEEDS, st.floats(min_value=0.0, max_value=20.0))
def test_sddre_gain_is_monotone_in_the_final_weight(seed, tau):
    """Riccati comparison: F >= K_ss gives K(tau) >= K_ss, and F1 >= F2 gives
    K(tau; F1) >= K(tau; F2)."""
    A, B, Q, R, rng = problem(seed)
    K_ss = care(A, B, Q, R)
    F2 = K_ss + spd(rng, 4, 0.0)
    F1 = F2 + spd(rng, 4, 0.0)
    K1, K2 = sddre_gain(A, B, Q, R, F1, tau), sddre_gain(A, B, Q, R, F2, tau)
    scale = max(1.0, np.abs(F1).max())
    assert np.array_equal(K2, K2.T)
    assert np.linalg.eigvalsh(K2 - K_ss)[0] >= -1e-8 * scale
    assert np.linalg.eigvalsh(K1 - K2)[0] >= -1e-8 * scale


@settings(max_examples=40, deadline=None)
@given(SEEDS, st.floats(min_value=0.0, max_value=20.0))
def test_sddre_gain_is_positive_semidefinite_for_any_psd_final_weight(seed, tau):
    A, B, Q, R, rng = problem(seed)
    F = spd(rng, 4, 0.0) * rng.uniform(0, 2)
    K = sddre_gain(A, B, Q, R, F, tau)
    assert np.linalg.eigvalsh(K)[0] >= -1e-8 * max(1.0, np.abs(K).max())


@settings(max_examples=60, deadline=None)
@given(SEEDS, st.integers(min_value=1, max_value=7))
def test_pd_type_gains_are_symmetric_psd_and_bounded(seed, n):
    rng = np.random.default_rng(seed)
    M, K, R_inv = spd(rng, n), spd(rng, 2 * n), spd(rng, n)
    K_SP, K_SD = pd_type_gains(K, M, R_inv)
    G = K[:n, n:] @ np.linalg.inv(M)
    for gain in (K_SP, K_SD):
        np.testing.assert_array_equal(gain, gain.T)
        assert np.linalg.eigvalsh(gain)[0] >= -1e-10 * max(1.0, np.abs(gain).max())
    # ||G R^-1 G^T|| / ||G|| <= ||R^-1|| ||G||
    assert spectral_norm(K_SP) <= spectral_norm(R_inv) * spectral_norm(G) * (1 + 1e-10)


@settings(max_examples=60, deadline=None)
@given(SEEDS)
def test_spectral_norm_and_gamma_match_numpy(seed):
    rng = np.random.default_rng(seed)
    G = rng.standard_normal((3, 3))
    assert spectral_norm(G) == np.linalg.norm(G, 2) or abs(
        spectral_norm(G) - np.linalg.norm(G, 2)) <= 1e-13 * np.linalg.norm(G, 2)
    terms = scaling_terms(G, rng.standard_normal((3, 3)), spd(rng, 3))
    assert np.linalg.eigvalsh(terms.beta)[0] >= -1e-12 * np.abs(terms.beta).max()
