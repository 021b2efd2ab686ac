"""Thin LAPACK calls for the small dense matrices of the controller's hot path.

At the sizes here (N x N and 2N x 2N, N <= 7) numpy.linalg's wrappers cost two to three
times the factorization itself; these call scipy's LAPACK directly and check ``info``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["inverse", "solve", "symmetric_eigenvalues"]


def _check(info: int, routine: str) -> None:
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK {routine} failed (info {info})")


def solve(matrix: np.ndarray, right_hand_side: np.ndarray) -> np.ndarray:
    """matrix^-1 right_hand_side (LU with partial pivoting, real)."""
    _, _, solution, info = lapack.dgesv(matrix, right_hand_side)
    _check(info, "dgesv")
    return solution


def inverse(matrix: np.ndarray) -> np.ndarray:
    """matrix^-1, real or complex (LU with partial pivoting)."""
    if np.iscomplexobj(matrix):
        factor, pivots, info = lapack.zgetrf(matrix)
        _check(info, "zgetrf")
        result, info = lapack.zgetri(factor, pivots)
        _check(info, "zgetri")
    else:
        factor, pivots, info = lapack.dgetrf(matrix)
        _check(info, "dgetrf")
        result, info = lapack.dgetri(factor, pivots)
        _check(info, "dgetri")
    return result


def symmetric_eigenvalues(matrix: np.ndarray) -> np.ndarray:
    """The eigenvalues of a symmetric matrix, ascending (its lower triangle is read)."""
    eigenvalues, _, info = lapack.dsyev(matrix, compute_v=0, lower=1)
    _check(info, "dsyev")
    return eigenvalues

