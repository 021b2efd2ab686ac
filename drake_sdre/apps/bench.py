"""``drake-sdre bench``: the performance table, and sddre_gain's accuracy.

Per model (the 1-DoF pendulum, the 3-DoF arm, the 7-DoF arm) and per Riccati form
(eigenvector and robust, side by side, with the robust/eigenvector ratio): the median
per-call time of the numerics and of one whole controller evaluation (the gains output of
an SDDREController, recomputed: the time is nudged between calls) on the compiled path and
the NumPy path (drake_sdre.control.kernels); the floor of an evaluation, what no implementation of
the method avoids: one eigendecomposition of the 2N Hamiltonian (LAPACK's dgeev) + M(q) +
C(q, v), timed as one sequence, with the cheaper of the exact routes Drake's plant offers
(2N bias terms or one AutoDiffXd bias term: the plant floor) and with the compiled tree
kernels the controller uses (drake_sdre.model.tree_kernels: the compiled floor), and the
evaluation as a multiple of each; Drake's
FiniteHorizonLinearQuadraticRegulator for the same frozen pair and horizon as a peer;
the controller evaluations, wall time and real-time factor of one 4-s regulation trial
(median of ``trial_repeats``), also on the NumPy path, with the directional G' estimate
and on a 1 ms discrete plant with the controller sampled at 1 ms, with the median, 99th
percentile and worst controller step of the trial; the evaluations per trial of the Ġ
filter's options on the 3-DoF arm; the process's peak RSS. ``--batch N`` also runs N
trials on one built diagram and reports the RSS growth (the trial data are not kept, so
what grows is the simulator and the systems); ``--against PATH`` times the default trials
alternating this code and the checkout at PATH. Run with one BLAS thread (the CLI sets it
before numpy loads).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.systems.controllers import (
    FiniteHorizonLinearQuadraticRegulator,
    FiniteHorizonLinearQuadraticRegulatorOptions,
)
from pydrake.systems.primitives import LinearSystem
from scipy.linalg import lapack

from drake_sdre.control.gains import pd_type_gains
from drake_sdre.control.kernels import KernelPath, kernel_path, path_override
from drake_sdre.control.riccati import RiccatiForm, care, integrate_riccati_ode, sddre_gain
from drake_sdre.control.scaling_law import riccati_input_weight
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.model import tree_kernels
from drake_sdre.model.model_files import model_path

__all__ = [
    "BENCH_MODELS",
    "COMPILED_FLOOR",
    "FORMS",
    "PLANT_FLOOR",
    "TRIAL_VARIANTS",
    "ModelBench",
    "TrialBench",
    "accuracy_table",
    "alternating_comparison",
    "batch_growth",
    "bench_model",
    "format_comparison",
    "format_report",
    "median_microseconds",
    "peak_megabytes",
    "resident_megabytes",
    "run",
]

# (label, scenario, overrides): each a 4-s regulation (the pendulum's too, continuous).
BENCH_MODELS = (
    ("pendulum 1-DoF", "vp_pendulum", {"t_final": 4.0, "grid_step": 1 / 1024,
                                       "sample_period": 0.0}),
    ("arm 3-DoF", "regulation", {}),
    ("arm 7-DoF", "regulation_7dof", {}),
)


def median_microseconds(call: Callable[[], object], repeats: int = 2000) -> float:
    """Returns the median wall time of ``call()`` in microseconds over ``repeats`` calls."""
    call()
    samples = np.empty(repeats)
    for index in range(repeats):
        start = time.perf_counter_ns()
        call()
        samples[index] = time.perf_counter_ns() - start
    return float(np.median(samples)) / 1e3


def resident_megabytes() -> float:
    """The process's current resident set size (MB), from /proc (Linux)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024.0
    return float("nan")


def peak_megabytes() -> float:
    """The process's peak resident set size so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


FORMS = (RiccatiForm.EIGENVECTOR, RiccatiForm.ROBUST)

# Further trial variants beside the two forms (each with the default eigenvector form).
TRIAL_VARIANTS = {
    "directional G'": {"factor_rate": "directional"},
    "discrete 1 ms": {"plant_time_step": 1e-3},
}
NUMPY_TRIAL = "NumPy path"  # the eigenvector form on the NumPy path (drake_sdre.control.kernels)

# The Ġ filter's 5 ms pole bounds the error-controlled step (docs/method.md §11 c): what
# Drake offers against it, measured on the 3-DoF arm (pydrake binds no per-state error
# weights; its implicit schemes difference the Python systems for their Jacobians).
FILTER_OPTIONS = {
    "filter, runge_kutta3 (default)": {},
    "directional G'": {"factor_rate": "directional"},
    "stepwise filter (exact between steps)": {"factor_rate": "stepwise"},
    "filter, runge_kutta5": {"simulator.integration_scheme": "runge_kutta5"},
    "filter, bogacki_shampine3": {"simulator.integration_scheme": "bogacki_shampine3"},
    "filter, radau3 (implicit)": {"simulator.integration_scheme": "radau3"},
    "filter, implicit_euler": {"simulator.integration_scheme": "implicit_euler"},
}
FLOOR_HORIZON_S = 1.0  # the time-to-go of the timed gains (and of the FHLQR peer)
FHLQR_REPEATS = 5  # Drake's FHLQR integrates the Riccati ODE: up to a second per call


@dataclasses.dataclass
class TrialBench:
    """One 4-s regulation trial under one Riccati form or one of TRIAL_VARIANTS, with its
    controller steps' median, 99th percentile and worst wall time (µs)."""

    evaluations: int
    wall_s: float
    real_time_factor: float
    step_median_us: float = float("nan")
    step_p99_us: float = float("nan")
    step_worst_us: float = float("nan")


@dataclasses.dataclass
class ModelBench:
    """One column of the table: the per-call times (µs; a form in brackets where both
    are timed) and a trial under each form and each of TRIAL_VARIANTS."""

    label: str
    coordinates: int
    calls_us: dict[str, float]
    trials: dict[str, TrialBench]
    peak_rss_mb: float
    fhlqr_agreement: float = float("nan")
    filter_options: dict[str, TrialBench] = dataclasses.field(default_factory=dict)


def _controller_evaluation(experiment, q: np.ndarray, v: np.ndarray) -> Callable[[], object]:
    """One recomputed evaluation of the gains port at x = [q; v] (the time nudged)."""
    controller = experiment.controlled.controller
    context = controller.CreateDefaultContext()
    size = q.size
    controller.get_input_port(0).FixValue(context, np.concatenate([q, v]))
    controller.get_input_port(1).FixValue(context, np.zeros(2 * size))
    context.get_mutable_continuous_state_vector().SetAtIndex(
        0, controller.GetParameters(context).r0)
    gains_port = controller.GetOutputPort("gains")
    clock = [1.0]

    def evaluation():
        clock[0] += 1e-9  # a new time: the cached evaluation is recomputed
        context.SetTime(clock[0])
        gains_port.Eval(context)

    return evaluation


def _trial(experiment, repeats: int) -> TrialBench:
    table = np.zeros((experiment.runner.size, experiment.runner.grid.size))
    controller = experiment.controlled.controller
    records, steps = [], np.empty(0)
    for _ in range(repeats):
        controller.record_step_times()
        records.append(experiment.runner.run_trial(table)[0])
        steps = np.concatenate([steps, controller.step_times_us()])
    controller.record_step_times(False)
    wall = statistics.median(record.wall_time_s for record in records)
    quantiles = np.percentile(steps, [50, 99, 100]) if steps.size else [float("nan")] * 3
    return TrialBench(records[0].evaluations, wall, experiment.scenario.t_final / wall,
                      *map(float, quantiles))


def _hamiltonian(A, B, Q, R) -> np.ndarray:
    """[[A, -S], [-Q, -A^T]], S = B R^-1 B^T, column-major (LAPACK's order)."""
    S = B @ np.linalg.solve(R, B.T)
    return np.asfortranarray(np.block([[A, -S], [-Q, -A.T]]))


def _autodiff_coriolis(model) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """C(q, v) = (1/2) dc/dv by one AutoDiffXd bias term (the other exact route)."""
    plant = model.plant.ToAutoDiffXd()
    context = plant.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(model.context)

    def coriolis(q, v):
        plant.SetPositions(context, np.array([AutoDiffXd(value) for value in q]))
        plant.SetVelocities(context, InitializeAutoDiff(v).ravel())
        return 0.5 * ExtractGradient(plant.CalcBiasTerm(context))

    return coriolis


def _fhlqr_gain(A, B, Q, R, F, horizon: float) -> np.ndarray:
    """Drake's FiniteHorizonLinearQuadraticRegulator's S(0) for the frozen pair (its own
    Riccati ODE integration at Drake's default accuracy), the gain K(horizon) of [E5]."""
    system = LinearSystem(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1])))
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, np.zeros(B.shape[1]))
    options = FiniteHorizonLinearQuadraticRegulatorOptions()
    options.Qf = F
    return FiniteHorizonLinearQuadraticRegulator(system, context, 0.0, horizon, Q, R,
                                                 options).S.value(0.0)


PLANT_FLOOR = "floor: eig + the plant's M + C, in sequence"
COMPILED_FLOOR = "floor: eig + compiled M and C, in sequence"


def _floor_calls(experiment, q: np.ndarray, v: np.ndarray, repeats: int) -> dict[str, float]:
    """The floor's parts and the floor itself (µs): dgeev of the Hamiltonian, M, C by each
    exact route (the plant's two and the compiled tree kernels), and eig + M + C timed as
    one sequence with the cheaper of the plant's routes and with the tree kernels."""
    model = experiment.controlled.controller_model
    controller = experiment.controlled.controller
    parameters = controller.GetParameters(controller.CreateDefaultContext())
    A, B = model.sdc(q, v)
    R = riccati_input_weight(parameters.R0, parameters.r0, parameters.r0)
    hamiltonian = _hamiltonian(A, B, parameters.Q, R)
    plant, context = model.plant, model.context
    autodiff = _autodiff_coriolis(model)
    np.testing.assert_allclose(autodiff(q, v), model.coriolis_matrix(q, v), rtol=1e-10,
                               atol=1e-12)
    tree = model.compiled_tree() if kernel_path() is KernelPath.NUMBA else None

    def mass():
        plant.SetPositions(context, q)
        return plant.CalcMassMatrix(context)

    def eigendecomposition():
        return lapack.dgeev(hamiltonian, compute_vl=0)

    def compiled_mass_and_coriolis():
        return tree_kernels.mass_and_coriolis(q, v, tree)

    calls = {
        "floor: eig of the 2N Hamiltonian (dgeev)": eigendecomposition,
        "floor: M (CalcMassMatrix)": mass,
        "floor: C by 2N bias terms": lambda: model.mass_and_coriolis_unchecked(q, v),
        "floor: C by one AutoDiffXd bias term": lambda: autodiff(q, v),
    }
    times = {name: median_microseconds(call, repeats) for name, call in calls.items()}
    bias_terms = "floor: C by 2N bias terms"
    autodiff_term = "floor: C by one AutoDiffXd bias term"
    times[bias_terms] -= times["floor: M (CalcMassMatrix)"]  # the call computes M too
    if times[bias_terms] <= times[autodiff_term]:
        cheaper = calls[bias_terms]
    else:
        def cheaper():
            return mass(), autodiff(q, v)
    compiled = "floor: M and C by the compiled tree kernels"
    times[compiled] = (float("nan") if tree is None
                       else median_microseconds(compiled_mass_and_coriolis, repeats))

    def plant_floor():
        cheaper()
        return eigendecomposition()

    def compiled_floor():
        compiled_mass_and_coriolis()
        return eigendecomposition()

    times[PLANT_FLOOR] = median_microseconds(plant_floor, repeats)
    times[COMPILED_FLOOR] = (float("nan") if tree is None
                             else median_microseconds(compiled_floor, repeats))
    return times


def bench_model(label: str, scenario_name: str, overrides: dict, repeats: int,
                trial_repeats: int, filter_options: bool = False) -> ModelBench:
    """Times the numerics and one regulation trial of one model, under each form."""
    experiments = {form: build_experiment(load_scenario(
        scenario_name, {"trials": 1, **overrides, "riccati_form": form})) for form in FORMS}
    experiment = experiments[RiccatiForm.EIGENVECTOR]
    controller = experiment.controlled.controller
    model = experiment.controlled.controller_model
    parameters = controller.GetParameters(controller.CreateDefaultContext())
    size = model.num_coordinates
    rng = np.random.default_rng(1)
    q, v = rng.uniform(-1, 1, size), rng.uniform(-1, 1, size)
    A, B = model.sdc(q, v)
    R = riccati_input_weight(parameters.R0, parameters.r0, parameters.r0)
    K = sddre_gain(A, B, parameters.Q, R, parameters.F, FLOOR_HORIZON_S)
    M = model.mass_matrix(q)
    calls = {
        "mass_matrix": lambda: model.mass_matrix(q),
        "coriolis_matrix": lambda: model.coriolis_matrix(q, v),
        "pd_type_gains": lambda: pd_type_gains(K, M, parameters.R0 / parameters.r0),
    }
    per_form = {
        "care": lambda form: functools.partial(care, A, B, parameters.Q, R, form=form),
        "sddre_gain": lambda form: functools.partial(
            sddre_gain, A, B, parameters.Q, R, parameters.F, FLOOR_HORIZON_S, form=form),
        "controller evaluation": lambda form: _controller_evaluation(experiments[form], q, v),
    }
    for name, timed in per_form.items():
        for form in FORMS:
            calls[f"{name} [{form}]"] = timed(form)
    calls_us = {name: median_microseconds(call, repeats) for name, call in calls.items()}
    with path_override(KernelPath.NUMPY):
        calls_us[f"controller evaluation [{NUMPY_TRIAL}]"] = median_microseconds(
            _controller_evaluation(experiment, q, v), repeats)
    calls_us.update(_floor_calls(experiment, q, v, repeats))
    calls_us["fhlqr (Drake, same pair and horizon)"] = median_microseconds(
        lambda: _fhlqr_gain(A, B, parameters.Q, R, parameters.F, FLOOR_HORIZON_S),
        min(FHLQR_REPEATS, repeats))
    peer = _fhlqr_gain(A, B, parameters.Q, R, parameters.F, FLOOR_HORIZON_S)
    agreement = float(np.linalg.norm(peer - K) / np.linalg.norm(K))
    trials = {str(form): _trial(experiments[form], trial_repeats) for form in FORMS}
    with path_override(KernelPath.NUMPY):
        trials[NUMPY_TRIAL] = _trial(experiment, trial_repeats)
    experiments.clear()  # free their diagrams before the variants are built
    for variant, changes in TRIAL_VARIANTS.items():
        trials[variant] = _trial(build_experiment(load_scenario(
            scenario_name, {"trials": 1, **overrides, **changes})), trial_repeats)
    options = {}
    if filter_options:
        for option, changes in FILTER_OPTIONS.items():
            options[option] = _trial(build_experiment(load_scenario(
                scenario_name, {"trials": 1, **overrides, **changes})), 1)
    return ModelBench(label, size, calls_us, trials, peak_megabytes(), agreement, options)


def batch_growth(trials: int, scenario: str = "regulation") -> dict:
    """Runs ``trials`` trials of ``scenario`` on one diagram; RSS before, after, growth (MB)."""
    experiment = build_experiment(load_scenario(scenario, {"trials": 1}))
    table = np.zeros((experiment.runner.size, experiment.runner.grid.size))
    experiment.runner.run_trial(table)
    before = resident_megabytes()
    start = time.perf_counter()
    for _ in range(trials):
        experiment.runner.run_trial(table)
    return {"trials": trials, "rss_before_mb": before, "rss_after_mb": resident_megabytes(),
            "rss_growth_mb": resident_megabytes() - before,
            "wall_s": time.perf_counter() - start}


def accuracy_table() -> list[tuple[str, dict[str, float]]]:
    """(final-weight case, {form: max relative error of sddre_gain vs integration}), on the
    3-DoF arm.

    The maximum runs over the arm's SDC at three states and tau in {0, 1e-3, 0.3, 2, 25}.
    """
    from drake_sdre.model.dynamics import ManipulatorModel

    arm = ManipulatorModel.from_file(model_path("spherical_3dof.urdf"))
    Q = 10.0 * np.diag([1, 1, 1, 2, 2, 2])
    R = 1.1 * np.eye(3)
    states = [(np.zeros(3), np.zeros(3)),
              (np.array([0.3, 0.8, -1.2]), np.array([0.5, -1.0, 2.0])),
              (np.array([-1.5, 0.1, 2.5]), np.array([-2.0, 0.3, -0.7]))]
    finals = {
        "F > K_ss": lambda K_ss: K_ss + np.eye(6),
        "F = K_ss": lambda K_ss: K_ss,
        "F = 0": lambda K_ss: np.zeros((6, 6)),
        "F < K_ss": lambda K_ss: 0.5 * K_ss,
        "F = 5 Q": lambda K_ss: 5 * Q,
    }
    rows = []
    for label, make_final in finals.items():
        worst = dict.fromkeys(map(str, FORMS), 0.0)
        for q, v in states:
            A, B = arm.sdc(q, v)
            F = make_final(care(A, B, Q, R))
            for tau in (0.0, 1e-3, 0.3, 2.0, 25.0):
                reference = integrate_riccati_ode(A, B, Q, R, F, tau)
                scale = np.linalg.norm(reference)
                for form in FORMS:
                    error = np.linalg.norm(sddre_gain(A, B, Q, R, F, tau, form=form)
                                           - reference)
                    worst[form] = max(worst[form], error / (scale if scale > 0 else 1.0))
        rows.append((label, worst))
    return rows


# Run in a fresh interpreter per version: the default trials' wall time (median of
# ``repeats`` after one warm-up trial) and one controller evaluation (median of 2000).
# Only API that both versions have: a checkout from before the layers imports its flat
# modules.
_VERSION_PROBE = r"""
import json, os, statistics, sys
root, scenarios, repeats = sys.argv[1], sys.argv[2].split(","), int(sys.argv[3])
if root:
    sys.path.insert(0, root)
import numpy as np
import drake_sdre
try:
    from drake_sdre import build_experiment, load_scenario
    from drake_sdre.apps.bench import _controller_evaluation, median_microseconds
except ImportError:  # a checkout from before the layers (flat modules)
    from drake_sdre.bench import _controller_evaluation, median_microseconds
    from drake_sdre.experiment import build_experiment
    from drake_sdre.scenario import load_scenario
if root and not os.path.realpath(drake_sdre.__file__).startswith(os.path.realpath(root)):
    raise SystemExit(f"imported {drake_sdre.__file__}, not the code at {root}")
results = {}
for name in scenarios:
    experiment = build_experiment(load_scenario(name, {"trials": 1}))
    table = np.zeros((experiment.runner.size, experiment.runner.grid.size))
    experiment.runner.run_trial(table)
    walls = [experiment.runner.run_trial(table)[0].wall_time_s for _ in range(repeats)]
    q, v = np.random.default_rng(1).uniform(-1, 1, (2, experiment.runner.size))
    results[name] = {"trial_s": statistics.median(walls), "evaluation_us": median_microseconds(
        _controller_evaluation(experiment, q, v), 2000)}
print(json.dumps(results))
"""


def alternating_comparison(other: Path, rounds: int = 4,
                           scenarios: tuple[str, ...] = ("regulation", "regulation_7dof"),
                           trial_repeats: int = 3) -> dict:
    """Times the default trials and evaluation of the code at ``other`` (a checkout's root,
    "before") and of this code ("after"), alternating them ``rounds`` times, each in a
    fresh process: the machine's speed drifts within minutes, so only interleaved runs
    compare.

    Returns:
        {"rounds": [{"before": ..., "after": ...}], "summary": {scenario: {metric:
        [median before, median after, median of the rounds' before/after]}}}.

    Raises:
        RuntimeError: a version's run failed (its message is included).
    """
    environment = {**os.environ, "DRAKE_SDRE_KERNELS": str(kernel_path())}
    versions = {"before": str(Path(other).resolve()), "after": ""}
    data = {"rounds": [], "summary": {}}
    for _ in range(rounds):
        measured = {}
        for label, root in versions.items():
            completed = subprocess.run(
                [sys.executable, "-c", _VERSION_PROBE, root, ",".join(scenarios),
                 str(trial_repeats)], capture_output=True, text=True, env=environment)
            if completed.returncode != 0:
                raise RuntimeError(f"the {label} version failed: "
                                   f"{completed.stderr.strip().splitlines()[-1:]}")
            measured[label] = json.loads(completed.stdout.strip().splitlines()[-1])
        data["rounds"].append(measured)
    for name in scenarios:
        data["summary"][name] = {}
        for metric in ("evaluation_us", "trial_s"):
            before = [entry["before"][name][metric] for entry in data["rounds"]]
            after = [entry["after"][name][metric] for entry in data["rounds"]]
            data["summary"][name][metric] = [
                statistics.median(before), statistics.median(after),
                statistics.median(b / a for b, a in zip(before, after, strict=True))]
    return data


def format_comparison(data: dict) -> str:
    """The printed table of ``alternating_comparison``."""
    lines = [f"{len(data['rounds'])} alternating rounds, medians{'':<14}before     after"
             "   before/after"]
    for name, metrics in data["summary"].items():
        for metric, (before, after, ratio) in metrics.items():
            lines.append(f"{name + ', ' + metric:<44}{before:>10.3f}{after:>10.3f}"
                         f"{ratio:>15.2f}")
    return "\n".join(lines)


def run(repeats: int = 2000, trial_repeats: int = 3, batch: int = 0,
        accuracy: bool = True) -> dict:
    """Runs the benchmark; returns its data (the --json output)."""
    data = {"kernel_path": str(kernel_path()),
            "models": [dataclasses.asdict(bench_model(label, name, overrides, repeats,
                                                      trial_repeats, name == "regulation"))
                       for label, name, overrides in BENCH_MODELS]}
    if batch:
        data["batch"] = batch_growth(batch)
    if accuracy:
        data["sddre_gain_accuracy"] = dict(accuracy_table())
    return data


def format_report(data: dict) -> str:
    """The printed table."""
    models = data["models"]
    width = 54
    header = f"{'':<{width}}" + "".join(f"{m['label']:>16}" for m in models)
    robust, eigenvector = str(RiccatiForm.ROBUST), str(RiccatiForm.EIGENVECTOR)

    def row(label: str, values, form: str = "{:>16.1f}") -> str:
        return f"{label:<{width}}" + "".join(form.format(value) for value in values)

    floors = {PLANT_FLOOR: {eigenvector: "plant floor", NUMPY_TRIAL: "plant floor"},
              COMPILED_FLOOR: {eigenvector: "compiled floor"}}
    lines = [f"per-call time (median, µs, one thread; evaluations on the "
             f"{data.get('kernel_path', KernelPath.NUMBA)} path unless [{NUMPY_TRIAL}]) "
             "and one 4-s regulation trial", header]
    for name in models[0]["calls_us"]:
        lines.append(row(name, [m["calls_us"][name] for m in models]))
        if name.endswith(f"[{robust}]"):
            base = name[: -len(f"[{robust}]")]
            lines.append(row(f"{base}robust / eigenvector",
                             [m["calls_us"][name] / m["calls_us"][f"{base}[{eigenvector}]"]
                              for m in models], "{:>16.2f}"))
        if name in floors:
            for path in floors[name]:
                lines.append(row(f"controller evaluation / {floors[name][path]} [{path}]",
                                 [m["calls_us"][f"controller evaluation [{path}]"]
                                  / m["calls_us"][name] for m in models], "{:>16.2f}"))
    lines.append(row("fhlqr vs sddre_gain (relative, Frobenius)",
                     [m["fhlqr_agreement"] for m in models], "{:>16.1e}"))
    for form in (eigenvector, NUMPY_TRIAL, robust, *TRIAL_VARIANTS):
        trials = [m["trials"][form] for m in models]
        lines.append(row(f"evaluations / trial [{form}]", [t["evaluations"] for t in trials],
                         "{:>16d}"))
        lines.append(row(f"wall time / trial (s) [{form}]", [t["wall_s"] for t in trials],
                         "{:>16.3f}"))
        lines.append(row(f"real-time factor [{form}]",
                         [t["real_time_factor"] for t in trials], "{:>16.2f}"))
        for key, label in (("step_median_us", "median"), ("step_p99_us", "99th percentile"),
                           ("step_worst_us", "worst")):
            lines.append(row(f"controller step {label} (µs) [{form}]",
                             [t[key] for t in trials]))
    lines.append(row(f"trial {NUMPY_TRIAL} / eigenvector",
                     [m["trials"][NUMPY_TRIAL]["wall_s"] / m["trials"][eigenvector]["wall_s"]
                      for m in models], "{:>16.2f}"))
    lines.append(row("trial robust / eigenvector",
                     [m["trials"][robust]["wall_s"] / m["trials"][eigenvector]["wall_s"]
                      for m in models], "{:>16.2f}"))
    lines.append(row("peak RSS so far (MB)", [m["peak_rss_mb"] for m in models], "{:>16.0f}"))
    for model in models:
        if model["filter_options"]:
            lines += ["", f"the Ġ filter's options, {model['label']}: one 4-s regulation trial",
                      row("", []) + f"{'evaluations':>16}{'wall (s)':>16}"]
            for option, trial in model["filter_options"].items():
                lines.append(row(option, [trial["evaluations"]], "{:>16d}")
                             + f"{trial['wall_s']:>16.3f}")
    if "batch" in data:
        batch = data["batch"]
        lines += ["", f"{batch['trials']} regulation trials on one diagram: RSS "
                  f"{batch['rss_before_mb']:.0f} -> {batch['rss_after_mb']:.0f} MB "
                  f"(growth {batch['rss_growth_mb']:+.1f} MB), {batch['wall_s']:.1f} s"]
    if "sddre_gain_accuracy" in data:
        lines += ["", "sddre_gain vs DOP853 integration of [E5] (rtol 1e-13), 3-DoF arm SDC",
                  row("case", []) + f"{eigenvector:>16}{robust:>16}"]
        for label, errors in data["sddre_gain_accuracy"].items():
            lines.append(row(label, [errors[eigenvector], errors[robust]], "{:>16.2e}"))
    return "\n".join(lines)
