"""From a Scenario to a built Experiment (every bad setting a ScenarioError first), and the
checks that need the model without building a diagram.
"""

from __future__ import annotations

import copy

import numpy as np

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.controller_side import build_controller_side
from drake_sdre.experiments.controllers import (
    _INVERSE_DYNAMICS_NEEDS_BANDWIDTH,
    _controller_model,
    _inertia_overrides,
    _pd_parameters,
    _scaling_limit,
    sddre_parameters,
)
from drake_sdre.experiments.desired_motion import _joint_targets, _tracking_trajectory
from drake_sdre.experiments.diagram import build_controlled_plant
from drake_sdre.experiments.experiment import Experiment
from drake_sdre.experiments.learning_setup import learning_rule
from drake_sdre.experiments.settings import ControllerKind, LearningKind, Scenario
from drake_sdre.experiments.trial_grid import _grid
from drake_sdre.experiments.trials import TrialRunner
from drake_sdre.experiments.weight_sizing import _sizing_path, sized_to_model

__all__ = [
    "build_experiment",
    "check_scenario",
]


def check_scenario(scenario: Scenario) -> None:
    """Checks every setting that needs the model, without building a diagram.

    Loads the controller's model (strict parsing), the joint targets and the controller's
    tunables and learning constants; raises ScenarioError on the first bad one.
    """
    model = _controller_model(scenario)
    size = model.num_coordinates
    grid = _grid(scenario, size)
    motion = scenario.motion
    if motion.trajectory_duration == 0:
        initial, target = _joint_targets(scenario, model)
        path, step = _sizing_path(initial, target), initial - target
    else:
        trajectory = _tracking_trajectory(scenario, model, grid[::50])
        path, step = trajectory.position.T, np.zeros(size)
    scenario = sized_to_model(scenario, model, path, step)
    if scenario.controller.kind is ControllerKind.SDDRE:
        sddre_parameters(scenario, size)
    elif scenario.controller.kind is ControllerKind.PD:
        _pd_parameters(scenario, size)
    elif scenario.controller.bandwidth == 0:
        raise ScenarioError(_INVERSE_DYNAMICS_NEEDS_BANDWIDTH)
    if scenario.learning.rule is not LearningKind.TRACKING:
        learning_rule(scenario, None, size)
    try:
        scenario.bench.effects().check_robot(model.actuation_matrix)
    except ValueError as error:
        raise ScenarioError(f"bench.actuator: {error}") from None


def build_experiment(scenario: Scenario, meshcat=None) -> Experiment:
    """Builds everything a scenario needs; every bad setting raises ScenarioError first.

    The controller's model and the simulated plant are separate plants from the same
    model file, each with its own payload mass and damping (docs/method.md §1).

    Args:
        scenario: the settings.
        meshcat: a Meshcat instance, or None (no visualizer).
    """
    model_file = scenario.model.source()
    overrides = _inertia_overrides(scenario)
    side = build_controller_side(scenario)
    scenario, model, grid, timing = side.scenario, side.model, side.grid, side.timing
    try:
        controlled = build_controlled_plant(
            model_file, model, side.controller, grid, plant_inertia_overrides=overrides,
            plant_payload_mass=scenario.mismatch.plant_payload_mass,
            plant_damping=scenario.mismatch.plant_damping,
            plant_time_step=scenario.model.plant_time_step,
            bench=scenario.bench.effects(), zero_order_hold_feedforward=timing is not None,
            robot=scenario.model.robot, meshcat=meshcat, **side.desired)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    # Under irregular sampling each trial has its own instants and the table is indexed
    # by sample (docs/method.md §10).
    span = {"sample_timing": timing} if timing is not None else {
        "t_final": scenario.t_final, "grid": grid}
    try:
        runner = TrialRunner(controlled, side.initial_state,
                             simulator_config=copy.deepcopy(scenario.simulator),
                             bounds=scenario.divergence.bounds(),
                             tracking=side.trajectory is not None,
                             scaling_limit=_scaling_limit(scenario), **span)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    return Experiment(scenario, controlled, runner, side.rule, side.trajectory,
                      side.model_loop, (side.grid, side.initial_state, side.desired),
                      side.sizing, side.weights)
