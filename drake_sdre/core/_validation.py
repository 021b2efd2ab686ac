"""Checks on user-supplied arrays, shared by the numerics modules.

Each check raises ``ValueError`` with a message that names the argument and the
problem, so that bad input is reported where it enters the library.
"""

from __future__ import annotations

import enum

import numpy as np

_SYMMETRY_RTOL = 1e-9
_DEFINITENESS_RTOL = 1e-10


def as_vector(name: str, value, size: int) -> np.ndarray:
    """Returns ``value`` as a finite float vector of length ``size``.

    Args:
        name: the argument's name, for the error message.
        value: anything ``np.asarray`` accepts.
        size: the required length.

    Returns:
        A 1-D float64 array.
    """
    vector = np.asarray(value, dtype=float)
    if vector.ndim != 1 or vector.shape[0] != size:
        raise ValueError(f"{name} must be a vector of {size} entries, got shape {vector.shape}")
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"{name} has a non-finite entry: {vector}")
    return vector


def as_matrix(name: str, value, rows: int, cols: int | None = None) -> np.ndarray:
    """Returns ``value`` as a finite float matrix of shape (rows, cols).

    Args:
        name: the argument's name, for the error message.
        value: anything ``np.asarray`` accepts.
        rows: the required number of rows.
        cols: the required number of columns (``rows`` if None).

    Returns:
        A 2-D float64 array.
    """
    cols = rows if cols is None else cols
    matrix = np.asarray(value, dtype=float)
    if matrix.shape != (rows, cols):
        raise ValueError(f"{name} must be {rows}x{cols}, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name} has a non-finite entry")
    return matrix


def square_size(name: str, value) -> int:
    """Returns n for an n x n array, or raises naming ``name``."""
    shape = np.shape(value)
    if len(shape) != 2 or shape[0] != shape[1] or shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty square matrix, got shape {shape}")
    return shape[0]


def symmetric(name: str, matrix: np.ndarray) -> np.ndarray:
    """Returns the exactly symmetric part of ``matrix`` after checking it is symmetric.

    Args:
        name: the argument's name, for the error message.
        matrix: a square float matrix.

    Returns:
        ``(matrix + matrix.T) / 2``.
    """
    scale = max(1.0, float(np.max(np.abs(matrix))))
    asymmetry = float(np.max(np.abs(matrix - matrix.T)))
    if asymmetry > _SYMMETRY_RTOL * scale:
        raise ValueError(f"{name} must be symmetric; max |{name} - {name}^T| = {asymmetry:.3g}")
    return 0.5 * (matrix + matrix.T)


def positive_semidefinite(name: str, matrix: np.ndarray) -> np.ndarray:
    """Checks that ``matrix`` is symmetric positive semidefinite; returns it symmetrized."""
    matrix = symmetric(name, matrix)
    smallest = float(np.linalg.eigvalsh(matrix)[0])
    scale = max(1.0, float(np.max(np.abs(matrix))))
    if not smallest >= -_DEFINITENESS_RTOL * scale:  # NaN (an overflow) fails too
        raise ValueError(
            f"{name} must be positive semidefinite; its smallest eigenvalue is {smallest:.3g}"
        )
    return matrix


def positive_definite(name: str, matrix: np.ndarray) -> np.ndarray:
    """Checks that ``matrix`` is symmetric positive definite; returns it symmetrized."""
    matrix = symmetric(name, matrix)
    smallest = float(np.linalg.eigvalsh(matrix)[0])
    scale = max(1.0, float(np.max(np.abs(matrix))))
    if not smallest > _DEFINITENESS_RTOL * scale:  # NaN (an overflow) fails too
        raise ValueError(
            f"{name} must be positive definite; its smallest eigenvalue is {smallest:.3g}"
        )
    return matrix


def choice(name: str, kind: type[enum.Enum], value):
    """``value`` as a member of the enum ``kind``; ValueError listing the choices otherwise."""
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(str(member.value) for member in kind)
        raise ValueError(f"{name} must be one of {allowed}; got {value!r}") from None
