"""SDDREController: the PD-type SDRE/SDDRE feedback [E15] with the scaling factor r [E16].

The continuous state is [r, vec(z)]: r the scaling factor of [E16] and z (N x N) the
filter state of the "dirty derivative" that estimates G' (docs/method.md §11 c):

    z' = (G - z) / tau_d,   G' ~= (G - z) / tau_d,   z(0) = G(x(0)).

With ``factor_rate="directional"`` the state is [r] alone and G' is a forward difference
of G along the motion the SDC model predicts, x' = A(x) x + B(x) u_S, over
``directional_step`` at fixed r: one more Riccati solve per evaluation, and no filter
pole at -1/tau_d to bound the integrator's step. With ``factor_rate="stepwise"`` the
filter leaves the continuous state: z is held in discrete state and advanced at the start
of every integrator step by the filter's exact solution over the step just taken with G
held at its value at that step's start, z_{k+1} = G_k + (z_k - G_k) e^(-h_k / tau_d)
(a per-step event); within a step G' ~= (G - z_{k+1}) / tau_d.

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

import math
import time

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import AbstractParameterIndex, BasicVector, LeafSystem, ValueProducer

from drake_sdre.control.gains import lyapunov_function
from drake_sdre.control.scaling_law import effective_scaling
from drake_sdre.control.sddre_evaluation import (
    SDDREEvaluation,
    WarmStart,
    directional_factor_rate,
    evaluate,
    filtered_dynamics,
    scaling_dynamics,
)
from drake_sdre.control.sddre_parameters import FactorRate, GainMode, SDDREParameters
from drake_sdre.core import _validation
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.systems.controller_ports import ControllerPorts
from drake_sdre.systems.sampling import SampledSystem

__all__ = ["FactorRate", "GainMode", "SDDREController", "SDDREEvaluation", "SDDREParameters"]


class SDDREController(ControllerPorts, SampledSystem, LeafSystem):
    """The PD-type SDDRE (or SDRE) controller u_S = -K_SP e - K_SD e' [E15], [E16].

    Ports:
        inputs ``estimated_state`` (x = [q; v], 2N), ``desired_state`` ([q_d; v_d], 2N);
        outputs ``control`` (u_S, N), ``gains`` ([vec K_SP; vec K_SD] row-major, 2N^2),
        ``scaling`` (r, 1), ``lyapunov`` (V of [E18], 1), ``scaling_rates`` (the two
        terms of r': the rho1 term of [E16] and rho2 of [E34], 1/s).

    ``gains`` and ``scaling`` do not depend on ``desired_state``; ``scaling`` depends on
    the state alone. All M, C, D_f come from the controller's model. A Riccati failure
    raises RiccatiError naming the time and the state. ``evaluation_count`` counts the
    Riccati solves (two per evaluation with the directional G').

    Sampled-data mode (``sample_period`` h > 0): at t_k = k h the controller reads its
    inputs, computes u_k, the gains and V, and holds them (zero-order hold) until t_{k+1};
    r advances in discrete time, r_{k+1} = r_k + h r'_k (floored at r0, which the
    continuous law never goes below, and clipped by the SATURATION law), with
    G'_k = (G_k - G_{k-1}) / h, the backward difference (G'_0 = 0). The discrete state
    holds r, vec G_{k-1}, t_{k-1}, u, the gains, V and the rates, one group each (``held``;
    the outputs are state output ports): no output depends on an input (no direct
    feedthrough). With a ``sample_tick`` the samples fall at the instants the Context holds
    (``SetSampleInstants``; every h by default) and h is the interval that elapsed,
    h_k = t_k - t_{k-1}, while the gains' time-to-go counts samples: the controller's clock
    reads k h at the k-th sample, as the software of a loop that expects a sample every h
    would (its t_f is the nominal one, its table indexed by k).
    """

    def __init__(self, model: ManipulatorModel, parameters: SDDREParameters,
                 sample_period: float = 0.0, factor_rate: FactorRate = FactorRate.FILTER,
                 directional_step: float = 1e-5, sample_tick: float = 0.0,
                 warm_start: bool = False):
        """
        Args:
            model: the controller's model.
            parameters: the default tunables (each Context may hold others).
            sample_period: h (s); 0 for the continuous controller.
            sample_tick: 0 for samples every h; > 0 the clock's resolution (s) of scheduled
                samples (sampled controller only).
            warm_start: each sample's Riccati solve starts from the previous sample's
                (docs/method.md §3, "Warm start"; held in the discrete state; sampled
                controller only).
            factor_rate: the G' estimate of the continuous controller (docs/method.md §11 c).
            directional_step: the difference step (s) of the directional estimate.
        """
        super().__init__()
        size = model.num_coordinates
        self._check_size(parameters, size)
        if not (math.isfinite(sample_period) and sample_period >= 0):
            raise ValueError(f"sample_period must be finite and >= 0, got {sample_period}")
        self._factor_rate = _validation.choice("factor_rate", FactorRate, factor_rate)
        if self._factor_rate is not FactorRate.FILTER and sample_period > 0:
            raise ValueError(f"factor_rate {str(self._factor_rate)!r} is for the continuous "
                             "controller; the sampled one differences its samples")
        if not (math.isfinite(directional_step) and directional_step > 0):
            raise ValueError(f"directional_step must be finite and > 0, got {directional_step}")
        self._directional_step = float(directional_step)
        if sample_tick != 0 and sample_period == 0:
            raise ValueError("sample_tick needs a sampled controller (sample_period > 0)")
        if warm_start and sample_period == 0:
            raise ValueError("warm_start needs a sampled controller (sample_period > 0, got 0)")
        self._warm_start = bool(warm_start)
        self._model = model
        self._size = size
        self._sample_period = float(sample_period)
        self._damping_min = float(np.min(np.diag(model.damping())))
        self.evaluation_count = 0
        self._step_times_ns: list[int] | None = None
        self._parameters_index = AbstractParameterIndex(
            self.DeclareAbstractParameter(Value(parameters)))
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * size)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 2 * size)
        if self._sample_period > 0:
            self._declare_sampled(sample_tick)
        else:
            self._declare_continuous()

    @property
    def sample_period(self) -> float:
        """h (s), 0 for the continuous controller."""
        return self._sample_period

    def record_step_times(self, enabled: bool = True) -> None:
        """Starts (afresh) or stops recording the wall time of each controller step: each
        gain evaluation of the continuous controller, each sample update (evaluation, r
        law, control) of the sampled one. A real-time loop is judged by the worst."""
        self._step_times_ns = [] if enabled else None

    def step_times_us(self) -> np.ndarray:
        """The recorded step times (µs), in order (empty when not recording)."""
        return np.asarray(self._step_times_ns or [], dtype=float) / 1e3

    @property
    def factor_rate(self) -> FactorRate:
        """How the continuous controller estimates G'."""
        return self._factor_rate

    # --- ports (Drake's accessor names; the shared ones in ControllerPorts) -------------

    def get_output_port_scaling(self):
        """The ``scaling`` output r (1)."""
        return self.GetOutputPort("scaling")

    def get_output_port_lyapunov(self):
        """The ``lyapunov`` output V (1)."""
        return self.GetOutputPort("lyapunov")

    def get_output_port_scaling_rates(self):
        """The ``scaling_rates`` output [rho1 term, rho2] (1/s, 2)."""
        return self.GetOutputPort("scaling_rates")

    def _declare_sampled(self, tick: float) -> None:
        size = self._size
        lengths = {"scaling": 1, "previous_factor": size * size, "previous_time": 1,
                   "control": size, "gains": 2 * size * size, "lyapunov": 1,
                   "scaling_rates": 2}
        if self._warm_start:
            lengths["warm_start"] = WarmStart.length(2 * size)
        # One discrete group per held quantity: Drake serves the outputs from their groups
        # (DeclareStateOutputPort), with no Python call per output and step.
        self._groups = {name: self.DeclareDiscreteState(length)
                        for name, length in lengths.items()}
        for name in ("control", "gains", "scaling", "lyapunov", "scaling_rates"):
            self.DeclareStateOutputPort(name, self._groups[name])
        self._declare_sampling(self._sample_period, tick, self._Sample, self._InitializeSample)

    def held(self, context, name: str) -> np.ndarray:
        """What a sampled controller holds since its last sample: ``scaling`` (r for the
        next interval), ``previous_factor`` (vec G_k), ``previous_time`` (t_k), ``control``,
        ``gains``, ``lyapunov``, ``scaling_rates`` or, warm-started, ``warm_start``
        (``WarmStart.to_vector``).

        Raises:
            RuntimeError: a continuous controller (it holds nothing).
            KeyError: an unknown name.
        """
        if self._sample_period == 0:
            raise RuntimeError("a continuous controller holds no samples")
        return context.get_discrete_state(self._groups[name]).value()

    def _sample(self, context, discrete_state, r: float, previous_factor,
                interval: float) -> None:
        start = time.perf_counter_ns()
        parameters = self.GetParameters(context)
        clock = (context.get_time() if self.sample_tick == 0
                 else self._sample_number(context) * self._sample_period)
        # A trial's first sample (previous_factor None) is solved in full: what the state
        # holds then is the last trial's, and a trial must not depend on it.
        warm_start = (WarmStart.from_vector(self.held(context, "warm_start"), 2 * self._size)
                      if self._warm_start and previous_factor is not None else None)
        evaluation = self._evaluate(self._estimated_state.Eval(context), clock, r, parameters,
                                    warm_start)
        error = self._tracking_error(context)
        e, e_dot = error[: self._size], error[self._size:]
        if previous_factor is None:
            previous_factor = evaluation.law_factor
        factor_rate = (evaluation.law_factor - previous_factor) / interval
        r_rate, rate_terms = scaling_dynamics(parameters, evaluation, r, factor_rate, e, e_dot,
                                              self._damping_min, clock)
        r_next = effective_scaling(max(r + interval * r_rate, parameters.r0),
                                   parameters.r0, parameters.r_law)
        control = evaluation.feedback_matrix @ error
        lyapunov = lyapunov_function(e, e_dot, evaluation.mass_matrix, evaluation.position_gain,
                                     validate=False)
        groups = self._groups
        discrete_state.get_mutable_vector(groups["scaling"]).SetAtIndex(0, r_next)
        discrete_state.get_mutable_vector(groups["previous_factor"]).SetFromVector(
            evaluation.law_factor.ravel())
        discrete_state.get_mutable_vector(groups["previous_time"]).SetAtIndex(
            0, context.get_time())
        discrete_state.get_mutable_vector(groups["control"]).SetFromVector(control)
        discrete_state.get_mutable_vector(groups["gains"]).SetFromVector(np.concatenate(
            [evaluation.position_gain.ravel(), evaluation.velocity_gain.ravel()]))
        discrete_state.get_mutable_vector(groups["lyapunov"]).SetAtIndex(0, lyapunov)
        discrete_state.get_mutable_vector(groups["scaling_rates"]).SetFromVector(rate_terms)
        if self._warm_start:
            discrete_state.get_mutable_vector(groups["warm_start"]).SetFromVector(
                np.zeros(WarmStart.length(2 * self._size)) if evaluation.warm_start is None
                else evaluation.warm_start.to_vector())
        if self._step_times_ns is not None:
            self._step_times_ns.append(time.perf_counter_ns() - start)

    def _InitializeSample(self, context, discrete_state) -> None:
        self._sample(context, discrete_state, self.GetParameters(context).r0, None,
                     self._sample_period)

    def _Sample(self, context, discrete_state) -> None:
        size = self._size
        interval = (self._sample_period if self.sample_tick == 0
                    else context.get_time() - self.held(context, "previous_time")[0])
        self._sample(context, discrete_state, self.held(context, "scaling")[0],
                     self.held(context, "previous_factor").reshape(size, size), interval)

    def _declare_continuous(self) -> None:
        size = self._size
        filtered = self._factor_rate is FactorRate.FILTER
        self.DeclareContinuousState(1 + size * size if filtered else 1)
        held = set()
        if self._factor_rate is FactorRate.STEPWISE:
            # z_k, G_k and t_k, advanced at the start of every integrator step
            self._stepwise = {name: self.DeclareDiscreteState(length) for name, length in
                              (("filter", size * size), ("factor", size * size), ("time", 1))}
            self.DeclarePerStepUnrestrictedUpdateEvent(self._StepFilter)
            held = {self.xd_ticket()}
        self._evaluation = self.DeclareCacheEntry(
            "SDDRE gain evaluation",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()),
                          calc=self._CalcEvaluation),
            prerequisites_of_calc={
                self._estimated_state.ticket(), self.time_ticket(), self.xc_ticket(),
                self.abstract_parameter_ticket(self._parameters_index)})
        self._error = self.DeclareCacheEntry(
            "tracking error x - x_d",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()), calc=self._CalcError),
            prerequisites_of_calc={self._estimated_state.ticket(),
                                   self._desired_state.ticket()})
        errors = {self._evaluation.ticket(), self._error.ticket()}
        self._dynamics = self.DeclareCacheEntry(
            "r and G-dot dynamics",
            ValueProducer(allocate=lambda: AbstractValue.Make(object()),
                          calc=self._CalcDynamics),
            prerequisites_of_calc=errors | held | {self.xc_ticket(),
                                                   self.abstract_parameter_ticket(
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
                  parameters: SDDREParameters, warm_start: WarmStart | None = None
                  ) -> SDDREEvaluation:
        self.evaluation_count += 1
        return evaluate(self._model, state, time, r, parameters, warm_start)

    def _scaling(self, context, parameters: SDDREParameters) -> float:
        r = context.get_continuous_state_vector().GetAtIndex(0)
        return effective_scaling(r, parameters.r0, parameters.r_law)

    def _CalcEvaluation(self, context, value: AbstractValue) -> None:
        start = time.perf_counter_ns()
        parameters = self.GetParameters(context)
        value.set_value(self._evaluate(self._estimated_state.Eval(context), context.get_time(),
                                       self._scaling(context, parameters), parameters))
        if self._step_times_ns is not None:
            self._step_times_ns.append(time.perf_counter_ns() - start)

    def GetEvaluation(self, context) -> SDDREEvaluation:
        """Returns the (cached) gain evaluation at ``context`` (continuous mode)."""
        if self._sample_period > 0:
            raise RuntimeError("a sampled controller holds its evaluation in its state")
        return self._evaluation.Eval(context)

    def _tracking_error(self, context) -> np.ndarray:
        """x - x_d from the inputs."""
        return self._estimated_state.Eval(context) - self._desired_state.Eval(context)

    def _CalcError(self, context, value: AbstractValue) -> None:
        value.set_value(self._tracking_error(context))

    def _errors(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(e, e') = (q - q_d, v - v_d), from the cached error (continuous mode)."""
        error = self._error.Eval(context)
        return error[: self._size], error[self._size:]

    # --- outputs ------------------------------------------------------------------------

    def CalcControl(self, context, output: BasicVector) -> None:
        """Writes u_S = -K_SP e - K_SD e' [E15]."""
        output.SetFromVector(self._evaluation.Eval(context).feedback_matrix
                             @ self._error.Eval(context))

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
                                               evaluation.position_gain, validate=False))

    # --- dynamics of r and of the G' estimator ---------------------------------------------

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        """r' of [E16] + [E34] under the chosen law; z' = (G - z) / tau_d (filter mode)."""
        if self._sample_period > 0:
            return  # the sampled controller has no continuous state
        r_rate, _, _, derivative = self._dynamics.Eval(context)
        if self._factor_rate is FactorRate.FILTER:
            derivatives.get_mutable_vector().SetFromVector(derivative)
        else:
            derivatives.get_mutable_vector().SetAtIndex(0, r_rate)

    def _CalcDynamics(self, context, value: AbstractValue) -> None:
        """(r', [rho1 term, rho2 term], G' estimate, the continuous state's derivative in
        filter mode) at a continuous-mode context."""
        parameters = self.GetParameters(context)
        evaluation = self._evaluation.Eval(context)
        r = self._scaling(context, parameters)
        if self._factor_rate is FactorRate.FILTER:
            derivative, rate_terms = filtered_dynamics(
                parameters, evaluation, r, context.get_continuous_state_vector().CopyToVector(),
                self._error.Eval(context), self._damping_min, context.get_time())
            value.set_value((derivative[0], rate_terms,
                             derivative[1:].reshape(self._size, self._size), derivative))
            return
        e, e_dot = self._errors(context)
        if self._factor_rate is FactorRate.STEPWISE:
            held = context.get_discrete_state(self._stepwise["filter"]).value()
            factor_rate = ((evaluation.law_factor - held.reshape(self._size, self._size))
                           / parameters.derivative_time_constant)
        else:
            self.evaluation_count += 1  # the directional estimate's second solve
            factor_rate = directional_factor_rate(
                self._model, self._estimated_state.Eval(context), context.get_time(), r,
                parameters, evaluation, evaluation.feedback_matrix @ self._error.Eval(context),
                self._directional_step)
        r_rate, rate_terms = scaling_dynamics(parameters, evaluation, r, factor_rate, e, e_dot,
                                              self._damping_min, context.get_time())
        value.set_value((r_rate, rate_terms, factor_rate, None))

    def CalcScalingRates(self, context, output: BasicVector) -> None:
        """Writes [rho1 term of [E16], rho2 of [E34]] (1/s) at the current state."""
        output.SetFromVector(self._dynamics.Eval(context)[1])

    def _Initialize(self, context, state) -> None:
        parameters = self.GetParameters(context)
        if self._factor_rate is FactorRate.DIRECTIONAL:
            state.get_mutable_continuous_state().SetFromVector([parameters.r0])
            return
        evaluation = self._evaluate(self._estimated_state.Eval(context), context.get_time(),
                                    parameters.r0, parameters)
        factor = evaluation.law_factor.ravel()
        if self._factor_rate is FactorRate.STEPWISE:
            state.get_mutable_continuous_state().SetFromVector([parameters.r0])
            self._hold_filter(state, factor, factor, context.get_time())
            return
        state.get_mutable_continuous_state().SetFromVector(
            np.concatenate([[parameters.r0], factor]))

    def _hold_filter(self, state, filtered, factor, time_s: float) -> None:
        groups = self._stepwise
        state.get_mutable_discrete_state(groups["filter"]).SetFromVector(filtered)
        state.get_mutable_discrete_state(groups["factor"]).SetFromVector(factor)
        state.get_mutable_discrete_state(groups["time"]).SetAtIndex(0, time_s)

    def _StepFilter(self, context, state) -> None:
        """z_{k+1} = G_k + (z_k - G_k) e^(-h / tau_d), then G_{k+1} = G(x(t_{k+1}))."""
        groups, now = self._stepwise, context.get_time()
        filtered = context.get_discrete_state(groups["filter"]).value()
        factor = context.get_discrete_state(groups["factor"]).value()
        interval = now - context.get_discrete_state(groups["time"]).GetAtIndex(0)
        decay = math.exp(-interval / self.GetParameters(context).derivative_time_constant)
        self._hold_filter(state, factor + (filtered - factor) * decay,
                          self._evaluation.Eval(context).law_factor.ravel(), now)
