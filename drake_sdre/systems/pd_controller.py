"""PDController: the baseline u_S = -Kp e - Kd e', with the SDDREController's ports."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import AbstractParameterIndex, BasicVector, LeafSystem

from drake_sdre import _validation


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


class PDController(LeafSystem):
    """u_S = -Kp e - Kd e' with e = q - q_d, e' = v - v_d.

    Ports: inputs ``estimated_state`` (2N), ``desired_state`` (2N); outputs ``control``
    (N) and ``gains`` ([vec Kp; vec Kd], 2N^2; depends on the parameters only).
    """

    def __init__(self, parameters: PDParameters):
        """Args:
        parameters: the default gains (each Context may hold others).
        """
        super().__init__()
        if not isinstance(parameters, PDParameters):
            raise TypeError(f"parameters must be PDParameters, got {type(parameters)}")
        size = parameters.size
        self._size = size
        self._parameters_index = AbstractParameterIndex(
            self.DeclareAbstractParameter(Value(parameters)))
        parameter_ticket = self.abstract_parameter_ticket(self._parameters_index)
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * size)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 2 * size)
        self.DeclareVectorOutputPort(
            "control", size, self.CalcControl,
            prerequisites_of_calc={parameter_ticket, self._estimated_state.ticket(),
                                   self._desired_state.ticket()})
        self.DeclareVectorOutputPort("gains", 2 * size * size, self.CalcGains,
                                     prerequisites_of_calc={parameter_ticket})

    def GetParameters(self, context) -> PDParameters:
        """Returns the gains held in ``context``."""
        return context.get_abstract_parameter(self._parameters_index).get_value()

    def SetParameters(self, context, parameters: PDParameters) -> None:
        """Replaces the gains held in ``context``."""
        if not isinstance(parameters, PDParameters) or parameters.size != self._size:
            raise ValueError(f"parameters must be PDParameters for N = {self._size}")
        context.get_mutable_abstract_parameter(self._parameters_index).set_value(parameters)

    def CalcControl(self, context, output: BasicVector) -> None:
        """Writes -Kp e - Kd e'."""
        gains = self.GetParameters(context)
        error = self._estimated_state.Eval(context) - self._desired_state.Eval(context)
        output.SetFromVector(-gains.Kp @ error[: self._size] - gains.Kd @ error[self._size:])

    def CalcGains(self, context, output: BasicVector) -> None:
        """Writes [vec Kp; vec Kd] (row-major)."""
        gains = self.GetParameters(context)
        output.SetFromVector(np.concatenate([gains.Kp.ravel(), gains.Kd.ravel()]))
