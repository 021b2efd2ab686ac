"""``drake-sdre sweep``: the cartesian product of settings, each point a full trial batch.

Points run in this process (``workers=1``), on a Dask LocalCluster of worker processes,
or on an existing Dask cluster (``scheduler``). Each worker process builds one diagram per
structure and retunes it for every point that differs in tunables only (Python systems
are never freed in drake 1.51). BLAS is limited to one thread here and in the local
cluster's workers (they inherit it); start an existing cluster's workers with
OPENBLAS_NUM_THREADS=1 (and OMP_NUM_THREADS=1) yourself.

The results store: OUT/sweep.json holds the plan; OUT/<point>/ holds history.npz and
summary.json, each written atomically (a temporary file, then a rename), summary.json
last, so a point is finished exactly when its summary.json exists. Re-running the same
command skips finished points and redoes the others. A point whose task raises, or whose
worker dies, is retried once; then it is recorded as failed (OUT/<point>/failed.json,
with the reason) and the sweep goes on.
"""

from __future__ import annotations

import dataclasses
import io
import itertools
import json
import logging
import math
import os
from collections.abc import Callable
from pathlib import Path

from drake_sdre.apps.progress import ProgressBar
from drake_sdre.core._threads import limit_blas_threads
from drake_sdre.core.errors import ScenarioError, StoreError
from drake_sdre.experiments.scenario_loading import load_scenario, parse_override
from drake_sdre.experiments.series import folder_name
from drake_sdre.experiments.trials import KeptLogs
from drake_sdre.results.store import (
    atomic_write,
    is_finished,
    output_lock,
    prepare_output_folder,
    read_failure,
    read_summary,
    read_sweep_plan,
    store_failure,
    store_run,
    stored_run_problem,
    summary,
)
from drake_sdre.results.tables import markdown_table, table_row

__all__ = [
    "SweepPoint",
    "parse_param",
    "plan",
    "run_point",
    "run_sweep",
]

_LOGGER = logging.getLogger(__name__)
_WORKER_EXPERIMENTS: list = []  # this process's built experiments, one per structure


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    """One point: its folder name and the settings it overrides."""

    point_id: str
    overrides: dict


def _split_values(text: str) -> list[str]:
    """Splits V1,V2,... at the commas outside brackets ([1,2],[3,4] is two values)."""
    values, depth, current = [], 0, ""
    for character in text:
        depth += character in "[{"
        depth -= character in "]}"
        if character == "," and depth == 0:
            values.append(current)
            current = ""
        else:
            current += character
    values.append(current)
    return [value.strip() for value in values]


def parse_param(text: str) -> tuple[str, list]:
    """Parses one ``--param KEY=V1,V2,...`` (each value in YAML syntax)."""
    key, separator, values = text.partition("=")
    if not separator or not key.strip():
        raise ScenarioError(f"--param takes KEY=V1,V2,..., got {text!r}")
    parts = _split_values(values)
    if not values.strip() or any(not part for part in parts):
        raise ScenarioError(f"--param {key.strip()}: empty value list or empty value")
    parsed = [parse_override(f"{key}={part}") for part in parts]
    return parsed[0][0], [value for _, value in parsed]


def plan(params: list[tuple[str, list]]) -> list[SweepPoint]:
    """The cartesian product of the parameters' values, in order."""
    keys = [key for key, _ in params]
    if len(set(keys)) != len(keys):
        raise ScenarioError(f"a --param is given twice: {keys}")
    points = []
    for values in itertools.product(*(values for _, values in params)):
        overrides = dict(zip(keys, values, strict=True))
        label = "__".join(f"{key}={json.dumps(value)}" for key, value in overrides.items())
        points.append(SweepPoint(folder_name(label), overrides))
    if len({point.point_id for point in points}) != len(points):
        raise ScenarioError("two points of the sweep have the same values")
    return points


def run_point(scenario_name: str, overrides: dict, kept: KeptLogs = KeptLogs.ALL,
              model_warnings: bool = True) -> tuple[dict, bytes]:
    """Runs one point (in a worker or here); returns its summary and its history.npz
    (with the logs ``kept`` says).

    The worker keeps one built experiment per structure and retunes it. A worker process
    runs with ``model_warnings`` False: the command checked every point's model before
    submitting it and has said what there was to say (the literal-inertia warning, what the
    model loader did) once.
    """
    if not model_warnings:
        for name in ("drake_sdre.model.dynamics", "drake_sdre.model.model_loading"):
            logging.getLogger(name).setLevel(logging.ERROR)
    from drake_sdre.experiments.build import build_experiment

    scenario = load_scenario(scenario_name, overrides)
    experiment = next((candidate for candidate in _WORKER_EXPERIMENTS
                       if candidate.scenario.name == scenario.name
                       and candidate.can_retune(scenario)), None)
    if experiment is None:
        experiment = build_experiment(scenario)
        _WORKER_EXPERIMENTS.append(experiment)
    else:
        experiment.retune(scenario)
    history = experiment.run()
    buffer = io.BytesIO()
    history.save(buffer, kept)
    return summary(experiment.scenario, history), buffer.getvalue()


def _write_plan(out: Path, scenario_name: str, points: list[SweepPoint],
                base_overrides: dict) -> None:
    document = {"scenario": scenario_name, "overrides": base_overrides,
                "points": [dataclasses.asdict(point) for point in points]}
    path = out / "sweep.json"
    if path.is_file():
        try:
            stored = read_sweep_plan(out)
        except StoreError as error:
            raise ScenarioError(f"{error}; remove it to start this sweep afresh, or choose "
                                "another --out") from None
        if stored != json.loads(json.dumps(document)):
            raise ScenarioError(f"{out} holds another sweep (its sweep.json differs); "
                                "choose another --out")
        return
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(path, (json.dumps(document, indent=2) + "\n").encode())


def _finished_point(folder: Path) -> bool:
    """Whether the point in ``folder`` finished and its results load; a damaged one is
    run again, and the log says so in one line."""
    if not is_finished(folder):
        return False
    problem = stored_run_problem(folder)
    if problem is not None:
        _LOGGER.warning("point %s: its stored results do not load (%s); running it again",
                        folder.name, problem)
        return False
    return True


def _lost_scheduler(error: BaseException) -> bool:
    """Whether a future failed because the connection to the scheduler went away (as
    opposed to its task raising)."""
    from distributed.comm.core import CommClosedError

    return isinstance(error, CommClosedError | OSError) or any(
        kind.__name__ == "CancelledError" for kind in type(error).__mro__)


def _one_line(error: BaseException) -> str:
    text = str(error).splitlines()[0] if str(error) else ""
    return f"{type(error).__name__}: {text}"


def _run_local(scenario_name: str, points: list[SweepPoint], base: dict, out: Path,
               report: Callable[[SweepPoint, str], None], kept: KeptLogs) -> None:
    for point in points:
        for attempt in (1, 2):
            try:
                document, history = run_point(scenario_name, {**base, **point.overrides},
                                              kept)
            except Exception as error:  # a point's failure is recorded
                if attempt == 2:
                    store_failure(out / point.point_id, _one_line(error))
                    report(point, f"failed: {_one_line(error)}")
                continue
            store_run(out / point.point_id, document, history)
            report(point, "ok")
            break


def _run_dask(scenario_name: str, points: list[SweepPoint], base: dict, out: Path,
              report: Callable[[SweepPoint, str], None], workers: int,
              scheduler: str | None, kept: KeptLogs) -> None:
    limit_blas_threads()  # inherited by the local cluster's worker processes
    # A lost scheduler makes the client log its failed reconnection with a traceback; the
    # sweep says it in one line instead (below).
    client_log = logging.getLogger("distributed.client")
    level = client_log.level
    client_log.setLevel(logging.CRITICAL)
    try:
        _submit_all(scenario_name, points, base, out, report, workers, scheduler, kept)
    finally:
        client_log.setLevel(level)


def _submit_all(scenario_name: str, points: list[SweepPoint], base: dict, out: Path,
                report: Callable[[SweepPoint, str], None], workers: int,
                scheduler: str | None, kept: KeptLogs) -> None:
    import dask
    from distributed import Client, LocalCluster, as_completed

    # A worker that dies takes its task with it: Dask reruns it once, then gives up.
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            cluster, client = None, _connect(scheduler)
        try:
            attempts = {}
            futures = {}
            for point in points:
                future = client.submit(run_point, scenario_name, {**base, **point.overrides},
                                       kept, False, pure=False)
                futures[future] = point
                attempts[point.point_id] = 1
            completed = as_completed(futures)
            for future in completed:
                point = futures.pop(future)
                try:
                    document, history = future.result()
                except Exception as error:  # a point's failure is recorded
                    if _lost_scheduler(error):
                        raise ScenarioError(
                            f"lost the Dask scheduler ({_one_line(error)}); the finished "
                            "points are kept: rerun the same command to resume") from None
                    killed = type(error).__name__ == "KilledWorker"
                    if attempts[point.point_id] == 1 and not killed:
                        attempts[point.point_id] = 2
                        retry = client.submit(run_point, scenario_name,
                                              {**base, **point.overrides}, kept, False,
                                              pure=False)
                        futures[retry] = point
                        completed.add(retry)
                        continue
                    store_failure(out / point.point_id, _one_line(error))
                    report(point, f"failed: {_one_line(error)}")
                    continue
                store_run(out / point.point_id, document, history)
                report(point, "ok")
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def _rows(out: Path, points: list[SweepPoint]) -> list[dict]:
    rows = []
    for point in points:
        folder = out / point.point_id
        if is_finished(folder):
            row = table_row(point.point_id, read_summary(folder)["trials"])
        else:
            reason = read_failure(folder)
            row = {"label": point.point_id,
                   "status": "not run" if reason is None else f"failed: {reason}"}
        rows.append({**row, **point.overrides})
    return rows


def _millimetre_value(value_m: float | None) -> float:
    return math.nan if value_m is None else 1e3 * value_m


def _plot(out: Path, rows: list[dict], key: str) -> None:
    import matplotlib.pyplot as plt

    done = [row for row in rows if "trials_run" in row]
    if not done or not all(isinstance(row[key], int | float) for row in done):
        return
    figure, axis = plt.subplots(figsize=(6, 4))
    axis.semilogy([row[key] for row in done],
                  [_millimetre_value(row["first_final_ee_error_m"]) for row in done], "o--",
                  label="trial 1")
    axis.semilogy([row[key] for row in done],
                  [_millimetre_value(row["last_final_ee_error_m"]) for row in done], "o-",
                  label=f"trial {done[0]['trials_run']}")
    axis.set_xlabel(key)
    axis.set_ylabel("final end-effector error (mm)")
    axis.legend()
    axis.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    figure.savefig(out / "sweep.png", dpi=110)
    plt.close(figure)


# Seconds to wait for an existing Dask scheduler before giving up with a message.
SCHEDULER_TIMEOUT_S = 10


def _connect(scheduler: str):
    """A Dask Client of the scheduler at ``scheduler``, or a ScenarioError within
    SCHEDULER_TIMEOUT_S seconds."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as error:
        raise ScenarioError(
            f"cannot reach the Dask scheduler at {scheduler} within {SCHEDULER_TIMEOUT_S} s "
            f"({_one_line(error)}); check the address, or drop --scheduler to run locally"
        ) from None


def max_local_workers() -> int:
    """The most worker processes a local cluster may start: 4 per core (each worker is a
    Python process that builds its own diagrams)."""
    return 4 * (os.cpu_count() or 1)


def run_sweep(scenario_name: str, params: list[tuple[str, list]], base: dict, out: Path, *,
              workers: int = 1, scheduler: str | None = None, quiet: bool = False,
              kept: KeptLogs = KeptLogs.ALL) -> str:
    """Runs (or resumes) a sweep; returns its table (also written to OUT/table.md).

    ``kept`` chooses whose logs each point's history.npz keeps.

    Every point's scenario is loaded and checked before anything runs.
    """
    if workers < 1:
        raise ScenarioError(f"--workers must be >= 1, got {workers}")
    most = max_local_workers()
    if workers > most:
        raise ScenarioError(f"--workers {workers} is more than this machine can run "
                            f"({os.cpu_count()} cores: at most {most} worker processes)")
    if not params:
        raise ScenarioError("a sweep needs at least one --param")
    from drake_sdre.experiments.build import check_scenario

    points = plan(params)
    for point in points:
        check_scenario(load_scenario(scenario_name, {**base, **point.overrides}))
    if scheduler is not None:  # reachable before anything is written
        _connect(scheduler).close()
    prepare_output_folder(out)  # after every check: bad input writes nothing
    with output_lock(out):  # a second command aimed at OUT refuses
        _write_plan(out, scenario_name, points, base)
        pending = [point for point in points if not _finished_point(out / point.point_id)]
        done = [len(points) - len(pending)]
        progress = None if quiet else ProgressBar(f"sweep {scenario_name}", width=20)

        def report(point: SweepPoint, status: str) -> None:
            done[0] += 1
            if progress is not None:
                progress.step(done[0], len(points), f"[{done[0]}/{len(points)}] {point.point_id}: "
                              f"{status}", keep=True)

        if pending:
            if workers == 1 and scheduler is None:
                _run_local(scenario_name, pending, base, out, report, kept)
            else:
                _run_dask(scenario_name, pending, base, out, report, workers, scheduler, kept)
        rows = _rows(out, points)
        table = markdown_table(rows, "first_last", keys=[key for key, _ in params])
        (out / "table.md").write_text(table + "\n")
        if len(params) == 1:
            _plot(out, rows, params[0][0])
        return table
