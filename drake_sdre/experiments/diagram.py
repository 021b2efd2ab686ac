"""The Drake diagram around a simulated MultibodyPlant (docs/method.md §6).

    desired_state ─┬──────────────► controller ──control──┐
    plant state ───┼─► estimated_state                    ├─► Adder ─► plant actuation
                   ├─► gravity compensation ──────────────┤
                   └   FeedforwardSource ─────────────────┘

With BenchEffects (docs/method.md §10, vp_experiment) the plant's state reaches the
controller and the gravity compensation through an Encoder, the torque sum reaches the
plant through the rotor (PitchCommand -> PitchServo -> RotorTorque), and CoulombFriction
acts on the plant's applied generalized force.

The simulated plant is its own MultibodyPlant (+ SceneGraph) loaded from the model file; the
controller and the gravity compensation use the controller's ManipulatorModel, a separate
plant (docs/method.md §1). The gravity compensation is Drake's InverseDynamics in gravity
mode on that model's plant and Context (the C++ twin of GravityCompensation, which stays
the LeafSystem for users' own diagrams). Log sinks record state, torque, u_S, gains, r and
V at every integrator step; the trial loop resamples them onto the table grid.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import ModelInstanceIndex, SpatialInertia
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    PassThrough,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import Trajectory

from drake_sdre.model.dynamics import ManipulatorModel, instance_scope, robot_instance, robot_joints
from drake_sdre.model.model_loading import ModelSource, as_model_source, load_model
from drake_sdre.model.vp_hardware import BenchEffects
from drake_sdre.systems.encoder import Encoder
from drake_sdre.systems.feedforward_source import FeedforwardSource
from drake_sdre.systems.gravity_compensation import GravityCompensation
from drake_sdre.systems.pivot_friction import CoulombFriction
from drake_sdre.systems.rotor_actuator import PitchCommand, PitchServo, RotorTorque
from drake_sdre.systems.sampling import SampledSystem

__all__ = [
    "LOGGED_CONTROLLER_PORTS",
    "ControlDiagram",
    "ControlledPlant",
    "RobotPlant",
    "build_control_diagram",
    "build_controlled_plant",
    "build_robot_plant",
]

LOGGED_CONTROLLER_PORTS = ("gains", "scaling", "lyapunov", "scaling_rates")


class _SimulatedRobot:
    """The simulated robot's handles (its plant, the model's settings written into a
    Context); the dataclasses below hold the attributes these methods use."""

    plant: object
    plant_inertia_overrides: Mapping[str, SpatialInertia]
    plant_payload_mass: float | None
    payload_body: str
    plant_damping: np.ndarray | None
    robot_instance: ModelInstanceIndex | None

    def robot_state(self, plant_context) -> np.ndarray:
        """The robot's [q; v] in the simulated plant's Context."""
        return self.plant.GetPositionsAndVelocities(plant_context,
                                                    *instance_scope(self.robot_instance))

    def reset_plant_state(self, plant_context, robot_state) -> None:
        """Puts every model at its default state, then the robot at ``robot_state``."""
        self.plant.SetDefaultState(plant_context, plant_context.get_mutable_state())
        self.plant.SetPositionsAndVelocities(plant_context, *instance_scope(self.robot_instance),
                                             robot_state)

    def apply_plant_settings(self, root_context) -> None:
        """Writes the simulated plant's inertias and payload mass into ``root_context``.

        (Full context resets restore the model file's values; call this after any.)
        """
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        scope = instance_scope(self.robot_instance)
        for body_name, inertia in self.plant_inertia_overrides.items():
            self.plant.GetBodyByName(body_name, *scope).SetSpatialInertiaInBodyFrame(
                plant_context, inertia)
        if self.plant_payload_mass is not None:
            self.plant.GetBodyByName(self.payload_body, *scope).SetMass(
                plant_context, self.plant_payload_mass)
        if self.plant_damping is not None:
            for joint, start in robot_joints(self.plant, self.robot_instance):
                joint.SetDampingVector(plant_context, self.plant_damping[
                    start:start + joint.num_velocities()])


@dataclasses.dataclass
class ControlledPlant(_SimulatedRobot):
    """A built diagram and the handles the trial loop needs.

    Attributes:
        diagram: the Diagram.
        plant: the simulated MultibodyPlant.
        plant_model: a ManipulatorModel view of the simulated plant's own settings (for
            forward kinematics and the simulated payload), never used by the controller.
        controller_model: the controller's ManipulatorModel.
        controller: the controller system (SDDREController, PDController or a user's).
        feedforward: the FeedforwardSource.
        torque_sum: the Adder whose output is the plant's total actuation.
        desired_source: the ConstantVectorSource or TrajectorySource of desired_state.
        loggers: "state", "torque", "desired", "sensed" (what the controller reads),
            "actuator_command" (with the rotor) and those of LOGGED_CONTROLLER_PORTS that the
            controller has -> VectorLogSink.
        plant_inertia_overrides: body -> SpatialInertia set in the simulated plant.
        plant_payload_mass: the simulated payload mass (None: the model file's).
        plant_damping: the simulated joints' damping D_f per joint (None: the model file's).
        visualizer: the MeshcatVisualizer, or None.
        scheduled_systems: the systems whose sample instants a trial sets (a controller
            and an encoder built with a sample tick).
        encoder: the Encoder, or None.
        robot_instance: the robot's model instance in a plant that holds other models
            too (its state and actuation ports are the diagram's), or None.
    """

    diagram: object
    plant: object
    plant_model: ManipulatorModel
    controller_model: ManipulatorModel
    controller: LeafSystem
    feedforward: FeedforwardSource
    torque_sum: Adder
    desired_source: object
    loggers: dict[str, VectorLogSink]
    plant_inertia_overrides: Mapping[str, SpatialInertia]
    plant_payload_mass: float | None
    payload_body: str = "payload"
    plant_damping: np.ndarray | None = None
    visualizer: object = None
    scheduled_systems: list = dataclasses.field(default_factory=list)
    encoder: Encoder | None = None
    robot_instance: ModelInstanceIndex | None = None

    def set_sample_instants(self, root_context, instants) -> None:
        """Sets the sample instants of every scheduled system in ``root_context``."""
        for system in self.scheduled_systems:
            system.SetSampleInstants(system.GetMyMutableContextFromRoot(root_context),
                                     instants)


@dataclasses.dataclass
class RobotPlant(_SimulatedRobot):
    """The simulated robot alone, for a controller outside its diagram (``sim-robot``).

    The diagram's input ``actuation`` is the joints' commanded torque (N); its outputs are
    ``state`` (the plant's [q; v]) and ``applied_torque`` (what the actuators apply: the
    rotor's torque on the bench, else the command). The bench's actuator and friction are
    inside; its encoder is not (the robot reads it at each status, docs/method.md §14).

    Attributes:
        diagram: the Diagram.
        plant: its MultibodyPlant.
        plant_model: a ManipulatorModel of the simulated plant's own settings.
        (the rest: as ControlledPlant's.)
    """

    diagram: object
    plant: object
    plant_model: ManipulatorModel
    plant_inertia_overrides: Mapping[str, SpatialInertia]
    plant_payload_mass: float | None
    payload_body: str = "payload"
    plant_damping: np.ndarray | None = None
    robot_instance: ModelInstanceIndex | None = None


@dataclasses.dataclass
class ControlDiagram:
    """The controller's half of docs/method.md §6, for a robot outside the diagram
    (``serve``): the controller, gravity compensation, the feedforward table and the
    desired state summed into the commanded torque.

    The diagram's input is ``estimated_state`` ([q; v], 2N); its outputs ``control`` (the
    total torque u_S + g + H, N), ``feedback`` (u_S), ``gravity`` (g), ``feedforward``
    (H), ``desired_state`` and those of
    LOGGED_CONTROLLER_PORTS that the controller has.
    """

    diagram: object
    controller: LeafSystem
    feedforward: FeedforwardSource
    desired_source: object


def build_robot_plant(model_file: str | Path | ModelSource, controller_model: ManipulatorModel,
                      *, plant_inertia_overrides: Mapping[str, SpatialInertia] | None = None,
                      plant_payload_mass: float | None = None, plant_damping=None,
                      payload_body: str = "payload", plant_time_step: float = 0.0,
                      bench: BenchEffects | None = None, robot: str | None = None
                      ) -> RobotPlant:
    """Builds the simulated robot of ``build_controlled_plant`` without its controller.

    Args: as build_controlled_plant's (``controller_model`` gives the joint count and the
        end effector; the bench's encoder is left out).

    Returns:
        The RobotPlant.
    """
    builder = DiagramBuilder()
    plant, _, plant_model, instance, bench = _add_simulated_plant(
        builder, model_file, controller_model, plant_time_step, robot,
        plant_inertia_overrides, plant_payload_mass, plant_damping, payload_body, bench)
    size = controller_model.num_coordinates
    command = builder.AddNamedSystem("actuation", PassThrough(size))
    _, applied = _add_actuation(builder, bench, plant, plant_model, instance,
                                command.get_output_port())
    builder.ExportInput(command.get_input_port(), "actuation")
    builder.ExportOutput(plant.get_state_output_port(*instance_scope(instance)), "state")
    builder.ExportOutput(applied, "applied_torque")
    diagram = builder.Build()
    diagram.set_name("simulated_robot")
    return RobotPlant(diagram, plant, plant_model, dict(plant_inertia_overrides or {}),
                      plant_payload_mass, payload_body,
                      _damping_setting(plant_damping, plant_model), instance)


def build_control_diagram(controller_model: ManipulatorModel, controller: LeafSystem,
                          feedforward_times, *, desired_state=None,
                          desired_trajectory: Trajectory | None = None,
                          zero_order_hold_feedforward: bool = False) -> ControlDiagram:
    """Builds the controller's half of ``build_controlled_plant`` (the same systems).

    Args: as build_controlled_plant's.

    Returns:
        The ControlDiagram.
    """
    if (desired_state is None) == (desired_trajectory is None):
        raise ValueError("give exactly one of desired_state and desired_trajectory")
    builder = DiagramBuilder()
    gravity, feedforward, desired_source, adder = _add_control(
        builder, controller, controller_model, feedforward_times,
        zero_order_hold_feedforward, desired_state, desired_trajectory)
    builder.ExportInput(controller.get_input_port_estimated_state(), "estimated_state")
    builder.ConnectInput("estimated_state", gravity.get_input_port_estimated_state())
    builder.Connect(desired_source.get_output_port(), controller.get_input_port_desired_state())
    builder.Connect(controller.get_output_port_control(), adder.get_input_port(0))
    builder.Connect(gravity.get_output_port_generalized_force(), adder.get_input_port(1))
    builder.Connect(feedforward.get_output_port_feedforward(), adder.get_input_port(2))
    builder.ExportOutput(adder.get_output_port(), "control")
    builder.ExportOutput(controller.get_output_port_control(), "feedback")
    builder.ExportOutput(gravity.get_output_port_generalized_force(), "gravity")
    builder.ExportOutput(feedforward.get_output_port_feedforward(), "feedforward")
    builder.ExportOutput(desired_source.get_output_port(), "desired_state")
    for name in LOGGED_CONTROLLER_PORTS:
        if controller.HasOutputPort(name):
            builder.ExportOutput(controller.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("sdre_control")
    return ControlDiagram(diagram, controller, feedforward, desired_source)


def build_controlled_plant(model_file: str | Path | ModelSource, controller_model: ManipulatorModel,
                           controller: LeafSystem, feedforward_times, *,
                           desired_state=None, desired_trajectory: Trajectory | None = None,
                           plant_inertia_overrides: Mapping[str, SpatialInertia] | None = None,
                           plant_payload_mass: float | None = None,
                           plant_damping=None, payload_body: str = "payload",
                           plant_time_step: float = 0.0, bench: BenchEffects | None = None,
                           zero_order_hold_feedforward: bool = False, robot: str | None = None,
                           meshcat=None) -> ControlledPlant:
    """Builds the diagram of docs/method.md §6 around a plant simulated from ``model_file``.

    Args:
        model_file: the simulated plant's model file (URDF, SDFormat, MJCF; a path, a
            ``package://`` URL or a shipped model's name), or a ModelSource with its loading
            options (the same as the controller model's, so both load the arm alike).
        controller_model: the controller's model (gravity compensation uses it too).
        controller: a system with ports ``estimated_state``, ``desired_state``, ``control``.
        feedforward_times: the FeedforwardSource's default grid.
        desired_state: a constant [q_d; v_d] (regulation); or
        desired_trajectory: a trajectory of [q_d; v_d] (tracking).
        plant_inertia_overrides: body -> SpatialInertia for the simulated plant.
        plant_payload_mass: the simulated payload mass (None: the model file's).
        plant_damping: the simulated D_f (scalar or per joint; None: the URDF's).
        payload_body: the payload's body name.
        plant_time_step: 0 for a continuous simulated plant, > 0 for a discrete one (s).
        bench: the simulated bench's imperfections (None: the ideal plant).
        zero_order_hold_feedforward: hold each table value until the next grid time (a
            table indexed by sample) instead of interpolating.
        robot: the robot's model instance name when ``model_file`` holds other models too
            (a world: Drake's controller-plant pattern, the controller's model being the
            robot alone); the diagram then uses that instance's state and actuation ports.
        meshcat: a Meshcat instance to visualize in, or None for no visualizer at all.

    Returns:
        The ControlledPlant.
    """
    if (desired_state is None) == (desired_trajectory is None):
        raise ValueError("give exactly one of desired_state and desired_trajectory")
    size = controller_model.num_coordinates
    builder = DiagramBuilder()
    plant, scene_graph, plant_model, instance, bench = _add_simulated_plant(
        builder, model_file, controller_model, plant_time_step, robot,
        plant_inertia_overrides, plant_payload_mass, plant_damping, payload_body, bench)

    gravity, feedforward, desired_source, adder = _add_control(
        builder, controller, controller_model, feedforward_times,
        zero_order_hold_feedforward, desired_state, desired_trajectory)
    state = plant.get_state_output_port(*instance_scope(instance))
    encoder = _add_encoder(builder, bench, controller, state, size)
    sensed = state if encoder is None else encoder.get_output_port_measured_state()
    builder.Connect(sensed, controller.get_input_port_estimated_state())
    builder.Connect(desired_source.get_output_port(), controller.get_input_port_desired_state())
    builder.Connect(sensed, gravity.get_input_port_estimated_state())
    builder.Connect(controller.get_output_port_control(), adder.get_input_port(0))
    builder.Connect(gravity.get_output_port_generalized_force(), adder.get_input_port(1))
    builder.Connect(feedforward.get_output_port_feedforward(), adder.get_input_port(2))
    pitch_command, _ = _add_actuation(builder, bench, plant, plant_model, instance,
                                      adder.get_output_port())

    loggers = {"state": LogVectorOutput(state, builder),
               "torque": LogVectorOutput(adder.get_output_port(), builder),
               "feedback": LogVectorOutput(controller.get_output_port_control(), builder),
               "desired": LogVectorOutput(desired_source.get_output_port(), builder)}
    if encoder is not None:
        loggers["sensed"] = LogVectorOutput(sensed, builder)
    if pitch_command is not None:
        loggers["actuator_command"] = LogVectorOutput(pitch_command.get_output_port(), builder)
    for name in LOGGED_CONTROLLER_PORTS:
        if controller.HasOutputPort(name):
            loggers[name] = LogVectorOutput(controller.GetOutputPort(name), builder)

    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer

        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("sdre_controlled_plant")
    scheduled = [system for system in (controller, encoder)
                 if isinstance(system, SampledSystem) and system.sample_tick > 0]
    return ControlledPlant(diagram, plant, plant_model, controller_model, controller,
                           feedforward, adder, desired_source, loggers,
                           dict(plant_inertia_overrides or {}), plant_payload_mass,
                           payload_body, _damping_setting(plant_damping, plant_model),
                           visualizer, scheduled, encoder, instance)


def _add_encoder(builder: DiagramBuilder, bench: BenchEffects, controller: LeafSystem, state,
                 size: int) -> Encoder | None:
    """The Encoder, sampled with the controller (its period and tick), or None."""
    if bench.encoder_counts is None:
        return None
    period = getattr(controller, "sample_period", 0.0)
    if period == 0:
        raise ValueError("an encoder needs a sampled controller (sample_period > 0)")
    encoder = builder.AddNamedSystem("encoder", Encoder(
        size, bench.encoder_counts, period, getattr(controller, "sample_tick", 0.0)))
    builder.Connect(state, encoder.get_input_port_state())
    return encoder


def _add_simulated_plant(builder: DiagramBuilder, model_file, controller_model: ManipulatorModel,
                         plant_time_step: float, robot: str | None, inertia_overrides,
                         payload_mass: float | None, damping, payload_body: str,
                         bench: BenchEffects | None):
    """The simulated MultibodyPlant (+ SceneGraph) from ``model_file``, checked against the
    controller's model and the bench's effects, and a ManipulatorModel of its own settings.

    Returns:
        (plant, scene_graph, plant_model, the robot's model instance or None, the bench's
        effects: BenchEffects() for None).
    """
    if not (math.isfinite(plant_time_step) and plant_time_step >= 0):
        raise ValueError(f"plant_time_step must be finite and >= 0, got {plant_time_step}")
    size = controller_model.num_coordinates
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=plant_time_step)
    source = as_model_source(model_file)
    load_model(source, plant)
    plant.Finalize()
    plant.set_name("plant")
    instance = None if robot is None else robot_instance(plant, robot)
    scope = instance_scope(instance)
    if plant.num_velocities(*scope) != size:
        raise ValueError(f"the simulated robot has {plant.num_velocities(*scope)} coordinates, "
                         f"the controller's model {size}")
    plant_model = ManipulatorModel.from_file(source, payload_mass,
                                             end_effector=controller_model.end_effector_frame
                                             .body().name(),
                                             inertia_overrides=dict(inertia_overrides or {}),
                                             payload_body=payload_body, damping=damping,
                                             robot=robot)
    bench = bench or BenchEffects()
    if instance is not None and bench != BenchEffects():
        raise ValueError("the bench's effects need a plant that holds the robot alone")
    return plant, scene_graph, plant_model, instance, bench


def _damping_setting(damping, plant_model: ManipulatorModel) -> np.ndarray | None:
    """The simulated D_f per joint written into each Context, or None (the file's)."""
    return None if damping is None else plant_model.damping().diagonal()


def _gravity_compensation(controller_model: ManipulatorModel) -> LeafSystem:
    """Drake's C++ gravity compensation with the controller model's parameters (its Context
    holds the inertia and payload settings): the same g(q) as GravityCompensation, which a
    controller's model that is one instance of a larger plant takes instead."""
    if controller_model.model_instance is None:
        return InverseDynamics(controller_model.plant,
                               InverseDynamics.InverseDynamicsMode.kGravityCompensation,
                               controller_model.context)
    return GravityCompensation(controller_model)


def _add_control(builder: DiagramBuilder, controller: LeafSystem,
                 controller_model: ManipulatorModel, feedforward_times,
                 zero_order_hold_feedforward: bool, desired_state, desired_trajectory):
    """Adds the controller, the gravity compensation, the FeedforwardSource, the desired
    state's source and the torque sum, in this order (unconnected).

    Returns:
        (gravity compensation, feedforward, desired source, adder).
    """
    size = controller_model.num_coordinates
    builder.AddSystem(controller)
    gravity = builder.AddNamedSystem("gravity_compensation",
                                     _gravity_compensation(controller_model))
    feedforward = builder.AddNamedSystem("feedforward", FeedforwardSource(
        size, feedforward_times, zero_order_hold=zero_order_hold_feedforward))
    desired_source = builder.AddNamedSystem("desired_state", _desired_source(
        size, desired_state, desired_trajectory))
    adder = builder.AddNamedSystem("torque_sum", Adder(3, size))
    return gravity, feedforward, desired_source, adder


def _desired_source(size: int, desired_state, desired_trajectory: Trajectory | None):
    """A ConstantVectorSource of ``desired_state`` or a TrajectorySource of the trajectory."""
    if desired_trajectory is not None:
        return TrajectorySource(desired_trajectory)
    desired = np.asarray(desired_state, dtype=float)
    if desired.shape != (2 * size,):
        raise ValueError(f"desired_state must have {2 * size} entries, got {desired.shape}")
    return ConstantVectorSource(desired)


def _add_actuation(builder: DiagramBuilder, bench: BenchEffects, plant, plant_model,
                   instance, torque):
    """Connects the generalized torque ``torque`` (an output port) to the plant's actuation:
    through the rotor (PitchCommand -> PitchServo -> RotorTorque) with the bench's
    actuator, else through B^T where the actuators are not the joints; adds the pivot
    friction.

    Returns:
        (the PitchCommand or None, the port of the torque the actuators apply: the rotor's
        output, or ``torque`` itself).
    """
    size = plant_model.num_coordinates
    scope = instance_scope(instance)
    if bench.friction is not None:
        friction = builder.AddNamedSystem("pivot_friction", CoulombFriction(size, bench.friction))
        builder.Connect(plant.get_state_output_port(*scope), friction.get_input_port())
        builder.Connect(friction.get_output_port(),
                        plant.get_applied_generalized_force_input_port())
    actuation = plant_model.actuation_matrix
    actuation_port = plant.get_actuation_input_port(*scope)
    bench.check_robot(actuation)
    if bench.actuator is not None:
        pitch_command = builder.AddNamedSystem("pitch_command", PitchCommand(bench.actuator))
        servo = builder.AddNamedSystem("pitch_servo", PitchServo(bench.actuator))
        rotor = builder.AddNamedSystem("rotor", RotorTorque(bench.actuator))
        builder.Connect(torque, pitch_command.get_input_port())
        builder.Connect(pitch_command.get_output_port(), servo.get_input_port())
        builder.Connect(servo.get_output_port(), rotor.get_input_port())
        builder.Connect(rotor.get_output_port(), actuation_port)
        return pitch_command, rotor.get_output_port()
    if np.array_equal(actuation, np.eye(size)):
        builder.Connect(torque, actuation_port)
    else:
        to_actuators = builder.AddNamedSystem("to_actuators", MatrixGain(actuation.T))
        builder.Connect(torque, to_actuators.get_input_port())
        builder.Connect(to_actuators.get_output_port(), actuation_port)
    return None, torque
