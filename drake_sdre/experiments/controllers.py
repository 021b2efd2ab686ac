"""A scenario's controller: its model, its tunables (checked) and the feedback system
(the SDDRE, the PD, or Drake's inverse dynamics controller), and the tunables written into
a built controller's Context.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.trajectories import PiecewisePolynomial

from drake_sdre.control.arm_weights import ArmWeights
from drake_sdre.control.scaling_law import RLaw
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.settings import ControllerKind, Scenario
from drake_sdre.experiments.trajectory import JointTrajectory
from drake_sdre.model.dynamics import (
    ManipulatorModel,
    ModelError,
    literal_spherical_arm_inertias,
    parse_model_file,
    vp_pendulum_inertia,
)
from drake_sdre.systems import (
    InverseDynamicsBaseline,
    PDController,
    PDParameters,
    SDDREController,
    SDDREParameters,
)

__all__ = [
    "sddre_parameters",
]


_INVERSE_DYNAMICS_NEEDS_BANDWIDTH = ("controller inverse_dynamics takes its gains from "
                                     "controller.bandwidth (> 0)")


def _matrix(group, key: str, size: int) -> np.ndarray:
    value = np.asarray(getattr(group, key), dtype=float)
    if value.shape != (size, size):
        raise ScenarioError(f"{key} must be {size}x{size} (or its diagonal), got {value.shape}")
    return value


def sddre_parameters(scenario: Scenario, size: int) -> SDDREParameters:
    """The controller's tunables from the scenario (checked)."""
    settings = scenario.controller
    try:
        return SDDREParameters(
            Q=_matrix(settings, "Q", 2 * size),
            F=settings.resolved_final_weight(), R0=_matrix(settings, "R0", size),
            r0=settings.resolved_r0(), rho1=settings.rho1,
            rho2_bar=settings.resolved_rho2_bar(), t_final=scenario.t_final,
            gain_mode=settings.gain_mode, riccati_weight=settings.riccati_weight,
            r_law=scenario.r_law.options(),
            derivative_time_constant=settings.derivative_time_constant,
            riccati_form=settings.riccati_form)
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _inertia_overrides(scenario: Scenario):
    model = scenario.model
    if model.literal_inertias and model.pendulum_com_distance is not None:
        raise ScenarioError("model.literal_inertias (the arm) and model.pendulum_com_distance "
                            "exclude each other")
    if model.literal_inertias:
        return literal_spherical_arm_inertias()
    if model.pendulum_com_distance is not None:
        try:
            return vp_pendulum_inertia(model.pendulum_com_distance,
                                       upright=_pendulum_is_upright(model.source()))
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    return None


def _pendulum_is_upright(source) -> bool:
    """Whether the model file's ``pendulum`` body has its CoM above the pivot (the inverted VP
    pendulum), so that a changed r_c keeps the CoM on its side."""
    plant = MultibodyPlant(time_step=0.0)
    try:
        parse_model_file(source, plant)
    except ModelError as error:
        raise ScenarioError(str(error)) from None
    plant.Finalize()
    if not plant.HasBodyNamed("pendulum"):
        raise ScenarioError("model.pendulum_com_distance needs a body named 'pendulum'")
    return bool(plant.GetBodyByName("pendulum").default_com()[2] > 0)


def _pd_parameters(scenario: Scenario, size: int) -> PDParameters:
    try:
        return PDParameters(_matrix(scenario.controller, "Kp", size),
                            _matrix(scenario.controller, "Kd", size))
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _controller(scenario: Scenario, model: ManipulatorModel,
                weights: ArmWeights | None = None,
                trajectory: JointTrajectory | None = None):
    """The scenario's feedback controller: the SDDRE, the PD, or Drake's inverse dynamics
    controller at the sized weights' omega (kp = omega^2, kd = 2 zeta omega; with the
    trajectory's q''_d where there is one)."""
    size = model.num_coordinates
    sample_period = scenario.controller.sample_period or scenario.model.plant_time_step
    if scenario.controller.kind is ControllerKind.INVERSE_DYNAMICS:
        if weights is None:
            raise ScenarioError(_INVERSE_DYNAMICS_NEEDS_BANDWIDTH)
        acceleration = (None if trajectory is None else PiecewisePolynomial.FirstOrderHold(
            trajectory.times, trajectory.acceleration))
        try:
            return InverseDynamicsBaseline(
                model, np.full(size, weights.omega ** 2),
                np.full(size, 2 * weights.damping_ratio * weights.omega), acceleration)
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    if scenario.controller.kind is ControllerKind.SDDRE:
        try:
            tick = scenario.bench.sample_tick if scenario.bench.irregular_sampling else 0.0
            return SDDREController(model, sddre_parameters(scenario, size),
                                   sample_period=sample_period,
                                   factor_rate=scenario.controller.factor_rate,
                                   sample_tick=tick,
                                   warm_start=scenario.controller.warm_start)
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    return PDController(_pd_parameters(scenario, size), sample_period=sample_period)


def _controller_model(scenario: Scenario) -> ManipulatorModel:
    """The controller's model: its own plant, payload and damping (docs/method.md §1)."""
    try:
        return ManipulatorModel.from_file(scenario.model.controller_source(),
                                          scenario.mismatch.controller_payload_mass,
                                          end_effector=scenario.model.end_effector,
                                          inertia_overrides=_inertia_overrides(scenario),
                                          damping=scenario.mismatch.controller_damping,
                                          robot=scenario.model.controller_robot())
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _scaling_limit(scenario: Scenario) -> float | None:
    """r_max of a saturating r law (its first saturation is recorded), else None."""
    if (scenario.controller.kind is ControllerKind.SDDRE
            and scenario.r_law.law is RLaw.SATURATION):
        return scenario.r_law.r_max_over_r0 * scenario.controller.resolved_r0()
    return None


def _write_tunables(controller, root_context, scenario: Scenario, size: int) -> None:
    """Writes the scenario's controller tunables into ``controller``'s Context."""
    if isinstance(controller, InverseDynamicsBaseline):
        return  # its gains follow the sized weights, fixed at build
    context = controller.GetMyMutableContextFromRoot(root_context)
    if isinstance(controller, SDDREController):
        controller.SetParameters(context, sddre_parameters(scenario, size))
    else:
        controller.SetParameters(context, _pd_parameters(scenario, size))
