"""GravityCompensation: u = g(q) from the controller's model [E8]."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_sdre.model.dynamics import ManipulatorModel

__all__ = [
    "GravityCompensation",
]


class GravityCompensation(LeafSystem):
    """Outputs the gravity torque g(q) of [E6] computed with the controller's model.

    Ports: input ``estimated_state`` (x = [q; v], 2N, the name Drake's InverseDynamics
    uses); output ``generalized_force`` (g(q), N).
    """

    def __init__(self, model: ManipulatorModel):
        """
        Args:
            model: the controller's model (never the simulated plant).
        """
        super().__init__()
        self._model = model
        size = model.num_coordinates
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * size)
        self._force_port = self.DeclareVectorOutputPort("generalized_force", size,
                                                        self.CalcGeneralizedForce)

    def get_input_port_estimated_state(self):
        """The ``estimated_state`` input x = [q; v] (2N)."""
        return self._state_port

    def get_output_port_generalized_force(self):
        """The ``generalized_force`` output g(q) (N)."""
        return self._force_port

    def CalcGeneralizedForce(self, context, output: BasicVector) -> None:
        """Writes g(q) for the q of the ``estimated_state`` input."""
        state = self._state_port.Eval(context)
        output.SetFromVector(self._model.gravity_unchecked(state[: self._model.num_coordinates]))
