"""PDController: the baseline u_S = -Kp e - Kd e', with the SDDREController's ports."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import AbstractParameterIndex, BasicVector, LeafSystem

from drake_sdre.core import _validation
from drake_sdre.systems.controller_ports import ControllerPorts

__all__ = [
    "PDController",
    "PDParameters",
]


@dataclasses.dataclass(frozen=True, eq=False)
class PDParameters:
    """The PD gains, held in the Context.

    Attributes:
        Kp: N x N position gain, symmetric PSD.
        Kd: N x N velocity gain, symmetric PSD.
    """

    Kp: np.ndarray
    Kd: np.ndarray

    def __post_init__(self):
        size = _validation.square_size("Kp", self.Kp)
        for name in ("Kp", "Kd"):
            value = _validation.positive_semidefinite(
                name, _validation.as_matrix(name, getattr(self, name), size))
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def size(self) -> int:
        """N, the number of generalized coordinates."""
        return self.Kp.shape[0]


class PDController(ControllerPorts, LeafSystem):
    """u_S = -Kp e - Kd e' with e = q - q_d, e' = v - v_d.

    Ports: inputs ``estimated_state`` (2N), ``desired_state`` (2N); outputs ``control``
    (N) and ``gains`` ([vec Kp; vec Kd], 2N^2; depends on the parameters only).

    With ``sample_period`` h > 0, u is computed at t_k = k h and held (zero-order hold);
    ``control`` then depends on the discrete state only.
    """

    def __init__(self, parameters: PDParameters, sample_period: float = 0.0):
        """
        Args:
            parameters: the default gains (each Context may hold others).
            sample_period: h (s); 0 for the continuous controller.
        """
        super().__init__()
        if not isinstance(parameters, PDParameters):
            raise TypeError(f"parameters must be PDParameters, got {type(parameters)}")
        if not (np.isfinite(sample_period) and sample_period >= 0):
            raise ValueError(f"sample_period must be finite and >= 0, got {sample_period}")
        size = parameters.size
        self._size = size
        self._sample_period = float(sample_period)
        self._parameters_index = AbstractParameterIndex(
            self.DeclareAbstractParameter(Value(parameters)))
        parameter_ticket = self.abstract_parameter_ticket(self._parameters_index)
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * size)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 2 * size)
        if sample_period > 0:
            self.DeclareDiscreteState(size)
            self.DeclareVectorOutputPort("control", size, self.CalcHeldControl,
                                         prerequisites_of_calc={self.xd_ticket()})
            self.DeclareInitializationDiscreteUpdateEvent(self._Sample)
            self.DeclarePeriodicDiscreteUpdateEvent(sample_period, sample_period, self._Sample)
        else:
            self.DeclareVectorOutputPort(
                "control", size, self.CalcControl,
                prerequisites_of_calc={parameter_ticket, self._estimated_state.ticket(),
                                       self._desired_state.ticket()})
        self.DeclareVectorOutputPort("gains", 2 * size * size, self.CalcGains,
                                     prerequisites_of_calc={parameter_ticket})

    @property
    def sample_period(self) -> float:
        """h (s), 0 for the continuous controller."""
        return self._sample_period

    def GetParameters(self, context) -> PDParameters:
        """Returns the gains held in ``context``."""
        return context.get_abstract_parameter(self._parameters_index).get_value()

    def SetParameters(self, context, parameters: PDParameters) -> None:
        """Replaces the gains held in ``context``."""
        if not isinstance(parameters, PDParameters) or parameters.size != self._size:
            raise ValueError(f"parameters must be PDParameters for N = {self._size}")
        context.get_mutable_abstract_parameter(self._parameters_index).set_value(parameters)

    def _feedback(self, context) -> np.ndarray:
        gains = self.GetParameters(context)
        error = self._estimated_state.Eval(context) - self._desired_state.Eval(context)
        return -gains.Kp @ error[: self._size] - gains.Kd @ error[self._size:]

    def CalcControl(self, context, output: BasicVector) -> None:
        """Writes -Kp e - Kd e'."""
        output.SetFromVector(self._feedback(context))

    def CalcHeldControl(self, context, output: BasicVector) -> None:
        """Writes the u held since the last sample."""
        output.SetFromVector(context.get_discrete_state_vector().value())

    def _Sample(self, context, discrete_state) -> None:
        discrete_state.get_mutable_vector().SetFromVector(self._feedback(context))

    def CalcGains(self, context, output: BasicVector) -> None:
        """Writes [vec Kp; vec Kd] (row-major)."""
        gains = self.GetParameters(context)
        output.SetFromVector(np.concatenate([gains.Kp.ravel(), gains.Kd.ravel()]))
