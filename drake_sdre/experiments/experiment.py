"""A built experiment: its diagram, trial runner and learning rule; its trials run, and
its tunables retuned on the built diagram (docs/method.md §6).
"""

from __future__ import annotations

import dataclasses

from drake_sdre.control.arm_weights import ArmWeights
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.closed_loop_linearization import ModelLoopLinearizer
from drake_sdre.experiments.controllers import _scaling_limit, _write_tunables
from drake_sdre.experiments.diagram import ControlledPlant
from drake_sdre.experiments.learning_setup import (
    ModelLoop,
    _model_loop_for,
    build_model_loop,
    learning_rule,
)
from drake_sdre.experiments.settings import LearningKind, Scenario, tunable_settings
from drake_sdre.experiments.trajectory import JointTrajectory
from drake_sdre.experiments.trial_grid import results_bytes
from drake_sdre.experiments.trials import KeptLogs, TrialHistory, TrialRunner, TrialSink
from drake_sdre.experiments.weight_sizing import _sized
from drake_sdre.learning.rules import LearningRule
from drake_sdre.systems import InverseDynamicsBaseline

__all__ = [
    "Experiment",
]


@dataclasses.dataclass
class Experiment:
    """A scenario with its built diagram, trial runner and learning rule.

    Attributes:
        trajectory: the desired joint trajectory on the grid (tracking), or None.
        sizing: the poses and the initial error the weights are sized from.
        arm_weights: the weights sized to the arm under controller.bandwidth, or None.
    """

    scenario: Scenario
    controlled: ControlledPlant
    runner: TrialRunner
    rule: LearningRule
    trajectory: JointTrajectory | None = None
    model_loop: ModelLoop | None = None
    loop_inputs: tuple = ()  # build_model_loop's grid, x(0) and desired-state keyword
    sizing: tuple = ()
    arm_weights: ArmWeights | None = None

    def run(self, progress=None, *, resumed: TrialHistory | None = None,
            on_trial: TrialSink | None = None) -> TrialHistory:
        """Runs the scenario's trials (``TrialRunner.run``: ``resumed`` carries on an
        interrupted run, ``on_trial`` stores each trial as it ends)."""
        return self.runner.run(self.scenario.trials, self.rule, progress=progress,
                               resumed=resumed, on_trial=on_trial)

    def results_bytes(self, kept: KeptLogs = KeptLogs.ALL) -> int:
        """``results_bytes`` for this scenario's trials."""
        return results_bytes(self.scenario.trials, self.runner.size, self.runner.grid.size,
                             kept)

    def can_retune(self, scenario: Scenario) -> bool:
        """Whether ``scenario`` differs from this one in tunable settings only
        (``drake_sdre.experiments.settings.tunable_settings``). Drake's inverse dynamics
        controller holds its gains from build, so under it the bandwidth and damping ratio
        are structural."""
        mine, theirs = self.scenario.settings(), scenario.settings()
        tunable = tunable_settings() | {"name", "description"}
        if isinstance(self.controlled.controller, InverseDynamicsBaseline):
            tunable -= {"controller.bandwidth", "controller.damping_ratio"}
        return all(mine[key] == theirs[key] for key in mine if key not in tunable)

    def retune(self, scenario: Scenario) -> None:
        """Switches this built diagram to ``scenario`` by writing its tunables into the
        Context (docs/method.md §6): no diagram is rebuilt (Python systems are never freed in
        drake 1.51). The results equal those of a freshly built experiment.

        Raises:
            ScenarioError: a structural setting differs, or a tunable is bad.
        """
        model = self.controlled.controller_model
        size = model.num_coordinates
        scenario, weights = _sized(scenario, model, *self.sizing)
        if not self.can_retune(scenario):
            raise ScenarioError("only tunable settings may differ on a built experiment")
        desired_torque = (self.trajectory.desired_torque(self.controlled.controller_model)
                          if self.trajectory is not None
                          and scenario.learning.rule is LearningKind.TRACKING
                          else None)
        self.model_loop = _model_loop_for(scenario, size, self.model_loop, lambda: (
            build_model_loop(scenario, self.controlled.controller_model, *self.loop_inputs,
                             self.trajectory is not None)))
        rule = learning_rule(scenario, desired_torque, size, self.model_loop, weights)
        _write_tunables(self.controlled.controller, self.runner.simulator.get_mutable_context(),
                        scenario, size)
        if self.model_loop is not None and isinstance(self.model_loop.linearizer,
                                                      ModelLoopLinearizer):
            loop = self.model_loop.linearizer
            _write_tunables(loop.controller, loop.root_context, scenario, size)
        self.runner.scaling_limit = _scaling_limit(scenario)
        self.runner.bounds = scenario.divergence.bounds()
        self.runner.sample_timing = scenario.bench.timing()
        self.rule = rule
        self.scenario = scenario
        self.arm_weights = weights
