"""Running a named scenario or series and writing its folder (``drake-sdre run``)."""

from __future__ import annotations

import json
from pathlib import Path

from drake_sdre.experiment import build_experiment
from drake_sdre.results import (
    ProgressBar,
    atomic_write,
    check_free_space,
    folder_name,
    markdown_table,
    output_lock,
    prepare_output_folder,
    table_row,
    write_results,
)
from drake_sdre.scenario import load_scenario, load_series, load_series_layout, series_parameter
from drake_sdre.trials import KeptLogs

__all__ = [
    "run_named",
]


def run_named(name: str, overrides: dict, out: Path, quiet: bool = False,
              html: bool = False, kept: KeptLogs = KeptLogs.ALL) -> str | None:
    """Runs scenario or series ``name`` with ``overrides`` and writes into ``out``.

    Every variant of a series is loaded (and so checked) before the first one runs. A
    one-parameter series (``rho2_sweep``, ``final_time_series``) runs as a sweep in this
    process, into the resumable store of ``drake_sdre.sweep``. ``html`` also writes each
    run's Meshcat animation (animation.html; not for sweeps); ``kept`` chooses whose logs
    each history.npz keeps.

    Returns:
        The series' table (also written to OUT/table.md), None for a single scenario.
    """
    series = load_series(name)
    swept = series_parameter(name)
    if swept is not None:  # a one-parameter series is a sweep (resumable, in OUT's store)
        from drake_sdre.sweep import run_sweep

        return run_sweep(series[0], [swept], overrides, out, quiet=quiet, kept=kept)
    if series is None:
        scenario = load_scenario(name, overrides)
        experiment = build_experiment(scenario)
        check_free_space(out, experiment.results_bytes(kept))
        prepare_output_folder(out)  # after every check: bad input writes nothing
        with output_lock(out):  # a second command aimed at OUT refuses
            write_results(out, experiment.scenario,
                          experiment.run(None if quiet else ProgressBar(name)), html, kept)
        return None
    base, variants = series
    scenarios = [(variant.label, load_scenario(variant.base,
                                               {**variant.overrides, **overrides}))
                 for variant in variants]
    prepare_output_folder(out)
    rows = []
    with output_lock(out):
        for label, scenario in scenarios:
            experiment = build_experiment(scenario)
            check_free_space(out, experiment.results_bytes(kept))
            history = experiment.run(None if quiet else ProgressBar(f"{name} {label}"))
            write_results(out / folder_name(label), experiment.scenario, history, html, kept)
            rows.append(table_row(label, history, scenario.bench.encoder_counts))
        table = markdown_table(rows, load_series_layout(name))
        atomic_write(out / "table.md", (table + "\n").encode())
        atomic_write(out / "series.json", (json.dumps(
            {"series": name, "base": base, "rows": rows}, indent=2) + "\n").encode())
    return table
