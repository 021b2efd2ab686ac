"""Frozen-matrix Riccati gains of the SDRE [E4] and the SDDRE [E5].

At each evaluation the state-dependent coefficient matrices A(x), B(x) are frozen.
The infinite-horizon gain K_ss is the stabilizing solution of the algebraic Riccati
equation [E4] (Drake's C++ solver). The finite-horizon gain solves the differential
Riccati equation [E5] backwards from K(t_f) = F; with frozen matrices it has the closed
form of docs/method.md §3, which never inverts F - K_ss:

    A_cl = A - S K_ss,   A_cl D + D A_cl^T = S,   S = B R^-1 B^T,
    Phi = exp(A_cl tau),  W = Phi D Phi^T - D,   P0 = F - K_ss,
    K(tau) = K_ss + Phi^T P0 (I + W P0)^-1 Phi.

Pure numerics: nothing here builds a Drake system.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from pydrake.math import ContinuousAlgebraicRiccatiEquation, RealContinuousLyapunovEquation

from drake_sdre import _validation
from drake_sdre.errors import RiccatiError

__all__ = [
    "FrozenRiccati",
    "RiccatiError",
    "care",
    "check_final_weight",
    "integrate_riccati_ode",
    "sddre_gain",
    "solve_frozen_riccati",
]


@dataclass(frozen=True)
class FrozenRiccati:
    """The Riccati solution for one frozen pair (A, B); evaluates K(tau) for any tau.

    Attributes:
        steady_state: K_ss, the stabilizing solution of [E4].
        closed_loop: A_cl = A - B R^-1 B^T K_ss (Hurwitz).
        input_coupling: S = B R^-1 B^T.
        lyapunov: D, the solution of A_cl D + D A_cl^T = S.
    """

    steady_state: np.ndarray
    closed_loop: np.ndarray
    input_coupling: np.ndarray
    lyapunov: np.ndarray

    def gain(self, final_weight: np.ndarray, time_to_go: float) -> np.ndarray:
        """Returns the SDDRE gain K at ``time_to_go`` [E5], exactly symmetric.

        Args:
            final_weight: F, assumed already checked (symmetric PSD, right size).
            time_to_go: tau = t_f - t; negative values are clipped to 0, ``inf`` gives K_ss.

        Returns:
            K(tau), 2N x 2N.
        """
        if math.isnan(time_to_go):
            raise ValueError("time_to_go is NaN")
        if math.isinf(time_to_go) and time_to_go > 0:
            return self.steady_state.copy()
        tau = max(float(time_to_go), 0.0)
        transition = scipy.linalg.expm(self.closed_loop * tau)
        gramian = transition @ self.lyapunov @ transition.T - self.lyapunov
        offset = final_weight - self.steady_state
        size = offset.shape[0]
        middle = np.linalg.solve(np.eye(size) + gramian @ offset, transition)
        gain = self.steady_state + transition.T @ offset @ middle
        gain = 0.5 * (gain + gain.T)
        if not np.all(np.isfinite(gain)):
            raise RiccatiError(f"the SDDRE gain is not finite at time_to_go = {tau}")
        return gain


def _check_problem(A, B, Q, R) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = _validation.square_size("A", A)
    A = _validation.as_matrix("A", A, n)
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != n or B.shape[1] == 0:
        raise ValueError(f"B must be {n}xm with m >= 1 (A is {n}x{n}), got shape {B.shape}")
    B = _validation.as_matrix("B", B, n, B.shape[1])
    Q = _validation.positive_semidefinite("Q", _validation.as_matrix("Q", Q, n))
    m = B.shape[1]
    R = _validation.positive_definite("R", _validation.as_matrix("R", R, m))
    return A, B, Q, R


def check_final_weight(F, size: int) -> np.ndarray:
    """Returns F symmetrized after checking it is a size x size symmetric PSD matrix."""
    return _validation.positive_semidefinite("F", _validation.as_matrix("F", F, size))


def solve_frozen_riccati(A, B, Q, R, *, validate: bool = True,
                         R_inverse: np.ndarray | None = None) -> FrozenRiccati:
    """Solves [E4] for a frozen pair and prepares the closed form of [E5].

    Args:
        A: n x n state matrix.
        B: n x m input matrix.
        Q: n x n state weight, symmetric positive semidefinite.
        R: m x m input weight, symmetric positive definite.
        validate: check shapes, symmetry and definiteness first (skip only for inputs
            already checked, e.g. weights validated once at construction).
        R_inverse: R^-1 if the caller has it already (it is computed otherwise).

    Returns:
        The FrozenRiccati solution.

    Raises:
        ValueError: bad shapes, non-symmetric or indefinite Q, R not positive definite.
        RiccatiError: (A, B) not stabilizable, (Q, A) not detectable, or non-finite input.
    """
    if validate:
        A, B, Q, R = _check_problem(A, B, Q, R)
    elif not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise RiccatiError("the frozen SDC matrices A, B have a non-finite entry")
    try:
        steady_state = ContinuousAlgebraicRiccatiEquation(A, B, Q, R)
    except RuntimeError as error:
        raise RiccatiError(
            f"no stabilizing solution of the algebraic Riccati equation: {error}") from None
    steady_state = 0.5 * (steady_state + steady_state.T)
    input_coupling = (B @ np.linalg.solve(R, B.T) if R_inverse is None
                      else B @ R_inverse @ B.T)
    input_coupling = 0.5 * (input_coupling + input_coupling.T)
    closed_loop = A - input_coupling @ steady_state
    # Drake solves X^T-form equations: A'^T X + X A' + Q' = 0 with A' = A_cl^T, Q' = -S.
    lyapunov = RealContinuousLyapunovEquation(closed_loop.T, -input_coupling)
    lyapunov = 0.5 * (lyapunov + lyapunov.T)
    return FrozenRiccati(steady_state, closed_loop, input_coupling, lyapunov)


def care(A, B, Q, R) -> np.ndarray:
    """Returns K_ss, the stabilizing solution of A^T K + K A - K B R^-1 B^T K + Q = 0 [E4].

    Args:
        A: n x n state matrix.
        B: n x m input matrix.
        Q: n x n symmetric positive semidefinite state weight.
        R: m x m symmetric positive definite input weight.

    Returns:
        K_ss, n x n, exactly symmetric.

    Raises:
        ValueError: bad shapes or weights.
        RiccatiError: no stabilizing solution.
    """
    return solve_frozen_riccati(A, B, Q, R).steady_state


def sddre_gain(A, B, Q, R, F, time_to_go: float) -> np.ndarray:
    """Returns the SDDRE gain K(tau) of -K' = A^T K + K A - K S K + Q, K(t_f) = F [E5].

    Args:
        A: n x n state matrix (frozen).
        B: n x m input matrix (frozen).
        Q: n x n symmetric positive semidefinite state weight.
        R: m x m symmetric positive definite input weight.
        F: n x n symmetric positive semidefinite final-time weight.
        time_to_go: tau = t_f - t; ``inf`` gives K_ss, negative values are clipped to 0.

    Returns:
        K(tau), n x n, exactly symmetric.

    Raises:
        ValueError: bad shapes or weights, or a NaN time_to_go.
        RiccatiError: no stabilizing solution of [E4].
    """
    solution = solve_frozen_riccati(A, B, Q, R)
    final_weight = check_final_weight(F, solution.steady_state.shape[0])
    return solution.gain(final_weight, float(time_to_go))


def integrate_riccati_ode(A, B, Q, R, F, time_to_go: float, rtol: float = 1e-13) -> np.ndarray:
    """Reference K(tau) by numerical integration of [E5] (slow; for checks, not control).

    Integrates dK/dtau = A^T K + K A - K S K + Q from K(0) = F over tau in [0, time_to_go]
    with scipy's DOP853, independently of the closed form used by ``sddre_gain``.

    Args:
        A, B, Q, R, F: as for ``sddre_gain``.
        time_to_go: tau >= 0 (finite).
        rtol: the integrator's relative tolerance (the absolute one is rtol * max|F|).

    Returns:
        K(tau), n x n.
    """
    from scipy.integrate import solve_ivp

    A, B, Q, R = _check_problem(A, B, Q, R)
    F = check_final_weight(F, A.shape[0])
    if not (math.isfinite(time_to_go) and time_to_go >= 0):
        raise ValueError(f"time_to_go must be finite and >= 0, got {time_to_go}")
    if time_to_go == 0.0:
        return F
    n = A.shape[0]
    S = B @ np.linalg.solve(R, B.T)

    def rate(_, flat):
        K = flat.reshape(n, n)
        return (A.T @ K + K @ A - K @ S @ K + Q).ravel()

    solution = solve_ivp(rate, (0.0, time_to_go), F.ravel(), method="DOP853", rtol=rtol,
                         atol=rtol * max(1.0, float(np.abs(F).max())))
    if not solution.success:
        raise RiccatiError(f"the reference integration failed: {solution.message}")
    return solution.y[:, -1].reshape(n, n)
