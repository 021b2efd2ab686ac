"""From a Scenario to a built diagram, a TrialRunner and a learning rule, and back to files."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from drake_sdre.diagram import ControlledPlant, build_controlled_plant
from drake_sdre.dynamics import ManipulatorModel, literal_spherical_arm_inertias
from drake_sdre.gains import RLawOptions
from drake_sdre.kinematics import SphericalArmGeometry
from drake_sdre.learning import LearningRule, NoLearning, RegulationRule
from drake_sdre.model_files import MODELS_DIRECTORY
from drake_sdre.scenario import Scenario, ScenarioError
from drake_sdre.systems import PDController, PDParameters, SDDREController, SDDREParameters
from drake_sdre.trials import TrialHistory, TrialRunner, default_simulator_config


def _urdf_path(scenario: Scenario) -> Path:
    path = Path(scenario.urdf)
    return path if path.is_absolute() or path.exists() else MODELS_DIRECTORY / scenario.urdf


def _joint_targets(scenario: Scenario, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(q(0), q_target) from the joint-space settings or, for the arm, by IK."""
    if scenario.initial_position or scenario.target_position:
        pairs = (("initial_position", scenario.initial_position),
                 ("target_position", scenario.target_position))
        joints = []
        for key, value in pairs:
            if len(value) != size:
                raise ScenarioError(f"{key} must have {size} entries, got {len(value)}")
            joints.append(np.asarray(value, dtype=float))
        return joints[0], joints[1]
    if size != 3 or len(scenario.start) != 3 or len(scenario.target) != 3:
        raise ScenarioError("start and target (Cartesian, m) need the 3-DoF arm; give "
                            "initial_position and target_position for other models")
    geometry = SphericalArmGeometry()
    try:
        return (geometry.inverse(scenario.start, scenario.elbow),
                geometry.inverse(scenario.target, scenario.elbow))
    except ValueError as error:
        raise ScenarioError(f"inverse kinematics: {error}") from None


def _grid(scenario: Scenario) -> np.ndarray:
    steps = scenario.t_final / scenario.grid_step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ScenarioError(f"grid_step {scenario.grid_step} does not divide t_final "
                            f"{scenario.t_final}")
    return np.linspace(0.0, scenario.t_final, round(steps) + 1)


def _matrix(scenario: Scenario, key: str, size: int) -> np.ndarray:
    value = np.asarray(getattr(scenario, key), dtype=float)
    if value.shape != (size, size):
        raise ScenarioError(f"{key} must be {size}x{size} (or its diagonal), got {value.shape}")
    return value


def sddre_parameters(scenario: Scenario, size: int) -> SDDREParameters:
    """The controller's tunables from the scenario (checked)."""
    try:
        return SDDREParameters(
            Q=_matrix(scenario, "Q", 2 * size),
            F=scenario.resolved_final_weight(), R0=_matrix(scenario, "R0", size),
            r0=scenario.resolved_r0(), rho1=scenario.rho1, rho2_bar=scenario.resolved_rho2_bar(),
            t_final=scenario.t_final, gain_mode=scenario.gain_mode,
            riccati_weight=scenario.riccati_weight,
            r_law=RLawOptions(scenario.r_law, scenario.norm, scenario.r_max_over_r0,
                              scenario.eigenvalue_floor, scenario.time_to_go_floor),
            derivative_time_constant=scenario.derivative_time_constant)
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def learning_rule(scenario: Scenario) -> LearningRule:
    """The scenario's learning rule (checked)."""
    try:
        if scenario.learning == "regulation":
            return RegulationRule(scenario.beta_R, scenario.alpha_L,
                                  scenario.position_only_correction)
        if scenario.learning == "none":
            return NoLearning()
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    raise ScenarioError(f"learning {scenario.learning!r} needs a tracking scenario")


@dataclasses.dataclass
class Experiment:
    """A scenario with its built diagram, trial runner and learning rule."""

    scenario: Scenario
    controlled: ControlledPlant
    runner: TrialRunner
    rule: LearningRule

    def run(self, progress=None) -> TrialHistory:
        """Runs the scenario's trials."""
        return self.runner.run(self.scenario.trials, self.rule, progress=progress)


def build_experiment(scenario: Scenario, meshcat=None) -> Experiment:
    """Builds everything a scenario needs; every bad setting raises ScenarioError first.

    Args:
        scenario: the settings.
        meshcat: a Meshcat instance, or None (no visualizer).
    """
    urdf = _urdf_path(scenario)
    overrides = literal_spherical_arm_inertias() if scenario.literal_inertias else None
    try:
        model = ManipulatorModel.from_urdf(urdf, scenario.controller_payload_mass,
                                           inertia_overrides=overrides)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    size = model.num_coordinates
    initial, target = _joint_targets(scenario, size)
    grid = _grid(scenario)
    rule = learning_rule(scenario)
    if scenario.controller == "sddre":
        controller = SDDREController(model, sddre_parameters(scenario, size))
    else:
        try:
            controller = PDController(PDParameters(_matrix(scenario, "Kp", size),
                                                   _matrix(scenario, "Kd", size)))
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    controller.set_name("controller")
    try:
        controlled = build_controlled_plant(
            urdf, model, controller, grid,
            desired_state=np.concatenate([target, np.zeros(size)]),
            plant_inertia_overrides=overrides, plant_payload_mass=scenario.plant_payload_mass,
            meshcat=meshcat)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    saturating = scenario.controller == "sddre" and scenario.r_law == "saturation"
    scaling_limit = scenario.r_max_over_r0 * scenario.resolved_r0() if saturating else None
    runner = TrialRunner(controlled, np.concatenate([initial, np.zeros(size)]),
                         scenario.t_final, grid,
                         simulator_config=default_simulator_config(scenario.accuracy),
                         scaling_limit=scaling_limit)
    return Experiment(scenario, controlled, runner, rule)


def summary(scenario: Scenario, history: TrialHistory) -> dict:
    """The summary.json content of SPEC.md §12."""
    return {"scenario": scenario.name, "config": scenario.as_config(),
            "trials": [record.as_summary() for record in history.records]}


def write_results(directory: str | Path, scenario: Scenario, history: TrialHistory) -> Path:
    """Writes summary.json, history.npz and the plots into ``directory``; returns it."""
    from drake_sdre import plots

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    text = json.dumps(summary(scenario, history), indent=2, allow_nan=False)
    (directory / "summary.json").write_text(text + "\n")
    history.save(directory / "history.npz")
    plots.write_trial_plots(directory, history, scenario.name)
    return directory


def final_error_at(history: TrialHistory, trial: int) -> float:
    """The final end-effector error (m) of ``trial`` (1-based), NaN if it did not run/finish."""
    if trial > len(history.records) or history.records[trial - 1].status != "ok":
        return math.nan
    return history.records[trial - 1].final_ee_error_m
