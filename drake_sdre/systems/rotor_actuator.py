"""The variable-pitch rotor as Drake systems: torque -> pitch command -> servo -> torque.

Only the simulated plant has them; the controller's model is the ideal pendulum and
commands a torque (docs/method.md §10, vp_experiment). The numerics are
drake_sdre.model.vp_hardware.RotorActuator's.
"""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_sdre.model.vp_hardware import RotorActuator

__all__ = ["PitchCommand", "PitchServo", "RotorTorque"]


class _ScalarMap(LeafSystem):
    """A stateless map of one input to one output (direct feedthrough)."""

    def __init__(self, input_name: str, output_name: str, function):
        super().__init__()
        self._function = function
        self._input = self.DeclareVectorInputPort(input_name, 1)
        self.DeclareVectorOutputPort(output_name, 1, self._Calc)

    def _Calc(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._function(self._input.Eval(context)[0]))


class PitchCommand(_ScalarMap):
    """The controller software's inverse map beta_cmd = tau / (lever s) (ideal rotor).

    Ports: input ``torque`` (1); output ``pitch_command`` (rad, 1).
    """

    def __init__(self, actuator: RotorActuator):
        """
        Args:
            actuator: the rotor whose ideal map is inverted.
        """
        super().__init__("torque", "pitch_command", actuator.pitch_command)


class PitchServo(LeafSystem):
    """The blade-pitch servo: beta' = clip((clip(beta_cmd, +-beta_max) - beta) / T_s, +-rate).

    State: beta (rad), set to 0 at every Simulator.Initialize() (the blades at rest when a
    trial starts). Ports: input
    ``pitch_command`` (rad, 1); output ``pitch`` (rad, 1), which depends on the state alone.
    """

    def __init__(self, actuator: RotorActuator):
        """
        Args:
            actuator: the servo's lag, rate limit and range.
        """
        super().__init__()
        self._actuator = actuator
        self._command = self.DeclareVectorInputPort("pitch_command", 1)
        self.DeclareContinuousState(1)
        self.DeclareVectorOutputPort("pitch", 1, self.CalcPitch,
                                     prerequisites_of_calc={self.xc_ticket()})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._AtRest)

    @staticmethod
    def _AtRest(context, state) -> None:
        state.get_mutable_continuous_state().SetFromVector([0.0])

    def CalcPitch(self, context, output: BasicVector) -> None:
        """Writes beta."""
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        """beta' of the lagged, rate- and range-limited servo."""
        pitch = context.get_continuous_state_vector().GetAtIndex(0)
        derivatives.get_mutable_vector().SetAtIndex(
            0, self._actuator.servo_rate(pitch, self._command.Eval(context)[0]))


class RotorTorque(_ScalarMap):
    """The torque about the pivot from the blade pitch (asymmetric, with the zero offset).

    Ports: input ``pitch`` (rad, 1); output ``torque`` (N m, 1).
    """

    def __init__(self, actuator: RotorActuator):
        """
        Args:
            actuator: the rotor.
        """
        super().__init__("pitch", "torque", actuator.torque)
