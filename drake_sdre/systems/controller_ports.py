"""The port accessors every drake-sdre controller shares (Drake's naming)."""

from __future__ import annotations

__all__ = ["ControllerPorts"]


class ControllerPorts:
    """Accessors of a controller's ``estimated_state`` and ``desired_state`` inputs and its
    ``control`` and ``gains`` outputs. The controller declares the inputs as
    ``self._estimated_state`` and ``self._desired_state``."""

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
        """The ``gains`` output: the position and velocity gains, row-major (2N^2)."""
        return self.GetOutputPort("gains")
