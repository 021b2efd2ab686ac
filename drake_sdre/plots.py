"""The trial plots written by ``drake-sdre run`` (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_sdre.trials import TrialHistory


def trial_colors(count: int):
    """One color per trial, the same in every figure (viridis, first to last)."""
    return plt.cm.viridis(np.linspace(0.0, 1.0, max(count, 2)))[:count]


def final_error_figure(history: TrialHistory, title: str):
    """Final end-effector error (mm) against trial, log scale."""
    figure, axis = plt.subplots(figsize=(6, 4))
    trials = [record.trial for record in history.records]
    axis.semilogy(trials, 1e3 * history.final_errors(), "o-")
    axis.set_xlabel("trial")
    axis.set_ylabel("final end-effector error (mm)")
    axis.set_title(title)
    axis.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    return figure


def scaling_figure(history: TrialHistory, title: str):
    """r(t) of every trial."""
    figure, axis = plt.subplots(figsize=(6, 4))
    for color, data in zip(trial_colors(len(history.data)), history.data, strict=True):
        axis.plot(data.times, data.scaling, color=color)
    axis.set_yscale("log")
    axis.set_xlabel("time (s)")
    axis.set_ylabel("scaling factor r (-)")
    axis.set_title(f"{title}: r(t), trial 1 (dark) to {len(history.data)} (light)")
    axis.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    return figure


def lyapunov_figure(history: TrialHistory, title: str):
    """V(t) and V'(t) of the first and the last trial."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    chosen = sorted({0, len(history.data) - 1})
    colors = trial_colors(len(history.data))
    for index in chosen:
        data = history.data[index]
        label = f"trial {history.records[index].trial}"
        top.plot(data.times, data.lyapunov, color=colors[index], label=label)
        bottom.plot(data.times, data.lyapunov_rate(), color=colors[index], label=label)
    top.set_ylabel("V (J)")
    bottom.set_ylabel("dV/dt (W)")
    bottom.set_xlabel("time (s)")
    top.legend()
    top.set_title(f"{title}: Lyapunov-like function [E18]")
    for axis in (top, bottom):
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    return figure


def torque_figure(history: TrialHistory, title: str):
    """The last trial's joint torques."""
    figure, axis = plt.subplots(figsize=(6, 4))
    data = history.data[-1]
    for joint, row in enumerate(data.torque):
        axis.plot(data.times, row, label=f"u{joint + 1}")
    axis.set_xlabel("time (s)")
    axis.set_ylabel("torque (N m)")
    axis.set_title(f"{title}: torques, trial {history.records[-1].trial}")
    axis.legend()
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    return figure


def write_trial_plots(directory: Path, history: TrialHistory, title: str) -> list[Path]:
    """Writes final_error.png, scaling.png, lyapunov.png, torques.png; returns their paths."""
    makers = {"final_error.png": final_error_figure, "torques.png": torque_figure}
    if np.isfinite(history.data[0].scaling).any():
        makers["scaling.png"] = scaling_figure
    if np.isfinite(history.data[0].lyapunov).any():
        makers["lyapunov.png"] = lyapunov_figure
    paths = []
    for name, make in makers.items():
        figure = make(history, title)
        figure.savefig(directory / name, dpi=110)
        plt.close(figure)
        paths.append(directory / name)
    return paths
