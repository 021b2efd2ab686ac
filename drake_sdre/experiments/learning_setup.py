"""A scenario's learning rule (checked), and the model loop the model-based rules linearise
(docs/method.md §15).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from collections.abc import Callable

import numpy as np

from drake_sdre.control.arm_weights import ArmWeights
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.closed_loop_linearization import ModelLoopLinearizer
from drake_sdre.experiments.controllers import _controller, _inertia_overrides, _matrix
from drake_sdre.experiments.diagram import build_controlled_plant
from drake_sdre.experiments.settings import (
    ControllerKind,
    LearningKind,
    LiftedLinearization,
    Scenario,
)
from drake_sdre.learning.lifted_model import LiftedTrial, end_refinement
from drake_sdre.learning.rules import (
    LearningRule,
    NewtonRule,
    NoLearning,
    NormOptimalRule,
    PDTypeRule,
    RegulationRule,
    TrackingRule,
    check_newton_step,
    check_norm_optimal_weights,
)
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.learning.trial_linearization import FrozenGainLinearizer
from drake_sdre.model.dynamics import ManipulatorModel

__all__ = [
    "MODEL_BASED_RULES",
    "ModelLoop",
    "build_model_loop",
    "learning_rule",
]


MODEL_BASED_RULES = (LearningKind.NORM_OPTIMAL, LearningKind.NEWTON)


@dataclasses.dataclass
class ModelLoop:
    """What the model-based rules linearise (docs/method.md §15).

    Attributes:
        linearizer: the model loop's ModelLoopLinearizer, or the FrozenGainLinearizer.
        grid: the table's grid (K,): times, or sample numbers under a SampleTiming.
        spacing: the grid's step in time (s): grid_step, or the nominal sample period.
        hold: the table is held between columns (indexed by sample).
        tracking: the trials track a trajectory.
    """

    linearizer: ModelLoopLinearizer | FrozenGainLinearizer
    grid: np.ndarray
    spacing: float
    hold: bool
    tracking: bool

    def nodes(self, node_step: float) -> np.ndarray:
        """The nodes' indices: every round(node_step / spacing) grid points and the last,
        the first and the last interval halved and halved again down to one grid step:
        the loop changes fastest at the trial's ends (the filter's start; the gains as the
        time to go vanishes), docs/method.md §15."""
        last = self.grid.size - 1
        stride = max(1, round(node_step / self.spacing))
        nodes = set(range(0, last, stride)) | {last}
        first_span, last_span = min(stride, last), last - max(nodes - {last})
        nodes |= set(_halvings(first_span)) | {last - step for step in _halvings(last_span)}
        return np.array(sorted(nodes))

    def linearize(self, table: np.ndarray, nodes: np.ndarray, trial: TrialData | None = None,
                  *, node_step: float) -> LiftedTrial:
        """The loop linearised along the trial of ``table`` (``trial``, the one it ran) at
        ``nodes`` and at the points ``end_refinement`` grades towards t_f (docs/method.md
        §15): the model loop's or, with a FrozenGainLinearizer, the measured trial's."""
        times = self.linearizer.table_times
        points = np.setdiff1d(end_refinement(times[-1], self.spacing, node_step), times[nodes])
        if isinstance(self.linearizer, FrozenGainLinearizer):
            return self.linearizer(table, nodes, points, trial)
        return self.linearizer(table, nodes, points)


def _halvings(span: int) -> list[int]:
    """span // 2, span // 4, ... down to 1 (grid steps)."""
    steps = []
    while (span := span // 2) >= 1:
        steps.append(span)
    return steps


def _model_based_rule(scenario: Scenario, model_loop: ModelLoop | None,
                      weights: ArmWeights | None = None) -> LearningRule | None:
    """A model-based rule (checked); None where only its settings are checked."""
    settings = scenario.learning
    if not (math.isfinite(settings.lifted_node_step) and settings.lifted_node_step > 0):
        raise ValueError(f"lifted_node_step must be > 0, got {settings.lifted_node_step}")
    if settings.rule is LearningKind.NEWTON:
        check_newton_step(settings.newton_step)
        if scenario.motion.trajectory_duration > 0:
            raise ScenarioError("learning 'newton' is for regulation (it moves the table's "
                                "constant part against the final error); track with "
                                "'norm_optimal' or 'tracking'")
    else:
        check_norm_optimal_weights(settings.norm_position_weight,
                                   settings.norm_velocity_weight, settings.norm_input_weight)
    if model_loop is None:
        return None
    nodes = model_loop.nodes(settings.lifted_node_step)
    linearize = functools.partial(model_loop.linearize, node_step=settings.lifted_node_step)
    if settings.rule is LearningKind.NEWTON:
        return NewtonRule(linearize, nodes, settings.newton_step)
    return NormOptimalRule(linearize, model_loop.grid, nodes,
                           hold=model_loop.hold, tracking=model_loop.tracking,
                           position_weight=settings.norm_position_weight,
                           velocity_weight=settings.norm_velocity_weight,
                           input_weight=settings.norm_input_weight,
                           input_scale=(1.0 if weights is None else
                                        1.0 / np.diag(weights.position_gain) ** 2))


def learning_rule(scenario: Scenario, desired_torque: np.ndarray | None = None,
                  size: int = 3, model_loop: ModelLoop | None = None,
                  weights: ArmWeights | None = None) -> LearningRule | None:
    """The scenario's learning rule (checked).

    Args:
        scenario: the settings.
        desired_torque: S_d on the grid (N x K), for the tracking rule.
        size: N.
        model_loop: the model loop, for the model-based rules (without it their settings
            are checked and None is returned).
        weights: the weights sized to the arm, or None: with them norm_input_weight is
            relative, R_i = norm_input_weight / (omega^2 N_ii)^2 (docs/method.md §16).
    """
    settings = scenario.learning
    try:
        if settings.rule in MODEL_BASED_RULES:
            return _model_based_rule(scenario, model_loop, weights)
        if settings.rule is LearningKind.REGULATION:
            return RegulationRule(settings.beta_R, settings.alpha_L,
                                  settings.position_only_correction)
        if settings.rule is LearningKind.NONE:
            return NoLearning()
        if settings.rule is LearningKind.PD_TYPE:
            # A table indexed by sample has the mean interval for its step.
            step = (scenario.bench.mean_interval if scenario.bench.irregular_sampling
                    else scenario.grid_step)
            return PDTypeRule(_matrix(settings, "ilc_gain_P", size),
                              _matrix(settings, "ilc_gain_D", size),
                              grid_step=step,
                              lookahead=settings.lookahead_samples,
                              cutoff_hz=settings.q_filter_cutoff)
        if desired_torque is None:
            raise ScenarioError("learning 'tracking' needs a trajectory "
                                "(trajectory_duration > 0)")
        return TrackingRule(settings.beta_T, desired_torque)
    except ScenarioError:
        raise
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def build_model_loop(scenario: Scenario, model: ManipulatorModel, grid: np.ndarray,
                     initial_state: np.ndarray, desired: dict, tracking: bool) -> ModelLoop:
    """The model loop of the model-based rules (docs/method.md §15): the diagram around the
    controller's model (its payload, damping and inertias; no bench) with the scenario's
    controller made continuous, the table on the grid in time (under a SampleTiming the
    nominal clock k h, held between samples); under ``lifted_linearization: frozen_gains``
    no diagram, the controller's model linearised along each measured trial instead."""
    timing = scenario.bench.timing()
    spacing = scenario.controller.sample_period if timing is not None else scenario.grid_step
    table_grid = grid if timing is None else np.arange(timing.samples + 1, dtype=float)
    times = table_grid * spacing if timing is not None else table_grid
    if scenario.learning.lifted_linearization is LiftedLinearization.FROZEN_GAINS:
        computed_torque = scenario.controller.kind is ControllerKind.INVERSE_DYNAMICS
        return ModelLoop(FrozenGainLinearizer(model, times, hold=timing is not None,
                                              computed_torque=computed_torque),
                         table_grid, spacing, timing is not None, tracking)
    continuous = dataclasses.replace(
        scenario, controller=dataclasses.replace(scenario.controller, sample_period=0.0),
        model=dataclasses.replace(scenario.model, plant_time_step=0.0),
        bench=dataclasses.replace(scenario.bench, irregular_sampling=False))
    if scenario.controller.kind is ControllerKind.INVERSE_DYNAMICS:
        raise ScenarioError("controller inverse_dynamics learns model-based with "
                            "learning.lifted_linearization: frozen_gains")
    controller = _controller(continuous, model)
    try:
        loop = build_controlled_plant(
            scenario.model.controller_source(), model, controller, times,
            plant_inertia_overrides=_inertia_overrides(scenario),
            plant_payload_mass=scenario.mismatch.controller_payload_mass,
            plant_damping=scenario.mismatch.controller_damping,
            zero_order_hold_feedforward=timing is not None,
            robot=scenario.model.controller_robot(), **desired)
        linearizer = ModelLoopLinearizer(loop, initial_state, times, hold=timing is not None,
                                         simulator_config=copy.deepcopy(scenario.simulator))
    except ValueError as error:
        raise ScenarioError(f"learning {scenario.learning.rule}: {error}") from None
    return ModelLoop(linearizer, table_grid, spacing, timing is not None, tracking)


def _model_loop_for(scenario: Scenario, size: int, built: ModelLoop | None,
                    build: Callable[[], ModelLoop]) -> ModelLoop | None:
    """The model loop a model-based rule needs: ``built`` if there is one of the asked
    linearisation, else ``build()``, the rule's settings checked first (the loop costs a
    diagram); ``built`` as it is for any other rule."""
    if scenario.learning.rule not in MODEL_BASED_RULES:
        return built
    learning_rule(scenario, None, size)
    frozen = scenario.learning.lifted_linearization is LiftedLinearization.FROZEN_GAINS
    if built is not None and isinstance(built.linearizer, FrozenGainLinearizer) == frozen:
        return built
    return build()
