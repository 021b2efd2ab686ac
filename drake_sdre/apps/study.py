"""Running a named scenario or series and writing its folder (``drake-sdre run``)."""

from __future__ import annotations

import json
from pathlib import Path

from drake_sdre.apps.progress import ProgressBar
from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.series import (
    folder_name,
    load_series,
    load_series_layout,
    series_parameter,
)
from drake_sdre.experiments.trials import KeptLogs, TrialHistory
from drake_sdre.results.store import (
    atomic_write,
    check_free_space,
    is_finished,
    output_lock,
    prepare_output_folder,
    read_summary,
    write_results,
)
from drake_sdre.results.tables import markdown_table, table_row
from drake_sdre.results.trial_store import TrialStore

__all__ = [
    "run_named",
]


def run_named(name: str, overrides: dict, out: Path, quiet: bool = False,
              html: bool = False, kept: KeptLogs = KeptLogs.ALL,
              resume: bool = False) -> str | None:
    """Runs scenario or series ``name`` with ``overrides`` and writes into ``out``.

    Every variant of a series is loaded (and so checked) before the first one runs. A
    one-parameter series (``rho2_sweep``, ``final_time_series``) runs as a sweep in this
    process, into the resumable store of ``drake_sdre.apps.sweep``. ``html`` also writes each
    run's Meshcat animation (animation.html; not for sweeps); ``kept`` chooses whose logs
    each history.npz keeps.

    Each finished trial is stored as it ends (``drake_sdre.results.trial_store``); ``resume``
    carries on an interrupted run from its last finished trial, and a series from its
    first unfinished variant (the finished ones are kept as they are).

    Returns:
        The series' table (also written to OUT/table.md), None for a single scenario.

    Raises:
        ScenarioError: bad settings; an unfinished run in ``out`` and no ``resume``;
            ``resume`` with nothing to resume or other settings (before anything runs).
        StoreError: a stored trial, or a finished variant's summary, does not load.
    """
    series = load_series(name)
    swept = series_parameter(name)
    if swept is not None:  # a one-parameter series is a sweep (resumable, in OUT's store)
        from drake_sdre.apps.sweep import run_sweep

        return run_sweep(series[0], [swept], overrides, out, quiet=quiet, kept=kept)
    if series is None:
        scenario = load_scenario(name, overrides)
        experiment = build_experiment(scenario)
        check_free_space(out, experiment.results_bytes(kept))
        prepare_output_folder(out)  # after every check: bad input writes nothing
        with output_lock(out):  # a second command aimed at OUT refuses
            _check_resumable([out], resume)
            _run_stored(experiment, out, None if quiet else ProgressBar(name), html, kept,
                        resume)
        return None
    base, variants = series
    scenarios = [(variant.label, load_scenario(variant.base,
                                               {**variant.overrides, **overrides}))
                 for variant in variants]
    folders = [out / folder_name(label) for label, _ in scenarios]
    prepare_output_folder(out)
    rows = []
    with output_lock(out):
        _check_resumable(folders, resume, series=True)
        finished = [resume and _finished_as(folder, scenario)
                    for folder, (_, scenario) in zip(folders, scenarios, strict=True)]
        for (label, scenario), folder, done in zip(scenarios, folders, finished, strict=True):
            if done:
                trials = read_summary(folder)["trials"]
            else:
                experiment = build_experiment(scenario)
                check_free_space(out, experiment.results_bytes(kept))
                trials = _run_stored(experiment, folder,
                                     None if quiet else ProgressBar(f"{name} {label}"),
                                     html, kept, resume and TrialStore(folder).is_unfinished())
            rows.append(table_row(label, trials, scenario.bench.encoder_counts))
        table = markdown_table(rows, load_series_layout(name))
        atomic_write(out / "table.md", (table + "\n").encode())
        atomic_write(out / "series.json", (json.dumps(
            {"series": name, "base": base, "rows": rows}, indent=2) + "\n").encode())
    return table


def _check_resumable(folders: list[Path], resume: bool, series: bool = False) -> None:
    """Refuses a new run over an unfinished one, and ``resume`` with nothing to resume.

    Raises:
        ScenarioError: as said, in one line.
    """
    unfinished = [store for store in map(TrialStore, folders) if store.is_unfinished()]
    if not resume and unfinished:
        raise ScenarioError(unfinished[0].unfinished_message())
    if resume and not unfinished and not (series and any(map(is_finished, folders))):
        where = folders[0].parent if series else folders[0]
        raise ScenarioError(TrialStore(where).nothing_to_resume_message())


def _finished_as(folder: Path, scenario) -> bool:
    """Whether ``folder`` holds a finished run of ``scenario``'s very settings (checked
    before anything runs).

    Raises:
        ScenarioError: it holds a run, finished or not, of other settings.
    """
    store = TrialStore(folder)
    if store.is_unfinished():
        store.check_settings(scenario)
        return False
    if not is_finished(folder):
        return False
    stored = read_summary(folder).get("config")
    if stored != json.loads(json.dumps(scenario.as_config())):
        raise ScenarioError(f"--resume: {folder} holds a run of other settings; resume with "
                            "the same settings, or choose another --out")
    return True


def _run_stored(experiment, folder: Path, progress, html: bool, kept: KeptLogs,
                resume: bool) -> TrialHistory:
    """Runs ``experiment``'s trials into ``folder``, each stored as it ends, and writes the
    results; the store is removed once they are written. A resumed run whose trials all
    ended (its results were not written) only writes them.

    Raises:
        ScenarioError: the stored run has more trials than this one asks for.
    """
    store = TrialStore(folder)
    history = store.begin(experiment.scenario, experiment.runner.grid, resume)
    stored, trials = len(history.records), experiment.scenario.trials
    if stored > trials:
        raise ScenarioError(f"{folder}: the stored run has {stored} trials, more than the "
                            f"{trials} asked for; resume with --trials {stored} or more")
    ended = stored == trials or (stored > 0 and history.records[-1].status != "ok")
    if not ended:
        try:
            history = experiment.run(progress, resumed=history, on_trial=store.save_trial)
        except BaseException:
            if not store.trial_files():  # stopped in its first trial: the folder as it was
                store.finish()
            raise
    write_results(folder, experiment.scenario, history, html, kept)
    store.finish()
    return history
