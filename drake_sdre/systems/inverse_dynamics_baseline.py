"""InverseDynamicsBaseline: Drake's InverseDynamicsController (computed torque) in the
place of the SDDRE controller, for comparisons on the same diagram (docs/method.md §16).

Drake's controller commands tau = M(q) (a_d + kp (q_d - q) + kd (v_d - v)) + c(q, v) - tau_g
on the controller's model (its Context's inertias and payload). The diagram this drops into
adds the gravity compensation g(q) and the table H itself, so the ``control`` output is
Drake's generalized force less g(q) (its ``generalized_force`` port, in the velocities'
order; its ``control`` port is in the actuators', which differ where a file lists its
joints against the tree, as the SO-101's does). Its ``gains`` output is the feedback in
torque units, [M(q) kp; M(q) kd] (the frozen-gain linearisation of the rules reads it). The
integral term is off: Drake's integrator state is not reset between trials, and the
learned table takes its place. With a desired acceleration (tracking) the trajectory's
q''_d feeds the controller's ``desired_acceleration`` from inside this diagram.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.controllers import InverseDynamics, InverseDynamicsController
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, Gain, TrajectorySource
from pydrake.trajectories import Trajectory

from drake_sdre.core import _validation
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.systems.controller_ports import ControllerPorts

__all__ = ["InverseDynamicsBaseline"]


class _MassScaledGains(LeafSystem):
    """``gains`` = [vec M(q) diag(kp); vec M(q) diag(kd)] (row-major) from the state."""

    def __init__(self, model: ManipulatorModel, kp: np.ndarray, kd: np.ndarray):
        super().__init__()
        size = model.num_coordinates
        self._model, self._kp, self._kd, self._size = model, kp, kd, size
        self._state = self.DeclareVectorInputPort("estimated_state", 2 * size)
        self.DeclareVectorOutputPort("gains", 2 * size * size, self.CalcGains)

    def CalcGains(self, context, output: BasicVector) -> None:
        mass = self._model.mass_matrix(self._state.Eval(context)[: self._size])
        output.SetFromVector(np.concatenate([(mass * self._kp).ravel(),
                                             (mass * self._kd).ravel()]))


class InverseDynamicsBaseline(ControllerPorts, Diagram):
    """Computed torque by Drake's InverseDynamicsController, ports as the SDDREController's.

    Ports:
        inputs ``estimated_state`` (2N), ``desired_state`` (2N); outputs ``control``
        (Drake's generalized force less g(q), N), ``gains`` (2N^2).
    """

    def __init__(self, model: ManipulatorModel, kp, kd,
                 desired_acceleration: Trajectory | None = None):
        """
        Args:
            model: the controller's model (a plant that is the robot alone).
            kp, kd: the position and velocity gains per joint (1/s^2, 1/s), >= 0.
            desired_acceleration: q''_d(t) (tracking), or None (zero: regulation).

        Raises:
            ValueError: gains of the wrong size or negative, or a model that is one
                instance of a larger plant.
        """
        super().__init__()
        size = model.num_coordinates
        kp = _validation.as_vector("kp", kp, size)
        kd = _validation.as_vector("kd", kd, size)
        if np.any(kp < 0) or np.any(kd < 0):
            raise ValueError("the inverse dynamics controller's gains must be >= 0")
        if model.model_instance is not None:
            raise ValueError("the inverse dynamics controller needs a controller's model "
                             "that is the robot alone")
        builder = DiagramBuilder()
        controller = builder.AddNamedSystem("inverse_dynamics_controller",
                                            InverseDynamicsController(
                                                model.plant, kp, np.zeros(size), kd,
                                                desired_acceleration is not None,
                                                model.context))
        gravity = builder.AddNamedSystem("gravity", InverseDynamics(
            model.plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation,
            model.context))
        negated = builder.AddNamedSystem("negated_gravity", Gain(-1.0, size))
        control = builder.AddNamedSystem("control", Adder(2, size))
        gains = builder.AddNamedSystem("gains", _MassScaledGains(model, kp, kd))
        builder.ExportInput(controller.get_input_port_estimated_state(), "estimated_state")
        builder.ConnectInput("estimated_state", gravity.get_input_port_estimated_state())
        builder.ConnectInput("estimated_state", gains.get_input_port())
        builder.ExportInput(controller.get_input_port_desired_state(), "desired_state")
        if desired_acceleration is not None:
            source = builder.AddNamedSystem("desired_acceleration",
                                            TrajectorySource(desired_acceleration))
            builder.Connect(source.get_output_port(),
                            controller.get_input_port_desired_acceleration())
        builder.Connect(gravity.get_output_port(), negated.get_input_port())
        builder.Connect(controller.get_output_port_generalized_force(),
                        control.get_input_port(0))
        builder.Connect(negated.get_output_port(), control.get_input_port(1))
        builder.ExportOutput(control.get_output_port(), "control")
        builder.ExportOutput(gains.get_output_port(), "gains")
        builder.BuildInto(self)
        self._estimated_state = self.GetInputPort("estimated_state")
        self._desired_state = self.GetInputPort("desired_state")
