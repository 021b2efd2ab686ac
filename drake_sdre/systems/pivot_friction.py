"""CoulombFriction: the pivot's Coulomb friction as a generalized force on the plant."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_sdre.model.vp_hardware import PivotFriction

__all__ = ["CoulombFriction"]


class CoulombFriction(LeafSystem):
    """Outputs -F_c tanh(v / v_s) per joint, for the plant's applied generalized force.

    Ports: input ``state`` (x = [q; v], 2N); output ``generalized_force`` (N).
    """

    def __init__(self, size: int, friction: PivotFriction):
        """
        Args:
            size: N.
            friction: F_c and v_s.
        """
        super().__init__()
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        self._size = size
        self._friction = friction
        self._state = self.DeclareVectorInputPort("state", 2 * size)
        self.DeclareVectorOutputPort("generalized_force", size, self.CalcGeneralizedForce)

    def CalcGeneralizedForce(self, context, output: BasicVector) -> None:
        """Writes the friction torques."""
        output.SetFromVector(self._friction.torque(self._state.Eval(context)[self._size:]))
