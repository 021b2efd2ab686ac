"""What the simulation's and the wire's builders both make of a scenario before their
diagram: the scenario sized to the model, the grid, x(0), the desired motion, the learning
rule and the named controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_sdre.control.arm_weights import ArmWeights
from drake_sdre.experiments.controllers import _controller, _controller_model
from drake_sdre.experiments.desired_motion import _desired_motion
from drake_sdre.experiments.learning_setup import (
    ModelLoop,
    _model_loop_for,
    build_model_loop,
    learning_rule,
)
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trajectory import JointTrajectory
from drake_sdre.experiments.trial_grid import _grid
from drake_sdre.experiments.weight_sizing import _motion_sizing, _sized
from drake_sdre.learning.rules import LearningRule
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.sample_timing import SampleTiming

__all__ = [
    "ControllerSide",
    "build_controller_side",
]


@dataclasses.dataclass
class ControllerSide:
    """What both builders make of a scenario before the diagram: the scenario sized to
    the model, the controller's model, the table grid (s), x(0), the desired-state keyword,
    the trajectory (or None), the learning rule, the named controller, the bench's timing."""

    scenario: Scenario
    model: ManipulatorModel
    grid: np.ndarray
    initial_state: np.ndarray
    desired: dict
    trajectory: JointTrajectory | None
    rule: LearningRule
    controller: object
    timing: SampleTiming | None
    model_loop: ModelLoop | None
    sizing: tuple[np.ndarray, np.ndarray]
    weights: ArmWeights | None


def build_controller_side(scenario: Scenario) -> ControllerSide:
    """The controller's side of ``scenario`` (checked: every bad setting a ScenarioError)."""
    model = _controller_model(scenario)
    size = model.num_coordinates
    grid = _grid(scenario, size)
    initial, desired, trajectory, desired_torque = _desired_motion(scenario, model, grid)
    sizing = _motion_sizing(model, initial, desired, trajectory)
    scenario, weights = _sized(scenario, model, *sizing)
    model_loop = _model_loop_for(scenario, size, None, lambda: build_model_loop(
        scenario, model, grid, initial, desired, trajectory is not None))
    rule = learning_rule(scenario, desired_torque, size, model_loop, weights)
    controller = _controller(scenario, model, weights, trajectory)
    controller.set_name("controller")
    return ControllerSide(scenario, model, grid, initial, desired, trajectory, rule,
                           controller, scenario.bench.timing(), model_loop, sizing, weights)
