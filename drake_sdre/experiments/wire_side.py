"""A scenario on the wire: the controller's side (a control diagram stepped one reading at
a time, docs/method.md §14) and the simulated robot's plant.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.controller_side import build_controller_side
from drake_sdre.experiments.controllers import _controller_model, _inertia_overrides, _scaling_limit
from drake_sdre.experiments.desired_motion import _desired_motion
from drake_sdre.experiments.diagram import (
    ControlDiagram,
    RobotPlant,
    build_control_diagram,
    build_robot_plant,
)
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trial_grid import _grid
from drake_sdre.learning.rules import LearningRule
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.sample_timing import SampleTiming

__all__ = [
    "WireExperiment",
    "build_simulated_robot",
    "build_wire_experiment",
]


@dataclasses.dataclass
class WireExperiment:
    """A scenario's controller for a robot on the wire (``drake-sdre serve``).

    Attributes:
        scenario: the settings (a continuous controller sampled at wire.status_period).
        control: the control diagram.
        model: the controller's model.
        initial_state: each trial's start x(0) = [q; v].
        grid: the table grid: times (s), or sample numbers under a SampleTiming.
        rule: the learning rule.
        sample_period: h (s).
        sample_timing: the bench's irregular sampling, or None.
        tracking: whether the trials track a trajectory.
        scaling_limit: r_max of a saturating r law, or None.
    """

    scenario: Scenario
    control: ControlDiagram
    model: ManipulatorModel
    initial_state: np.ndarray
    grid: np.ndarray
    rule: LearningRule
    sample_period: float
    sample_timing: SampleTiming | None
    tracking: bool
    scaling_limit: float | None


def _sampled_on_the_wire(scenario: Scenario) -> Scenario:
    """``scenario`` with a continuous controller sampled at wire.status_period."""
    if scenario.controller.sample_period > 0:
        return scenario
    return dataclasses.replace(scenario, controller=dataclasses.replace(
        scenario.controller, sample_period=scenario.wire.status_period))


def build_wire_experiment(scenario: Scenario) -> WireExperiment:
    """Builds the controller's side of a scenario for the wire; every bad setting raises
    ScenarioError first. A continuous controller is sampled at wire.status_period."""
    side = build_controller_side(_sampled_on_the_wire(scenario))
    scenario, timing = side.scenario, side.timing
    try:
        control = build_control_diagram(side.model, side.controller, side.grid,
                                        zero_order_hold_feedforward=timing is not None,
                                        **side.desired)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    grid = side.grid if timing is None else np.arange(timing.samples + 1, dtype=float)
    return WireExperiment(scenario, control, side.model, side.initial_state, grid, side.rule,
                          scenario.controller.sample_period, timing,
                          side.trajectory is not None, _scaling_limit(scenario))


def build_simulated_robot(scenario: Scenario) -> tuple[RobotPlant, np.ndarray]:
    """The scenario's simulated robot (``drake-sdre sim-robot``) and its x(0); every bad
    setting raises ScenarioError first."""
    model = _controller_model(scenario)
    initial, _, _, _ = _desired_motion(scenario, model, _grid(scenario,
                                                               model.num_coordinates))
    try:
        robot = build_robot_plant(scenario.model.source(), model,
                                  plant_inertia_overrides=_inertia_overrides(scenario),
                                  plant_payload_mass=scenario.mismatch.plant_payload_mass,
                                  plant_damping=scenario.mismatch.plant_damping,
                                  plant_time_step=scenario.model.plant_time_step,
                                  bench=scenario.bench.effects(), robot=scenario.model.robot)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    return robot, initial
