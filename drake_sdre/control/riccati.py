"""Frozen-matrix Riccati gains of the SDRE [E4] and the SDDRE [E5].

At each evaluation the state-dependent coefficient matrices A(x), B(x) are frozen.
The infinite-horizon gain K_ss is the stabilizing solution of the algebraic Riccati
equation [E4]. The finite-horizon gain solves the differential Riccati equation [E5]
backwards from K(t_f) = F; with frozen matrices it has the closed form of
docs/method.md §3, which never inverts F - K_ss:

    A_cl = A - S K_ss,   A_cl D + D A_cl^T = S,   S = B R^-1 B^T,
    Phi = exp(A_cl tau),  W = Phi D Phi^T - D,   P0 = F - K_ss,
    K(tau) = K_ss + Phi^T P0 (I + W P0)^-1 Phi.

Two forms compute its ingredients (RiccatiForm, docs/method.md §3):

- EIGENVECTOR (the default): one eigendecomposition of the Hamiltonian
  [[A, -S], [-Q, -A^T]]. Its stable invariant subspace [V1; V2] gives K_ss = V2 V1^-1,
  and A_cl V1 = V1 Lambda, so Phi = V1 e^(Lambda tau) V1^-1 and, with
  S~ = V1^-1 S V1^-H, W = V1 W~ V1^H, W~_ij = S~_ij (e^(z_ij tau) - 1) / z_ij,
  z_ij = lambda_i + conj(lambda_j) (Re z_ij < 0, so z_ij is never 0).
- ROBUST: Drake's CARE solver, its Lyapunov solver for D and a matrix exponential.

The eigenvector form falls back to the robust one when V1 is ill-conditioned
(cond_F(V1) of its rows scaled to unit norm > MODAL_CONDITION_LIMIT: a defective or nearly
defective closed loop, an unstabilizable pair) or when fewer than n Hamiltonian
eigenvalues have Re lambda < -IMAGINARY_AXIS_MARGIN max|H_ij| (eigenvalues on or near the
imaginary axis: no stabilizing solution, or a nearly singular one); the robust form then
solves, or raises the RiccatiError.

Pure numerics: nothing here builds a Drake system.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from pydrake.math import ContinuousAlgebraicRiccatiEquation, RealContinuousLyapunovEquation

from drake_sdre.core import _lapack, _validation
from drake_sdre.core.errors import RiccatiError

__all__ = [
    "IMAGINARY_AXIS_MARGIN",
    "MODAL_CONDITION_LIMIT",
    "FrozenRiccati",
    "ModalRiccati",
    "RiccatiError",
    "RiccatiForm",
    "care",
    "check_final_weight",
    "integrate_riccati_ode",
    "modes_condition",
    "sddre_gain",
    "solve_frozen_riccati",
]

MODAL_CONDITION_LIMIT = 2e3
"""The largest cond_F(V1), rows scaled to unit norm (``modes_condition``), the eigenvector
form accepts. Near a defective closed loop the
rounding of Phi and W grows like cond^2 (a double integrator with a near-double pole:
1.4e-11 relative at cond_F 1.3e3, 1.4e-10 at 4e3); 2e3 keeps K(tau) within ~5e-11. Seen
on the scenarios' trials: below 3e2 (3-DoF regulation), 99 % below 1e3 (7-DoF
regulation), 99 % below 2.2e3 (3-DoF tracking)."""

IMAGINARY_AXIS_MARGIN = 1e-9
"""Hamiltonian eigenvalues with |Re lambda| <= this * max|H_ij| count as on the imaginary
axis. The spectrum is symmetric about that axis, so n stable eigenvalues beyond the margin
leave none on it."""


class RiccatiForm(enum.StrEnum):
    """How the frozen Riccati solution is computed (docs/method.md §3)."""

    EIGENVECTOR = "eigenvector"  # one Hamiltonian eigendecomposition (the default)
    ROBUST = "robust"  # Drake's CARE and Lyapunov solvers and expm


def _checked_time_to_go(time_to_go: float) -> float:
    """tau clipped at 0; NaN refused (inf passes through)."""
    if math.isnan(time_to_go):
        raise ValueError("time_to_go is NaN")
    return max(float(time_to_go), 0.0)


def _finite_horizon_gain(steady_state: np.ndarray, transition: np.ndarray,
                         gramian: np.ndarray, final_weight: np.ndarray,
                         tau: float) -> np.ndarray:
    """K(tau) = K_ss + Phi^T P0 (I + W P0)^-1 Phi, exactly symmetric."""
    offset = final_weight - steady_state
    size = offset.shape[0]
    middle = _lapack.solve(np.eye(size) + gramian @ offset, transition)
    gain = steady_state + transition.T @ offset @ middle
    gain = 0.5 * (gain + gain.T)
    if not np.isfinite(gain).all():
        raise RiccatiError(f"the SDDRE gain is not finite at time_to_go = {tau}")
    return gain


class _FrozenSolution:
    """K(tau) of [E5] from a solution's Phi(tau) and W(tau) (the forms differ only there)."""

    steady_state: np.ndarray

    def _transition_and_gramian(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def gain(self, final_weight: np.ndarray, time_to_go: float) -> np.ndarray:
        """Returns the SDDRE gain K at ``time_to_go`` [E5], exactly symmetric.

        Args:
            final_weight: F, assumed already checked (symmetric PSD, right size).
            time_to_go: tau = t_f - t; negative values are clipped to 0 (where K = F
                exactly), ``inf`` gives K_ss.

        Returns:
            K(tau), 2N x 2N.
        """
        tau = _checked_time_to_go(time_to_go)
        if tau == 0.0 or math.isinf(tau):
            return (final_weight if tau == 0.0 else self.steady_state).copy()
        transition, gramian = self._transition_and_gramian(tau)
        return _finite_horizon_gain(self.steady_state, transition, gramian, final_weight, tau)


@dataclass(frozen=True)
class FrozenRiccati(_FrozenSolution):
    """The robust-form Riccati solution for one frozen pair (A, B); K(tau) for any tau.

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
    form = RiccatiForm.ROBUST

    def _transition_and_gramian(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        transition = scipy.linalg.expm(self.closed_loop * tau)
        return transition, transition @ self.lyapunov @ transition.T - self.lyapunov


@dataclass(frozen=True)
class ModalRiccati(_FrozenSolution):
    """The eigenvector-form Riccati solution for one frozen pair; K(tau) for any tau.

    Attributes:
        steady_state: K_ss = V2 V1^-1, the stabilizing solution of [E4].
        eigenvalues: Lambda, the closed-loop eigenvalues (n, complex, Re < 0).
        modes: V1, the closed-loop eigenvectors, A_cl V1 = V1 Lambda (n x n, complex).
        modes_inverse: V1^-1.
        modal_coupling: S~ = V1^-1 S V1^-H.
        pair_sums: z_ij = lambda_i + conj(lambda_j).
    """

    steady_state: np.ndarray
    eigenvalues: np.ndarray
    modes: np.ndarray
    modes_inverse: np.ndarray
    modal_coupling: np.ndarray
    pair_sums: np.ndarray
    form = RiccatiForm.EIGENVECTOR

    def _transition_and_gramian(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        transition = ((self.modes * np.exp(self.eigenvalues * tau)) @ self.modes_inverse).real
        modal_gramian = self.modal_coupling * (np.expm1(self.pair_sums * tau) / self.pair_sums)
        return transition, (self.modes @ modal_gramian @ self.modes.conj().T).real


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


def _modal_solution(A: np.ndarray, Q: np.ndarray,
                    input_coupling: np.ndarray) -> ModalRiccati | None:
    """The eigenvector form, or None where it is not reliable (see the module's notes)."""
    n = A.shape[0]
    hamiltonian = np.empty((2 * n, 2 * n))
    hamiltonian[:n, :n] = A
    hamiltonian[:n, n:] = -input_coupling
    hamiltonian[n:, :n] = -Q
    hamiltonian[n:, n:] = -A.T
    try:
        eigenvalues, vectors = np.linalg.eig(hamiltonian)
    except np.linalg.LinAlgError:
        return None
    stable = eigenvalues.real < -IMAGINARY_AXIS_MARGIN * np.abs(hamiltonian).max()
    if np.count_nonzero(stable) != n:
        return None
    eigenvalues = eigenvalues[stable]
    modes = vectors[:n, stable]
    try:
        modes_inverse = _lapack.inverse(modes)
    except np.linalg.LinAlgError:
        return None
    if not modes_condition(modes, modes_inverse) <= MODAL_CONDITION_LIMIT:
        return None
    steady_state = (vectors[n:, stable] @ modes_inverse).real
    steady_state = 0.5 * (steady_state + steady_state.T)
    modal_coupling = modes_inverse @ input_coupling @ modes_inverse.conj().T
    pair_sums = eigenvalues[:, None] + eigenvalues.conj()
    return ModalRiccati(steady_state, eigenvalues, modes, modes_inverse, modal_coupling,
                        pair_sums)


def modes_condition(modes: np.ndarray, modes_inverse: np.ndarray) -> float:
    """cond_F of V1 with its rows scaled to unit norm, ||D V1||_F ||V1^-1 D^-1||_F with
    D = diag(1 / ||row_i V1||). Row equilibration is within sqrt(n) of the best diagonal
    scaling of the state (van der Sluis), so this hardly depends on the state's units,
    while cond_F(V1) does: a 7-DoF arm whose inertias span 1e-4 to 0.5 kg m^2 has
    cond_F(V1) ~ 1e4 and ~1e2 scaled, its eigenvector-form gains within 1e-12 of the
    integration of [E5]."""
    row_norms = np.sqrt(np.sum(np.abs(modes) ** 2, axis=1))
    scaled_inverse = modes_inverse * row_norms[None, :]
    return math.sqrt(modes.shape[0] * np.vdot(scaled_inverse, scaled_inverse).real)


def _robust_solution(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                     input_coupling: np.ndarray) -> FrozenRiccati:
    """Drake's CARE and Lyapunov solvers (the matrix exponential comes with each gain)."""
    try:
        steady_state = ContinuousAlgebraicRiccatiEquation(A, B, Q, R)
    except RuntimeError as error:
        raise RiccatiError("no stabilizing solution of the algebraic Riccati equation: "
                           f"{str(error).splitlines()[0]}") from None
    steady_state = 0.5 * (steady_state + steady_state.T)
    closed_loop = A - input_coupling @ steady_state
    # Drake solves X^T-form equations: A'^T X + X A' + Q' = 0 with A' = A_cl^T, Q' = -S.
    try:
        lyapunov = RealContinuousLyapunovEquation(closed_loop.T, -input_coupling)
    except RuntimeError as error:
        raise RiccatiError(
            "the closed loop of the algebraic Riccati solution is not stable (no stabilizing "
            f"solution): {str(error).splitlines()[0]}") from None
    lyapunov = 0.5 * (lyapunov + lyapunov.T)
    return FrozenRiccati(steady_state, closed_loop, input_coupling, lyapunov)


def solve_frozen_riccati(A, B, Q, R, *, validate: bool = True,
                         R_inverse: np.ndarray | None = None,
                         form: RiccatiForm = RiccatiForm.EIGENVECTOR,
                         ) -> FrozenRiccati | ModalRiccati:
    """Solves [E4] for a frozen pair and prepares the closed form of [E5].

    Args:
        A: n x n state matrix.
        B: n x m input matrix.
        Q: n x n state weight, symmetric positive semidefinite.
        R: m x m input weight, symmetric positive definite; None (with ``validate``
            False and ``R_inverse`` given) to compute it only if the robust form runs.
        validate: check shapes, symmetry and definiteness first (skip only for inputs
            already checked, e.g. weights validated once at construction).
        R_inverse: R^-1 if the caller has it already (it is computed otherwise).
        form: EIGENVECTOR (falls back to ROBUST where it is not reliable) or ROBUST.

    Returns:
        A ModalRiccati (eigenvector form) or a FrozenRiccati (robust form); its ``form``
        says which, and both give K_ss as ``steady_state`` and K(tau) by ``gain``.

    Raises:
        ValueError: bad shapes, non-symmetric or indefinite Q, R not positive definite,
            an unknown form.
        RiccatiError: (A, B) not stabilizable, (Q, A) not detectable (robust form; the
            eigenvector form returns the stabilizing solution wherever it exists), or
            non-finite input.
    """
    if validate:
        if R is None:
            raise ValueError("R is required when the inputs are validated")
        A, B, Q, R = _check_problem(A, B, Q, R)
        form = _validation.choice("form", RiccatiForm, form)
    elif not (np.isfinite(A).all() and np.isfinite(B).all()):
        raise RiccatiError("the frozen SDC matrices A, B have a non-finite entry")
    input_coupling = (B @ np.linalg.solve(R, B.T) if R_inverse is None
                      else B @ R_inverse @ B.T)
    input_coupling = 0.5 * (input_coupling + input_coupling.T)
    if form is RiccatiForm.EIGENVECTOR:
        solution = _modal_solution(A, Q, input_coupling)
        if solution is not None:
            return solution
    if R is None:
        R = np.linalg.inv(R_inverse)
    return _robust_solution(A, B, Q, R, input_coupling)


def care(A, B, Q, R, *, form: RiccatiForm = RiccatiForm.EIGENVECTOR) -> np.ndarray:
    """Returns K_ss, the stabilizing solution of A^T K + K A - K B R^-1 B^T K + Q = 0 [E4].

    Args:
        A: n x n state matrix.
        B: n x m input matrix.
        Q: n x n symmetric positive semidefinite state weight.
        R: m x m symmetric positive definite input weight.
        form: the RiccatiForm.

    Returns:
        K_ss, n x n, exactly symmetric.

    Raises:
        ValueError: bad shapes or weights.
        RiccatiError: no stabilizing solution.
    """
    return solve_frozen_riccati(A, B, Q, R, form=form).steady_state


def sddre_gain(A, B, Q, R, F, time_to_go: float, *,
               form: RiccatiForm = RiccatiForm.EIGENVECTOR) -> np.ndarray:
    """Returns the SDDRE gain K(tau) of -K' = A^T K + K A - K S K + Q, K(t_f) = F [E5].

    Args:
        A: n x n state matrix (frozen).
        B: n x m input matrix (frozen).
        Q: n x n symmetric positive semidefinite state weight.
        R: m x m symmetric positive definite input weight.
        F: n x n symmetric positive semidefinite final-time weight.
        time_to_go: tau = t_f - t; ``inf`` gives K_ss, negative values are clipped to 0.
        form: the RiccatiForm.

    Returns:
        K(tau), n x n, exactly symmetric.

    Raises:
        ValueError: bad shapes or weights, or a NaN time_to_go.
        RiccatiError: no stabilizing solution of [E4].
    """
    solution = solve_frozen_riccati(A, B, Q, R, form=form)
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
