"""SDDREController: the PD-type SDRE/SDDRE feedback [E15] with the scaling factor r [E16].

The continuous state is [r, vec(z)]: r the scaling factor of [E16] and z (N x N) the
filter state of the "dirty derivative" that estimates G' (docs/method.md §11 c):

    z' = (G - z) / tau_d,   G' ~= (G - z) / tau_d,   z(0) = G(x(0)).

G = K12 M^-1 is taken from the Riccati gain at which the r law is evaluated (the gain
at max(tau, tau_min) under the TIME_TO_GO_FLOOR law, the control's gain otherwise). An
initialization event sets r = r0 and z = G(x(0)) at every Simulator.Initialize(), so a
trial loop needs no extra reset.

Under RiccatiWeight.CURRENT (the default, docs/method.md §11 a: the Riccati equation is solved
with R = (R0 / r)^-1 at the current r, the literal reading of the source's SDDRE) K
depends on r, so G does too and the filtered G' includes r's own change r' dG/dr besides
the change along the motion. Under RiccatiWeight.NOMINAL (R_nom = (R0 / r0)^-1 in the
Riccati solve, r entering only through R^-1 = R0 / r in [E15]) G' is the change along the
motion alone.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import (
    AbstractParameterIndex,
    BasicVector,
    LeafSystem,
    ValueProducer,
)

from drake_sdre import _validation
from drake_sdre.dynamics import ManipulatorModel
from drake_sdre.gains import lyapunov_function, symmetric_pd_gains
from drake_sdre.riccati import RiccatiError, solve_frozen_riccati
from drake_sdre.scaling_law import (
    RiccatiWeight,
    RLawOptions,
    effective_scaling,
    r_law_time_to_go,
    riccati_input_weight,
    saturated_rate,
    scaling_rate_terms,
    scaling_terms,
)


class GainMode(enum.StrEnum):
    """Which Riccati gain the controller uses (docs/method.md §3)."""

    SDRE = "sdre"  # K = K_ss, the algebraic solution [E4]
    SDDRE = "sddre"  # K(t_f - t) of the differential equation [E5] (the default)


@dataclasses.dataclass(frozen=True, eq=False)
class SDDREParameters:
    """Every tunable of the SDDRE controller; held in the Context (docs/method.md §6).

    Attributes:
        Q: 2N x 2N state weight, symmetric PSD.
        F: 2N x 2N final-time weight, symmetric PSD.
        R0: N x N nominal inverse input weight, symmetric PD (R^-1 = R0 / r).
        r0: r(0), > ||R0||_2 [E16].
        rho1: the gain of the first term of [E16], >= 0.
        rho2_bar: the gain of [E34], >= 0.
        t_final: t_f (s), > 0.
        gain_mode: SDRE or SDDRE.
        riccati_weight: the input weight of the Riccati solve (docs/method.md §11 a).
        r_law: the r law's candidate and norm options (docs/method.md §11 b, f).
        derivative_time_constant: tau_d of the G' estimator (s), > 0.
    """

    Q: np.ndarray
    F: np.ndarray
    R0: np.ndarray
    r0: float
    rho1: float = 1.5
    rho2_bar: float = 0.0
    t_final: float = 4.0
    gain_mode: GainMode = GainMode.SDDRE
    riccati_weight: RiccatiWeight = RiccatiWeight.CURRENT
    r_law: RLawOptions = dataclasses.field(default_factory=RLawOptions)
    derivative_time_constant: float = 5e-3

    def __post_init__(self):
        size = _validation.square_size("R0", self.R0)
        R0 = _validation.positive_definite("R0", _validation.as_matrix("R0", self.R0, size))
        Q = _validation.positive_semidefinite("Q", _validation.as_matrix("Q", self.Q, 2 * size))
        F = _validation.positive_semidefinite("F", _validation.as_matrix("F", self.F, 2 * size))
        for name, value in (("Q", Q), ("F", F), ("R0", R0)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        norm_R0 = float(np.linalg.norm(R0, 2))
        if not (math.isfinite(self.r0) and self.r0 > norm_R0):
            raise ValueError(f"r0 must be > ||R0||_2 = {norm_R0:.6g}, got {self.r0}")
        for name in ("rho1", "rho2_bar"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        for name in ("t_final", "derivative_time_constant"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        object.__setattr__(self, "gain_mode", GainMode(self.gain_mode))
        object.__setattr__(self, "riccati_weight", RiccatiWeight(self.riccati_weight))

    @property
    def size(self) -> int:
        """N, the number of generalized coordinates."""
        return self.R0.shape[0]

    @functools.cached_property
    def _nominal_weights(self) -> tuple[np.ndarray, np.ndarray]:
        return riccati_input_weight(self.R0, self.r0, self.r0), self.R0 / self.r0

    def riccati_weights(self, r: float) -> tuple[np.ndarray, np.ndarray]:
        """(R, R^-1) of the Riccati solve at scaling r (docs/method.md §11 a); the nominal pair
        is computed once."""
        if self.riccati_weight is RiccatiWeight.NOMINAL:
            return self._nominal_weights
        return riccati_input_weight(self.R0, r, self.r0, RiccatiWeight.CURRENT), self.R0 / r

    def replace(self, **changes) -> SDDREParameters:
        """Returns a copy with ``changes`` applied (and checked)."""
        return dataclasses.replace(self, **changes)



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
    """

    time_to_go: float
    mass_matrix: np.ndarray
    riccati_gain: np.ndarray
    position_gain: np.ndarray
    velocity_gain: np.ndarray
    law_factor: np.ndarray


class SDDREController(LeafSystem):
    """The PD-type SDDRE (or SDRE) controller u_S = -K_SP e - K_SD e' [E15], [E16].

    Ports:
        inputs ``estimated_state`` (x = [q; v], 2N), ``desired_state`` ([q_d; v_d], 2N);
        outputs ``control`` (u_S, N), ``gains`` ([vec K_SP; vec K_SD] row-major, 2N^2),
        ``scaling`` (r, 1), ``lyapunov`` (V of [E18], 1), ``scaling_rates`` (the two
        terms of r': the rho1 term of [E16] and rho2 of [E34], 1/s).

    ``gains`` and ``scaling`` do not depend on ``desired_state``; ``scaling`` depends on
    the state alone. All M, C, D_f come from the controller's model. A Riccati failure
    raises RiccatiError naming the time and the state.

    Sampled-data mode (``sample_period`` h > 0): at t_k = k h the controller reads its
    inputs, computes u_k, the gains and V, and holds them (zero-order hold) until t_{k+1};
    r advances in discrete time, r_{k+1} = r_k + h r'_k (floored at r0, which the
    continuous law never goes below, and clipped by the SATURATION law), with
    G'_k = (G_k - G_{k-1}) / h, the backward difference (G'_0 = 0). The discrete state is
    [r, vec G_{k-1}, u, gains, V]; no output depends on an input (no direct feedthrough).
    """

    def __init__(self, model: ManipulatorModel, parameters: SDDREParameters,
                 sample_period: float = 0.0):
        """Args:
        model: the controller's model.
        parameters: the default tunables (each Context may hold others).
        sample_period: h (s); 0 for the continuous controller.
        """
        super().__init__()
        size = model.num_coordinates
        self._check_size(parameters, size)
        if not (math.isfinite(sample_period) and sample_period >= 0):
            raise ValueError(f"sample_period must be finite and >= 0, got {sample_period}")
        self._model = model
        self._size = size
        self._sample_period = float(sample_period)
        self._damping_min = float(np.min(np.diag(model.damping())))
        self.evaluation_count = 0
        self._parameters_index = AbstractParameterIndex(
            self.DeclareAbstractParameter(Value(parameters)))
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * size)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 2 * size)
        if self._sample_period > 0:
            self._declare_sampled()
        else:
            self._declare_continuous()

    @property
    def sample_period(self) -> float:
        """h (s), 0 for the continuous controller."""
        return self._sample_period

    # --- ports (Drake's accessor names) -----------------------------------------------

    def get_input_port_estimated_state(self):
        """The ``estimated_state`` input x = [q; v] (2N)."""
        return self._estimated_state

    def get_input_port_desired_state(self):
        """The ``desired_state`` input [q_d; v_d] (2N)."""
        return self._desired_state

    def get_output_port_control(self):
        """The ``control`` output u_S (N)."""
        return self.GetOutputPort("control")

    def get_output_port_gains(self):
        """The ``gains`` output [vec K_SP; vec K_SD] (2N^2)."""
        return self.GetOutputPort("gains")

    def get_output_port_scaling(self):
        """The ``scaling`` output r (1)."""
        return self.GetOutputPort("scaling")

    def get_output_port_lyapunov(self):
        """The ``lyapunov`` output V (1)."""
        return self.GetOutputPort("lyapunov")

    def get_output_port_scaling_rates(self):
        """The ``scaling_rates`` output [rho1 term, rho2] (1/s, 2)."""
        return self.GetOutputPort("scaling_rates")

    def _declare_sampled(self) -> None:
        size = self._size
        self._slices = {}
        start = 0
        for name, length in (("scaling", 1), ("previous_factor", size * size),
                             ("control", size), ("gains", 2 * size * size), ("lyapunov", 1),
                             ("scaling_rates", 2)):
            self._slices[name] = slice(start, start + length)
            start += length
        self.DeclareDiscreteState(start)
        held = {self.xd_ticket()}
        for name in ("control", "gains", "scaling", "lyapunov", "scaling_rates"):
            length = self._slices[name].stop - self._slices[name].start
            self.DeclareVectorOutputPort(name, length, self._held_output(name),
                                         prerequisites_of_calc=held)
        self.DeclareInitializationDiscreteUpdateEvent(self._InitializeSample)
        self.DeclarePeriodicDiscreteUpdateEvent(self._sample_period, self._sample_period,
                                                self._Sample)

    def _held_output(self, name: str):
        part = self._slices[name]

        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(context.get_discrete_state_vector().value()[part])

        return calc

    def _sample(self, context, discrete_state, r: float, previous_factor) -> None:
        parameters = self.GetParameters(context)
        evaluation = self._evaluate(self._estimated_state.Eval(context), context.get_time(),
                                    r, parameters)
        e, e_dot = self._errors(context)
        if previous_factor is None:
            previous_factor = evaluation.law_factor
        factor_rate = (evaluation.law_factor - previous_factor) / self._sample_period
        r_rate, rate_terms = self._scaling_dynamics(context, parameters, evaluation, r,
                                                    factor_rate)
        r_next = effective_scaling(max(r + self._sample_period * r_rate, parameters.r0),
                                   parameters.r0, parameters.r_law)
        control = -evaluation.position_gain @ e - evaluation.velocity_gain @ e_dot
        lyapunov = lyapunov_function(e, e_dot, evaluation.mass_matrix, evaluation.position_gain)
        discrete_state.get_mutable_vector().SetFromVector(np.concatenate([
            [r_next], evaluation.law_factor.ravel(), control,
            evaluation.position_gain.ravel(), evaluation.velocity_gain.ravel(), [lyapunov],
            rate_terms]))

    def _InitializeSample(self, context, discrete_state) -> None:
        self._sample(context, discrete_state, self.GetParameters(context).r0, None)

    def _Sample(self, context, discrete_state) -> None:
        held = context.get_discrete_state_vector().value()
        size = self._size
        self._sample(context, discrete_state, held[0],
                     held[self._slices["previous_factor"]].reshape(size, size))

    def _declare_continuous(self) -> None:
        size = self._size
        self.DeclareContinuousState(1 + size * size)
        self._evaluation = self.DeclareCacheEntry(
            "SDDRE gain evaluation",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()),
                          calc=self._CalcEvaluation),
            prerequisites_of_calc={
                self._estimated_state.ticket(), self.time_ticket(), self.xc_ticket(),
                self.abstract_parameter_ticket(self._parameters_index)})
        errors = {self._evaluation.ticket(), self._estimated_state.ticket(),
                  self._desired_state.ticket()}
        self._dynamics = self.DeclareCacheEntry(
            "r and G-dot dynamics",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()),
                          calc=self._CalcDynamics),
            prerequisites_of_calc=errors | {self.xc_ticket(), self.abstract_parameter_ticket(
                self._parameters_index)})
        self.DeclareVectorOutputPort("control", size, self.CalcControl,
                                     prerequisites_of_calc=errors)
        self.DeclareVectorOutputPort("gains", 2 * size * size, self.CalcGains,
                                     prerequisites_of_calc={self._evaluation.ticket()})
        self.DeclareVectorOutputPort("scaling", 1, self.CalcScaling,
                                     prerequisites_of_calc={self.xc_ticket()})
        self.DeclareVectorOutputPort("lyapunov", 1, self.CalcLyapunov,
                                     prerequisites_of_calc=errors)
        self.DeclareVectorOutputPort("scaling_rates", 2, self.CalcScalingRates,
                                     prerequisites_of_calc={self._dynamics.ticket()})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._Initialize)

    @staticmethod
    def _check_size(parameters: SDDREParameters, size: int) -> None:
        if not isinstance(parameters, SDDREParameters):
            raise TypeError(f"parameters must be SDDREParameters, got {type(parameters)}")
        if parameters.size != size:
            raise ValueError(f"the parameters are for N = {parameters.size}, the model has "
                             f"N = {size} coordinates")

    # --- parameters -------------------------------------------------------------------

    def GetParameters(self, context) -> SDDREParameters:
        """Returns the tunables held in ``context``."""
        return context.get_abstract_parameter(self._parameters_index).get_value()

    def SetParameters(self, context, parameters: SDDREParameters) -> None:
        """Replaces the tunables held in ``context``."""
        self._check_size(parameters, self._size)
        context.get_mutable_abstract_parameter(self._parameters_index).set_value(parameters)

    # --- the gain evaluation ------------------------------------------------------------

    def _evaluate(self, state: np.ndarray, time: float, r: float,
                  parameters: SDDREParameters) -> SDDREEvaluation:
        size = self._size
        self.evaluation_count += 1
        if not np.all(np.isfinite(state)) or not math.isfinite(r):
            raise RiccatiError(f"non-finite state at t = {time:.6g} s: x = {state}, r = {r}")
        q, v = state[:size], state[size:]
        try:
            terms = self._model.sdc_terms(q, v)
            weight, weight_inverse = parameters.riccati_weights(r)
            frozen = solve_frozen_riccati(terms.A, terms.B, parameters.Q, weight,
                                          validate=False, R_inverse=weight_inverse)
            if parameters.gain_mode is GainMode.SDRE:
                time_to_go = math.inf
            else:
                time_to_go = max(parameters.t_final - time, 0.0)
            gain = frozen.gain(parameters.F, time_to_go)
            law_time_to_go = r_law_time_to_go(time_to_go, parameters.r_law)
            law_gain = gain if law_time_to_go == time_to_go else frozen.gain(
                parameters.F, law_time_to_go)
        except (RiccatiError, ValueError) as error:
            raise RiccatiError(
                f"SDDRE gain failed at t = {time:.6g} s, x = {np.array2string(state, precision=5)}"
                f": {error}") from None
        position_gain, velocity_gain = symmetric_pd_gains(gain, terms.mass_inverse,
                                                          parameters.R0 / r)
        law_factor = law_gain[:size, size:] @ terms.mass_inverse
        return SDDREEvaluation(time_to_go, terms.mass, gain, position_gain, velocity_gain,
                               law_factor)

    def _scaling(self, context, parameters: SDDREParameters) -> float:
        r = context.get_continuous_state_vector().GetAtIndex(0)
        return effective_scaling(r, parameters.r0, parameters.r_law)

    def _CalcEvaluation(self, context, value: AbstractValue) -> None:
        parameters = self.GetParameters(context)
        value.set_value(self._evaluate(self._estimated_state.Eval(context), context.get_time(),
                                       self._scaling(context, parameters), parameters))

    def GetEvaluation(self, context) -> SDDREEvaluation:
        """Returns the (cached) gain evaluation at ``context`` (continuous mode)."""
        if self._sample_period > 0:
            raise RuntimeError("a sampled controller holds its evaluation in its state")
        return self._evaluation.Eval(context)

    def _errors(self, context) -> tuple[np.ndarray, np.ndarray]:
        error = self._estimated_state.Eval(context) - self._desired_state.Eval(context)
        return error[: self._size], error[self._size:]

    # --- outputs ------------------------------------------------------------------------

    def CalcControl(self, context, output: BasicVector) -> None:
        """Writes u_S = -K_SP e - K_SD e' [E15]."""
        evaluation = self._evaluation.Eval(context)
        e, e_dot = self._errors(context)
        output.SetFromVector(-evaluation.position_gain @ e - evaluation.velocity_gain @ e_dot)

    def CalcGains(self, context, output: BasicVector) -> None:
        """Writes [vec K_SP; vec K_SD] (row-major)."""
        evaluation = self._evaluation.Eval(context)
        output.SetFromVector(np.concatenate([evaluation.position_gain.ravel(),
                                             evaluation.velocity_gain.ravel()]))

    def CalcScaling(self, context, output: BasicVector) -> None:
        """Writes r (the r that acts: min(r, r_max) under the SATURATION law)."""
        output.SetAtIndex(0, self._scaling(context, self.GetParameters(context)))

    def CalcLyapunov(self, context, output: BasicVector) -> None:
        """Writes V = (e'^T M e' + e^T K_SP e) / 2 [E18]."""
        evaluation = self._evaluation.Eval(context)
        e, e_dot = self._errors(context)
        output.SetAtIndex(0, lyapunov_function(e, e_dot, evaluation.mass_matrix,
                                               evaluation.position_gain))

    # --- dynamics of r and of the G' estimator ---------------------------------------------

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        """r' of [E16] + [E34] under the chosen law; z' = (G - z) / tau_d."""
        if self._sample_period > 0:
            return  # the sampled controller has no continuous state
        r_rate, _, factor_rate = self._dynamics.Eval(context)
        derivatives.get_mutable_vector().SetFromVector(
            np.concatenate([[r_rate], factor_rate.ravel()]))

    def _CalcDynamics(self, context, value: AbstractValue) -> None:
        """(r', [rho1 term, rho2 term], G' estimate) at a continuous-mode context."""
        parameters = self.GetParameters(context)
        evaluation = self._evaluation.Eval(context)
        filtered = context.get_continuous_state_vector().CopyToVector()[1:].reshape(
            self._size, self._size)
        factor_rate = (evaluation.law_factor - filtered) / parameters.derivative_time_constant
        r_rate, rate_terms = self._scaling_dynamics(
            context, parameters, evaluation, self._scaling(context, parameters), factor_rate)
        value.set_value((r_rate, rate_terms, factor_rate))

    def _scaling_dynamics(self, context, parameters: SDDREParameters,
                          evaluation: SDDREEvaluation, r: float,
                          factor_rate: np.ndarray) -> tuple[float, np.ndarray]:
        """r' under the law and its two terms [E16], [E34]; raises where it is undefined."""
        terms = scaling_terms(evaluation.law_factor, factor_rate, parameters.R0,
                              parameters.r_law.norm, validate=False)
        e, e_dot = self._errors(context)
        rate_terms = scaling_rate_terms(r, parameters.r0, parameters.rho1, parameters.rho2_bar,
                                        terms, e, e_dot, self._damping_min, parameters.r_law,
                                        validate=False)
        r_rate = saturated_rate(r, parameters.r0, sum(rate_terms), parameters.r_law)
        if not math.isfinite(r_rate):
            raise RiccatiError(
                f"the r law is undefined at t = {context.get_time():.6g} s (lambda_min(beta) = 0"
                f", r = {r:.6g}); use a bounded r law (docs/method.md §11 f)")
        return r_rate, np.array(rate_terms)

    def CalcScalingRates(self, context, output: BasicVector) -> None:
        """Writes [rho1 term of [E16], rho2 of [E34]] (1/s) at the current state."""
        output.SetFromVector(self._dynamics.Eval(context)[1])

    def _Initialize(self, context, state) -> None:
        parameters = self.GetParameters(context)
        evaluation = self._evaluate(self._estimated_state.Eval(context), context.get_time(),
                                    parameters.r0, parameters)
        state.get_mutable_continuous_state().SetFromVector(
            np.concatenate([[parameters.r0], evaluation.law_factor.ravel()]))
