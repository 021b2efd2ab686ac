"""PD-type symmetric gains [E15] and the untransformed SDDRE gains [E12-E14].

The scaling-factor law [E16], [E34] that sets r in R^-1 = R0 / r is drake_sdre.control.scaling_law.

Notation (docs/method.md §§3-5): K = [[K11, K12], [K12^T, K22]] is the Riccati gain in
N x N blocks, M the mass matrix, R^-1 = R0 / r the inverse input weight,
G = K12 M^-1 and H = K22 M^-1. Pure numerics: nothing here builds a Drake system.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from drake_sdre.core import _validation

__all__ = [
    "lyapunov_function",
    "pd_type_gains",
    "position_factor",
    "spectral_norm",
    "symmetric_gain",
    "symmetric_pd_gains",
    "top_singular_triple",
    "untransformed_gains",
]


def _riccati_blocks(K, M) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    size = _validation.square_size("M", M)
    M = _validation.as_matrix("M", M, size)
    K = _validation.as_matrix("K", K, 2 * size)
    return K[:size, size:], K[size:, size:], M, size


def position_factor(K, M) -> np.ndarray:
    """Returns G = K12 M^-1 (N x N) for a 2N x 2N Riccati gain K and mass matrix M."""
    K12, _, M, _ = _riccati_blocks(K, M)
    return np.linalg.solve(M, K12.T).T


def spectral_norm(matrix: np.ndarray) -> float:
    """||matrix||_2, the largest singular value (LAPACK dgesdd, as numpy's norm, without
    its Python overhead)."""
    singular_values, info = lapack.dgesdd(matrix, compute_uv=0)[1::2]
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD did not converge (dgesdd info {info})")
    return float(singular_values[0])


def top_singular_triple(matrix: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(sigma_1, u_1, v_1) of ``matrix``: its 2-norm and top singular vectors (LAPACK
    dgesdd)."""
    left, singular_values, right_t, info = lapack.dgesdd(matrix)
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD did not converge (dgesdd info {info})")
    return float(singular_values[0]), left[:, 0], right_t[0, :]


def symmetric_gain(factor: np.ndarray, R_inv: np.ndarray,
                   norm: float | None = None) -> np.ndarray:
    """Returns factor R^-1 factor^T / ||factor||_2 [E15], and 0 for factor = 0 (its limit).

    Args:
        factor: G or H (N x N).
        R_inv: R^-1 (N x N).
        norm: ||factor||_2 if the caller has it already (computed otherwise).
    """
    if norm is None:
        norm = spectral_norm(factor)
    if norm == 0.0:
        return np.zeros_like(R_inv)
    gain = factor @ R_inv @ factor.T / norm
    return 0.5 * (gain + gain.T)


def pd_type_gains(K, M, R_inv) -> tuple[np.ndarray, np.ndarray]:
    """Returns the PD-type symmetric gains (K_SP, K_SD) of [E15].

    K_SP = G R^-1 G^T / ||G||_2 and K_SD = H R^-1 H^T / ||H||_2 with G = K12 M^-1 and
    H = K22 M^-1; a zero factor gives a zero gain (the limit of the formula).

    Args:
        K: the 2N x 2N Riccati gain.
        M: the N x N mass matrix.
        R_inv: the N x N inverse input weight R^-1 = R0 / r.

    Returns:
        (K_SP, K_SD), each N x N and exactly symmetric.
    """
    _, _, M, size = _riccati_blocks(K, M)
    M = _validation.positive_definite("M", M)
    R_inv = _validation.as_matrix("R_inv", R_inv, size)
    with np.errstate(all="ignore"):
        gains = symmetric_pd_gains(K, np.linalg.inv(M), R_inv)
    if not all(np.all(np.isfinite(gain)) for gain in gains):
        raise ValueError("the PD-type gains overflow: K, M or R_inv is too large or too "
                         "close to singular")
    return gains


def symmetric_pd_gains(K: np.ndarray, mass_inverse: np.ndarray,
                       R_inv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[E15] from M^-1 instead of M, without checks (for callers that checked already).

    Args:
        K: the 2N x 2N Riccati gain.
        mass_inverse: M^-1 (N x N).
        R_inv: R^-1 = R0 / r (N x N).

    Returns:
        (K_SP, K_SD).
    """
    size = mass_inverse.shape[0]
    return (symmetric_gain(K[:size, size:] @ mass_inverse, R_inv),
            symmetric_gain(K[size:, size:] @ mass_inverse, R_inv))


def untransformed_gains(K, M, R_inv) -> tuple[np.ndarray, np.ndarray]:
    """Returns the plain SDDRE gains X1 = R^-1 M^-1 K12^T, X2 = R^-1 M^-1 K22 [E12-E14].

    The feedback u = -X1 e - X2 e' equals -R^-1 B^T K x for the SDC pair of [E7].
    """
    K12, K22, M, size = _riccati_blocks(K, M)
    R_inv = _validation.as_matrix("R_inv", R_inv, size)
    return R_inv @ np.linalg.solve(M, K12.T), R_inv @ np.linalg.solve(M, K22)


def lyapunov_function(e, e_dot, M, K_SP, *, validate: bool = True) -> float:
    """Returns V = (e'^T M e' + e^T K_SP e) / 2 [E18, E27].

    ``validate`` False skips the shape checks (for vectors and matrices already checked).
    """
    if validate:
        size = _validation.square_size("M", M)
        e = _validation.as_vector("e", e, size)
        e_dot = _validation.as_vector("e_dot", e_dot, size)
    return 0.5 * float(e_dot @ M @ e_dot + e @ K_SP @ e)


