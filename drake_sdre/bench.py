"""``drake-sdre bench``: the performance table, and sddre_gain's accuracy.

Per model (the 1-DoF pendulum, the 3-DoF arm, the 7-DoF arm) and per Riccati form
(eigenvector and robust, side by side, with the robust/eigenvector ratio): the median
per-call time of the numerics and of one whole controller evaluation (the gains output of
an SDDREController, recomputed: the time is nudged between calls); the controller
evaluations, wall time and real-time factor of one 4-s regulation trial (median of
``trial_repeats``), also with the directional G' estimate and on a 1 ms discrete plant
with the controller sampled at 1 ms; the process's peak RSS. ``--batch N`` also runs N
trials on one built diagram and reports the RSS growth (the trial data are not kept, so
what grows is the simulator and the systems). Run with one BLAS thread (the CLI sets it
before numpy loads).
"""

from __future__ import annotations

import dataclasses
import functools
import resource
import statistics
import time
from collections.abc import Callable

import numpy as np

from drake_sdre.experiment import build_experiment
from drake_sdre.gains import pd_type_gains
from drake_sdre.model_files import model_path
from drake_sdre.riccati import RiccatiForm, care, integrate_riccati_ode, sddre_gain
from drake_sdre.scaling_law import riccati_input_weight
from drake_sdre.scenario import load_scenario

__all__ = [
    "BENCH_MODELS",
    "FORMS",
    "TRIAL_VARIANTS",
    "ModelBench",
    "TrialBench",
    "accuracy_table",
    "batch_growth",
    "bench_model",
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


@dataclasses.dataclass
class TrialBench:
    """One 4-s regulation trial under one Riccati form or one of TRIAL_VARIANTS."""

    evaluations: int
    wall_s: float
    real_time_factor: float


@dataclasses.dataclass
class ModelBench:
    """One column of the table: the per-call times (µs; a form in brackets where both
    are timed) and a trial under each form and each of TRIAL_VARIANTS."""

    label: str
    coordinates: int
    calls_us: dict[str, float]
    trials: dict[str, TrialBench]
    peak_rss_mb: float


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
    records = [experiment.runner.run_trial(table)[0] for _ in range(repeats)]
    wall = statistics.median(record.wall_time_s for record in records)
    return TrialBench(records[0].evaluations, wall, experiment.scenario.t_final / wall)


def bench_model(label: str, scenario_name: str, overrides: dict, repeats: int,
                trial_repeats: int) -> ModelBench:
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
    K = sddre_gain(A, B, parameters.Q, R, parameters.F, 1.0)
    M = model.mass_matrix(q)
    calls = {
        "mass_matrix": lambda: model.mass_matrix(q),
        "coriolis_matrix": lambda: model.coriolis_matrix(q, v),
        "pd_type_gains": lambda: pd_type_gains(K, M, parameters.R0 / parameters.r0),
    }
    per_form = {
        "care": lambda form: functools.partial(care, A, B, parameters.Q, R, form=form),
        "sddre_gain": lambda form: functools.partial(
            sddre_gain, A, B, parameters.Q, R, parameters.F, 1.0, form=form),
        "controller evaluation": lambda form: _controller_evaluation(experiments[form], q, v),
    }
    for name, timed in per_form.items():
        for form in FORMS:
            calls[f"{name} [{form}]"] = timed(form)
    calls_us = {name: median_microseconds(call, repeats) for name, call in calls.items()}
    trials = {str(form): _trial(experiments[form], trial_repeats) for form in FORMS}
    experiments.clear()  # free their diagrams before the variants are built
    for variant, changes in TRIAL_VARIANTS.items():
        trials[variant] = _trial(build_experiment(load_scenario(
            scenario_name, {"trials": 1, **overrides, **changes})), trial_repeats)
    return ModelBench(label, size, calls_us, trials, peak_megabytes())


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
    from drake_sdre.dynamics import ManipulatorModel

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


def run(repeats: int = 2000, trial_repeats: int = 3, batch: int = 0,
        accuracy: bool = True) -> dict:
    """Runs the benchmark; returns its data (the --json output)."""
    data = {"models": [dataclasses.asdict(bench_model(label, name, overrides, repeats,
                                                      trial_repeats))
                       for label, name, overrides in BENCH_MODELS]}
    if batch:
        data["batch"] = batch_growth(batch)
    if accuracy:
        data["sddre_gain_accuracy"] = dict(accuracy_table())
    return data


def format_report(data: dict) -> str:
    """The printed table."""
    models = data["models"]
    width = 44
    header = f"{'':<{width}}" + "".join(f"{m['label']:>16}" for m in models)
    robust, eigenvector = str(RiccatiForm.ROBUST), str(RiccatiForm.EIGENVECTOR)

    def row(label: str, values, form: str = "{:>16.1f}") -> str:
        return f"{label:<{width}}" + "".join(form.format(value) for value in values)

    lines = ["per-call time (median, µs, one thread) and one 4-s regulation trial", header]
    for name in models[0]["calls_us"]:
        lines.append(row(name, [m["calls_us"][name] for m in models]))
        if name.endswith(f"[{robust}]"):
            base = name[: -len(f"[{robust}]")]
            lines.append(row(f"{base}robust / eigenvector",
                             [m["calls_us"][name] / m["calls_us"][f"{base}[{eigenvector}]"]
                              for m in models], "{:>16.2f}"))
    for form in (eigenvector, robust, *TRIAL_VARIANTS):
        trials = [m["trials"][form] for m in models]
        lines.append(row(f"evaluations / trial [{form}]", [t["evaluations"] for t in trials],
                         "{:>16d}"))
        lines.append(row(f"wall time / trial (s) [{form}]", [t["wall_s"] for t in trials],
                         "{:>16.3f}"))
        lines.append(row(f"real-time factor [{form}]",
                         [t["real_time_factor"] for t in trials], "{:>16.2f}"))
    lines.append(row("trial robust / eigenvector",
                     [m["trials"][robust]["wall_s"] / m["trials"][eigenvector]["wall_s"]
                      for m in models], "{:>16.2f}"))
    lines.append(row("peak RSS so far (MB)", [m["peak_rss_mb"] for m in models], "{:>16.0f}"))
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
