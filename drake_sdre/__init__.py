"""drake-sdre: PD-type SDRE/SDDRE control with iterative learning, on Drake.

The names in ``__all__`` are the public face, stable within a minor version: the robot
model, the controller's numerics, the learning rules, the systems, the scenarios and the
experiments they build, the trial history, the results readers and tables, the figures and
the animation, the wire's node and robot, and the exceptions. Each is imported on first use,
so ``import drake_sdre`` costs nothing until a name is called. Everything else lives in the
layer subpackages, lowest first (docs/method.md §12): ``core``, ``model``, ``control``,
``learning``, ``systems``, ``experiments``, ``results``, ``wire``, ``apps``; a module may
import only from its own layer and the ones below.
"""

import importlib

__version__ = "0.1.0"

# Each public name and the module that defines it.
_HOMES = {
    # the robot model
    "ManipulatorModel": "model.dynamics",
    "literal_spherical_arm_inertias": "model.dynamics",
    "vp_pendulum_inertia": "model.dynamics",
    "ModelSource": "model.model_loading",
    "load_model": "model.model_loading",
    "parse_model_file": "model.dynamics",
    "add_model_package": "model.model_files",
    "model_path": "model.model_files",
    "solve_position": "model.inverse_kinematics",
    # the controller's numerics
    "RiccatiForm": "control.riccati",
    "care": "control.riccati",
    "sddre_gain": "control.riccati",
    "pd_type_gains": "control.gains",
    "RLaw": "control.scaling_law",
    "RLawOptions": "control.scaling_law",
    "GainMode": "control.sddre_parameters",
    "SDDREParameters": "control.sddre_parameters",
    # the learning rules
    "NewtonRule": "learning.rules",
    "NoLearning": "learning.rules",
    "NormOptimalRule": "learning.rules",
    "PDTypeRule": "learning.rules",
    "RegulationRule": "learning.rules",
    "TrackingRule": "learning.rules",
    # the Drake systems
    "FeedforwardSource": "systems",
    "GravityCompensation": "systems",
    "InverseDynamicsBaseline": "systems",
    "PDController": "systems",
    "PDParameters": "systems",
    "SDDREController": "systems",
    # the scenarios, the experiments they build, the trials
    "Scenario": "experiments.settings",
    "load_scenario": "experiments.scenario_loading",
    "scenario_names": "experiments.scenario_loading",
    "load_series": "experiments.series",
    "build_controlled_plant": "experiments.diagram",
    "build_experiment": "experiments.build",
    "check_scenario": "experiments.build",
    "Experiment": "experiments.experiment",
    "TrialHistory": "experiments.trials",
    "TrialRunner": "experiments.trials",
    "TrialStore": "results.trial_store",
    # the results: the store's readers, the tables, the figures, the animation
    "read_summary": "results.store",
    "write_results": "results.store",
    "falls_every_trial": "results.tables",
    "markdown_table": "results.tables",
    "table_row": "results.tables",
    "plots": "results.plots",
    "TrialAnimator": "results.animation",
    # the wire
    "ControllerNode": "wire",
    "SimulatedRobot": "wire",
    "build_wire_experiment": "experiments.wire_side",
    # the progress bar of run, series and sweep
    "ProgressBar": "apps.progress",
    # the exceptions
    "ModelError": "core.errors",
    "RiccatiError": "core.errors",
    "RobotFaultError": "core.errors",
    "RobotUnreachableError": "core.errors",
    "ScenarioError": "core.errors",
    "StoreError": "core.errors",
    "WireError": "core.errors",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    """Imports a public name from its module on first use (PEP 562)."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'drake_sdre' has no attribute {name!r}")
    module = importlib.import_module(f"drake_sdre.{home}")
    value = module if module.__name__.rpartition(".")[2] == name else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
