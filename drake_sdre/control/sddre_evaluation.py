"""One evaluation of the PD-type SDDRE law at a frozen state, without a Context.

``evaluate`` gives the Riccati gain [E4]/[E5], the PD-type gains [E15] and the factor
G = K12 M^-1 of the r law; ``scaling_dynamics`` gives r' of [E16] with [E34]. Both are pure
numerics on the controller's model: the continuous and the sampled SDDREController call
them, and they can be tested and reused without a Simulator.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from drake_sdre.control import riccati_kernels
from drake_sdre.control.gains import symmetric_gain, top_singular_triple
from drake_sdre.control.kernels import KernelPath, kernel_path
from drake_sdre.control.riccati import RiccatiForm, solve_frozen_riccati
from drake_sdre.control.scaling_law import (
    NormOption,
    RiccatiWeight,
    RLaw,
    r_law_time_to_go,
    saturated_rate,
    scaling_rate_terms,
    scaling_terms,
)
from drake_sdre.control.sddre_parameters import GainMode, SDDREParameters
from drake_sdre.core.errors import RiccatiError
from drake_sdre.model import tree_kernels
from drake_sdre.model.dynamics import ManipulatorModel, SdcTerms

__all__ = [
    "SDDREEvaluation",
    "WarmStart",
    "directional_factor_rate",
    "evaluate",
    "filtered_dynamics",
    "law_factor_at",
    "scaling_dynamics",
]


@dataclasses.dataclass(frozen=True)
class WarmStart:
    """What a sample's Riccati solve leaves the next one to start from (docs/method.md §3,
    "Warm start").

    Attributes:
        steady_state: K_ss (2N x 2N).
        modes: the closed loop's modes at K_ss (vectors in LAPACK's packing, the
            eigenvalues' real and imaginary parts) as riccati_kernels.warm_gains gives
            them, or None (a full solve's sample: the next finds them itself).
    """

    steady_state: np.ndarray
    modes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @staticmethod
    def length(states: int) -> int:
        """The length of ``to_vector`` for 2N = ``states``."""
        return 2 + 2 * states * states + 2 * states

    def to_vector(self) -> np.ndarray:
        """[has K_ss, has modes, vec K_ss, vec vectors, real parts, imaginary parts]."""
        states = self.steady_state.shape[0]
        vector = np.zeros(self.length(states))
        vector[0] = 1.0
        vector[2:2 + states * states] = self.steady_state.ravel()
        if self.modes is not None:
            vector[1] = 1.0
            vector[2 + states * states:] = np.concatenate(
                [self.modes[0].ravel(), self.modes[1], self.modes[2]])
        return vector

    @classmethod
    def from_vector(cls, vector: np.ndarray, states: int) -> WarmStart | None:
        """``to_vector``'s inverse; None where it holds no K_ss."""
        if vector[0] != 1.0:
            return None
        square = states * states
        steady_state = vector[2:2 + square].reshape(states, states)
        if vector[1] != 1.0:
            return cls(steady_state)
        rest = vector[2 + square:]
        return cls(steady_state, (rest[:square].reshape(states, states),
                                  rest[square:square + states], rest[square + states:]))


@dataclasses.dataclass(frozen=True)
class SDDREEvaluation:
    """One evaluation of the controller's gains, shared by its ports through a cache entry.

    Attributes:
        time_to_go: tau = t_f - t clipped at 0 (inf in SDRE mode).
        mass_matrix: M(q) of the controller's model.
        riccati_gain: K, 2N x 2N.
        position_gain: K_SP [E15].
        velocity_gain: K_SD [E15].
        law_factor: G = K12 M^-1 at the r law's time-to-go.
        sdc_terms: M, M^-1 and the SDC pair (A, B) of [E7] at the state.
        warm_start: what the next sample's solve can start from (the compiled path's;
            None on the NumPy path).
    """

    time_to_go: float
    mass_matrix: np.ndarray
    riccati_gain: np.ndarray
    position_gain: np.ndarray
    velocity_gain: np.ndarray
    law_factor: np.ndarray
    sdc_terms: SdcTerms
    warm_start: WarmStart | None = None

    @functools.cached_property
    def feedback_matrix(self) -> np.ndarray:
        """-[K_SP, K_SD] (N x 2N): u_S = feedback_matrix (x - x_d) [E15]."""
        return -np.hstack([self.position_gain, self.velocity_gain])

    @functools.cached_property
    def law_factor_top(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(||G||_2, u_1, v_1) of ``law_factor`` (one SVD, shared by [E15] and the r law)."""
        return top_singular_triple(self.law_factor)


def _riccati_gains(model: ManipulatorModel, state: np.ndarray, time: float, r: float,
                   parameters: SDDREParameters):
    """(SDC terms, tau, K at tau, K at the r law's time-to-go) at one frozen state."""
    size = model.num_coordinates
    if not np.isfinite(state).all() or not math.isfinite(r):
        raise RiccatiError(f"non-finite state at t = {time:.6g} s: x = {state}, r = {r}")
    try:
        terms = model.sdc_terms_unchecked(state[:size], state[size:])
        frozen = solve_frozen_riccati(terms.A, terms.B, parameters.Q, None, validate=False,
                                      R_inverse=parameters.riccati_weight_inverse(r),
                                      form=parameters.riccati_form)
        time_to_go = _time_to_go(time, parameters)
        gain = frozen.gain(parameters.F, time_to_go)
        law_time_to_go = r_law_time_to_go(time_to_go, parameters.r_law)
        law_gain = gain if law_time_to_go == time_to_go else frozen.gain(
            parameters.F, law_time_to_go)
    except (RiccatiError, ValueError) as error:
        raise RiccatiError(
            f"SDDRE gain failed at t = {time:.6g} s, x = {np.array2string(state, precision=5)}"
            f": {error}") from None
    return terms, time_to_go, gain, law_gain


def evaluate(model: ManipulatorModel, state: np.ndarray, time: float, r: float,
             parameters: SDDREParameters, warm_start: WarmStart | None = None
             ) -> SDDREEvaluation:
    """The gains at state x, time t and scaling r (docs/method.md §§2-5).

    On the compiled path (drake_sdre.control.kernels) the eigenvector form runs in numba's kernels,
    M and C included (drake_sdre.model.tree_kernels, where they model the plant); where the
    eigenvector form does not apply, and under the robust form, the NumPy path runs.

    Args:
        model: the controller's model.
        state: x = [q; v] (2N, not re-checked).
        time: t (s).
        r: the scaling factor that acts.
        parameters: the tunables.
        warm_start: the previous sample's ``warm_start``: on the compiled path the solve
            starts from it (docs/method.md §3, "Warm start"; the full solve where that
            does not converge). None: the full solve.

    Returns:
        The SDDREEvaluation.

    Raises:
        RiccatiError: a non-finite state or r, or no stabilizing Riccati solution; the
            message names the time and the state.
    """
    if (kernel_path() is KernelPath.NUMBA
            and parameters.riccati_form is RiccatiForm.EIGENVECTOR):
        evaluation = _compiled_evaluation(model, state, time, r, parameters, warm_start)
        if evaluation is not None:
            return evaluation
    return _numpy_evaluation(model, state, time, r, parameters)


def _time_to_go(time: float, parameters: SDDREParameters) -> float:
    """tau = t_f - t clipped at 0, inf for the SDRE gain."""
    if parameters.gain_mode is GainMode.SDRE:
        return math.inf
    return max(parameters.t_final - time, 0.0)


def _compiled_evaluation(model: ManipulatorModel, state: np.ndarray, time: float, r: float,
                         parameters: SDDREParameters, warm_start: WarmStart | None = None
                         ) -> SDDREEvaluation | None:
    """``evaluate`` by drake_sdre.control.riccati_kernels (warm-started from ``warm_start``, the
    full solve where that fails); None where the NumPy path must run (a non-finite input,
    the eigenvector form not reliable, a gain that overflows: the NumPy path then solves,
    or raises its error)."""
    size = model.num_coordinates
    if not (math.isfinite(r) and np.isfinite(state).all()):
        return None
    tree = model.compiled_tree()
    mass, coriolis = (model.mass_and_coriolis_unchecked(state[:size], state[size:])
                      if tree is None
                      else tree_kernels.mass_and_coriolis(state[:size], state[size:], tree))
    weight_inverse = parameters.R0 / r
    riccati_inverse = (weight_inverse if parameters.riccati_weight is RiccatiWeight.CURRENT
                       else parameters.riccati_weight_inverse(r))
    time_to_go = _time_to_go(time, parameters)
    arguments = (mass, coriolis, model.damping_matrix, riccati_inverse, parameters.Q,
                 parameters.F, weight_inverse, time_to_go,
                 r_law_time_to_go(time_to_go, parameters.r_law))
    modes = None
    if warm_start is not None:
        (gains, mass_inverse, A, B), modes = riccati_kernels.warm_gains(
            *arguments, warm_start.steady_state, warm_start.modes)
    if warm_start is None or gains[0] != riccati_kernels.MODAL_OK:
        gains, mass_inverse, A, B = riccati_kernels.compiled_gains(*arguments)
        modes = None
    (status, gain, law_factor, sigma, left, right, position_gain, velocity_gain,
     feedback, steady_state) = gains
    if status != riccati_kernels.MODAL_OK:
        return None
    evaluation = SDDREEvaluation(time_to_go, mass, gain, position_gain, velocity_gain,
                                 law_factor, SdcTerms(mass, mass_inverse, A, B),
                                 WarmStart(steady_state, modes))
    evaluation.__dict__["law_factor_top"] = (sigma, left, right)  # the cached properties
    evaluation.__dict__["feedback_matrix"] = feedback
    return evaluation


def _numpy_evaluation(model: ManipulatorModel, state: np.ndarray, time: float, r: float,
                      parameters: SDDREParameters) -> SDDREEvaluation:
    """``evaluate`` by NumPy (drake_sdre.control.riccati and drake_sdre.control.gains)."""
    size = model.num_coordinates
    terms, time_to_go, gain, law_gain = _riccati_gains(model, state, time, r, parameters)
    mass_inverse, R_inv = terms.mass_inverse, parameters.R0 / r
    position_factor = gain[:size, size:] @ mass_inverse
    law_factor = position_factor if law_gain is gain else law_gain[:size, size:] @ mass_inverse
    law_factor_top = top_singular_triple(law_factor)
    position_norm = law_factor_top[0] if law_gain is gain else None
    position_gain = symmetric_gain(position_factor, R_inv, position_norm)
    velocity_gain = symmetric_gain(gain[size:, size:] @ mass_inverse, R_inv)
    evaluation = SDDREEvaluation(time_to_go, terms.mass, gain, position_gain, velocity_gain,
                                 law_factor, terms)
    evaluation.__dict__["law_factor_top"] = law_factor_top  # the cached property, primed
    return evaluation


def law_factor_at(model: ManipulatorModel, state: np.ndarray, time: float, r: float,
                  parameters: SDDREParameters) -> np.ndarray:
    """G = K12 M^-1 at the r law's time-to-go, alone (as ``evaluate``'s ``law_factor``).

    Raises:
        RiccatiError: as ``evaluate``.
    """
    size = model.num_coordinates
    terms, _, _, law_gain = _riccati_gains(model, state, time, r, parameters)
    return law_gain[:size, size:] @ terms.mass_inverse


def directional_factor_rate(model: ManipulatorModel, state: np.ndarray, time: float,
                            r: float, parameters: SDDREParameters,
                            evaluation: SDDREEvaluation, control: np.ndarray,
                            step: float) -> np.ndarray:
    """G' along the motion the controller's model predicts, at fixed r (docs/method.md §11 c).

    x' is taken as A(x) x + B(x) u_S, the SDC model [E7] under u_S with gravity compensated
    and no feedforward; G' ~= (G(x + h x', t + h) - G(x, t)) / h.

    Args:
        model: the controller's model.
        state: x = [q; v].
        time: t (s).
        r: the scaling factor that acts (held fixed).
        parameters: the tunables.
        evaluation: the evaluation at (x, t, r).
        control: u_S at (x, t).
        step: h (s).

    Returns:
        The G' estimate (N x N).

    Raises:
        RiccatiError: as ``evaluate``, at the shifted state.
    """
    terms = evaluation.sdc_terms
    shifted = state + step * (terms.A @ state + terms.B @ control)
    return (law_factor_at(model, shifted, time + step, r, parameters)
            - evaluation.law_factor) / step


def scaling_dynamics(parameters: SDDREParameters, evaluation: SDDREEvaluation, r: float,
                     factor_rate: np.ndarray, e: np.ndarray, e_dot: np.ndarray,
                     damping_min: float, time: float) -> tuple[float, np.ndarray]:
    """r' under the law and its two terms [E16], [E34].

    Args:
        parameters: the tunables.
        evaluation: the gains at this instant.
        r: the scaling factor that acts.
        factor_rate: the estimate of G' (filtered, or a backward difference).
        e, e_dot: the position and velocity errors.
        damping_min: lambda_min(D_f) of the controller's model.
        time: t (s), for the message.

    Returns:
        (r', [rho1 term, rho2 term]).

    Raises:
        RiccatiError: the law is undefined (lambda_min(beta) = 0 under the literal law).
    """
    law = parameters.r_law
    if law.law is RLaw.CONSTANT:
        rate_terms = (0.0, 0.0)
    elif kernel_path() is KernelPath.NUMBA:
        rate_terms = riccati_kernels.scaling_rate_terms(
            evaluation.law_factor, factor_rate, parameters.R0, evaluation.law_factor_top, e,
            e_dot, r, parameters.r0, parameters.rho1, parameters.rho2_bar, damping_min,
            law.active_eigenvalue_floor, law.norm is NormOption.SPECTRAL)
    else:
        terms = scaling_terms(evaluation.law_factor, factor_rate, parameters.R0, law.norm,
                              validate=False, top_singular=evaluation.law_factor_top)
        rate_terms = scaling_rate_terms(r, parameters.r0, parameters.rho1,
                                        parameters.rho2_bar, terms, e, e_dot, damping_min,
                                        law, validate=False)
    r_rate = saturated_rate(r, parameters.r0, sum(rate_terms), parameters.r_law)
    _check_rate(r_rate, r, time)
    return r_rate, np.array(rate_terms)


def _check_rate(r_rate: float, r: float, time: float) -> None:
    if not math.isfinite(r_rate):
        raise RiccatiError(
            f"the r law is undefined at t = {time:.6g} s (lambda_min(beta) = 0"
            f", r = {r:.6g}); use a bounded r law (docs/method.md §11 f)")


def filtered_dynamics(parameters: SDDREParameters, evaluation: SDDREEvaluation, r: float,
                      continuous_state: np.ndarray, error: np.ndarray, damping_min: float,
                      time: float) -> tuple[np.ndarray, np.ndarray]:
    """The filtered controller's derivatives: [r', vec z'] with z' = (G - z) / tau_d
    (docs/method.md §11 c) and r' of ``scaling_dynamics`` at G' ~= z'.

    Args:
        parameters: the tunables.
        evaluation: the gains at this instant.
        r: the scaling factor that acts.
        continuous_state: the controller's [r, vec z].
        error: x - x_d.
        damping_min: lambda_min(D_f) of the controller's model.
        time: t (s), for the message.

    Returns:
        ([r', vec z'], [rho1 term, rho2 term]).

    Raises:
        RiccatiError: as ``scaling_dynamics``.
    """
    law = parameters.r_law
    if kernel_path() is KernelPath.NUMBA:
        active = law.law is not RLaw.CONSTANT
        derivative, first, second = riccati_kernels.filtered_dynamics(
            evaluation.law_factor, continuous_state, parameters.derivative_time_constant,
            parameters.R0, evaluation.law_factor_top, error, r, parameters.r0,
            parameters.rho1 if active else 0.0, parameters.rho2_bar if active else 0.0,
            damping_min, law.active_eigenvalue_floor, law.norm is NormOption.SPECTRAL,
            law.r_max_over_r0 * parameters.r0 if law.law is RLaw.SATURATION else math.inf)
        _check_rate(derivative[0], r, time)
        return derivative, np.array([first, second])
    size = evaluation.law_factor.shape[0]
    factor_rate = ((evaluation.law_factor - continuous_state[1:].reshape(size, size))
                   / parameters.derivative_time_constant)
    r_rate, rate_terms = scaling_dynamics(parameters, evaluation, r, factor_rate,
                                          error[:size], error[size:], damping_min, time)
    return np.concatenate([[r_rate], factor_rate.ravel()]), rate_terms
