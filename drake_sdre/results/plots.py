"""The trial figures: Figure objects for notebooks and the API, PNGs for ``drake-sdre run``.

Trial colors are the same in every figure (viridis, first trial dark, last light).
"""

from __future__ import annotations

from pathlib import Path

# Agg's C++ renderer is loaded here, not lazily inside the first figure: a signal re-raised
# while that extension registers its types left it half-registered ("RendererAgg is already
# registered"), and the run ended in an ImportError instead of the signal's exit (seen on a
# clean-clone CI, test_a_signal_that_lands_in_a_finalizer_still_interrupts).
import matplotlib.backends.backend_agg  # noqa: F401
import matplotlib.pyplot as plt
import numpy as np

from drake_sdre.experiments.trials import TrialHistory
from drake_sdre.model.dynamics import ManipulatorModel

__all__ = [
    "angle_error_figure",
    "end_effector_error",
    "end_effector_error_figure",
    "final_error_figure",
    "loop_timing_figure",
    "lyapunov_figure",
    "lyapunov_rate_figure",
    "sample_interval_figure",
    "scaling_figure",
    "servo_command_figure",
    "torque_figure",
    "trial_colors",
    "write_trial_plots",
]


def trial_colors(count: int):
    """One color per trial, the same in every figure (viridis, first to last)."""
    return plt.cm.viridis(np.linspace(0.0, 1.0, max(count, 2)))[:count]


def _colored_trials(history: TrialHistory):
    """(color, TrialData) of every trial, in order."""
    return zip(trial_colors(len(history.data)), history.data, strict=True)


def _decorate(axis, xlabel: str, ylabel: str, title: str | None = None) -> None:
    """Axis labels (with units), an optional title and a light grid."""
    axis.set_xlabel(xlabel)
    axis.set_ylabel(ylabel)
    if title is not None:
        axis.set_title(title)
    axis.grid(True, which="both", alpha=0.3)


def _trials_title(title: str, history: TrialHistory) -> str:
    return f"{title}: trial 1 (dark) to {len(history.data)} (light)"


def final_error_figure(history: TrialHistory, title: str):
    """Final end-effector error (mm) against trial, log scale."""
    figure, axis = plt.subplots(figsize=(6, 4))
    trials = [record.trial for record in history.records]
    axis.semilogy(trials, 1e3 * history.final_errors(), "o-")
    _decorate(axis, "trial", "final end-effector error (mm)", title)
    figure.tight_layout()
    return figure


def end_effector_error(data, model: ManipulatorModel, stride: int = 10):
    """(times, ||p_ee(q) - p_ee(q_d)|| in m) along a trial, every ``stride`` grid points."""
    indices = np.arange(0, data.times.size, stride)
    position, desired = data.position[:, indices], data.desired_position[:, indices]
    finite = np.all(np.isfinite(position), axis=0)
    errors = np.full(indices.size, np.nan)
    errors[finite] = np.linalg.norm(model.end_effector_positions(position[:, finite])
                                    - model.end_effector_positions(desired[:, finite]), axis=0)
    return data.times[indices], errors


def end_effector_error_figure(history: TrialHistory, model: ManipulatorModel, title: str):
    """End-effector error over time, every trial (the source's Figs. 3 and 7)."""
    figure, axis = plt.subplots(figsize=(6, 4))
    for color, data in _colored_trials(history):
        times, errors = end_effector_error(data, model)
        axis.semilogy(times, 1e3 * np.maximum(errors, 1e-9), color=color)
    _decorate(axis, "time (s)", "end-effector error (mm)", _trials_title(title, history))
    figure.tight_layout()
    return figure


def scaling_figure(history: TrialHistory, title: str):
    """r(t) and rho2(t) of every trial (the source's Figs. 4a and 5a)."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    for color, data in _colored_trials(history):
        top.plot(data.times, data.scaling, color=color)
        bottom.plot(data.times, data.scaling_rates[1], color=color)
    _decorate(top, "", "scaling factor r (-)", _trials_title(title, history))
    _decorate(bottom, "time (s)", "rho2 of [E34] (1/s)")
    figure.tight_layout()
    return figure


def lyapunov_rate_figure(history: TrialHistory, title: str):
    """V'(t) of every trial (the source's Figs. 4b and 5b)."""
    figure, axis = plt.subplots(figsize=(6, 4))
    for color, data in _colored_trials(history):
        axis.plot(data.times, data.lyapunov_rate(), color=color)
    _decorate(axis, "time (s)", "dV/dt (W)", _trials_title(title, history))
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
    _decorate(top, "", "V (J)", f"{title}: Lyapunov-like function [E18]")
    _decorate(bottom, "time (s)", "dV/dt (W)")
    top.legend()
    figure.tight_layout()
    return figure


def torque_figure(history: TrialHistory, title: str):
    """The last trial's joint torques."""
    figure, axis = plt.subplots(figsize=(6, 4))
    data = history.data[-1]
    for joint, row in enumerate(data.torque):
        axis.plot(data.times, row, label=f"u{joint + 1}")
    _decorate(axis, "time (s)", "torque (N m)",
              f"{title}: torques, trial {history.records[-1].trial}")
    axis.legend()
    figure.tight_layout()
    return figure


def sample_interval_figure(history: TrialHistory, title: str):
    """The interval that elapsed before each sample, every trial (the source's Fig. 9)."""
    figure, axis = plt.subplots(figsize=(6, 4))
    for color, data in _colored_trials(history):
        intervals = np.diff(data.times)
        axis.plot(np.arange(1, intervals.size + 1), 1e3 * intervals, ".", color=color,
                  markersize=3)
    means = [np.mean(np.diff(data.times)) for data in history.data]
    _decorate(axis, "sample k", "interval t_k - t_(k-1) (ms)", _trials_title(
        f"{title} (mean {1e3 * min(means):.2f}-{1e3 * max(means):.2f} ms)", history))
    figure.tight_layout()
    return figure


def angle_error_figure(history: TrialHistory, title: str):
    """The joint-angle error q - q_d over time, every trial (the source's Fig. 10): the
    whole trial (deg) and its last second magnified (mrad)."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(6, 6))
    for color, data in _colored_trials(history):
        tail = data.times >= data.times[-1] - 1.0
        for row in data.position_error:
            top.plot(data.times, np.degrees(row), color=color)
            bottom.plot(data.times[tail] - data.times[-1], 1e3 * row[tail], color=color)
    _decorate(top, "time (s)", "angle error (deg)", _trials_title(title, history))
    _decorate(bottom, "time before the trial's end (s)", "angle error (mrad)")
    figure.tight_layout()
    return figure


def servo_command_figure(history: TrialHistory, title: str):
    """The blade-pitch servo command over time, every trial (the source's Fig. 11)."""
    figure, axis = plt.subplots(figsize=(6, 4))
    for color, data in _colored_trials(history):
        for row in data.actuator_command:
            axis.step(data.times, np.degrees(row), where="post", color=color)
    _decorate(axis, "time (s)", "pitch command (deg)", _trials_title(title, history))
    figure.tight_layout()
    return figure


def loop_timing_figure(cycles: list[dict[str, np.ndarray]], title: str,
                       budget: float | None = None, success_floor: float | None = None):
    """Each wire trial's state-to-command latency per cycle and the robot's command success
    rate over time (trial 1 dark to the last light).

    Args:
        cycles: per trial, ``latency`` (s) and ``success_rate`` by ``robot_time`` (s)
            (``LoopTiming.cycles``).
        title: the figure's title.
        budget: a latency budget to draw (s; libfranka's 300 us), or None.
        success_floor: a success rate to draw (libfranka's 0.95), or None.
    """
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for color, trial in zip(trial_colors(len(cycles)), cycles, strict=True):
        times = trial["robot_time"] - trial["robot_time"][0] if trial["robot_time"].size else []
        top.plot(times, 1e6 * trial["latency"], ".", color=color, markersize=2)
        bottom.plot(times, trial["success_rate"], color=color)
    if budget is not None:
        top.axhline(1e6 * budget, color="red", linestyle="--",
                    label=f"budget {1e6 * budget:.0f} us")
        top.legend(loc="upper right")
    if success_floor is not None:
        bottom.axhline(success_floor, color="red", linestyle="--",
                       label=f"insufficient below {success_floor:g}")
        bottom.legend(loc="lower right")
    top.set_yscale("log")
    _decorate(top, "", "state to command (us)",
              f"{title}: trial 1 (dark) to {len(cycles)} (light)")
    _decorate(bottom, "robot time in the trial (s)", "command success rate")
    figure.tight_layout()
    return figure


def write_trial_plots(directory: Path, history: TrialHistory, title: str,
                      model: ManipulatorModel) -> list[Path]:
    """Writes the PNGs of every figure that the history has data for; returns their paths.

    Args:
        directory: where to write.
        history: the trials.
        title: the figures' title prefix.
        model: a model of the simulated plant (for the end-effector error over time).
    """
    makers = {"final_error.png": final_error_figure, "torques.png": torque_figure,
              "end_effector_error.png": lambda h, t: end_effector_error_figure(h, model, t)}
    if np.isfinite(history.data[0].scaling).any():
        makers["scaling.png"] = scaling_figure
    if np.isfinite(history.data[0].lyapunov).any():
        makers["lyapunov.png"] = lyapunov_figure
        makers["lyapunov_rate.png"] = lyapunov_rate_figure
    if not np.array_equal(history.grid, history.data[0].times):  # indexed by sample
        makers["sample_intervals.png"] = sample_interval_figure
    if history.data[0].sensed_position is not None:
        makers["angle_error.png"] = angle_error_figure
    if history.data[0].actuator_command is not None:
        makers["servo_command.png"] = servo_command_figure
    paths = []
    for name, make in makers.items():
        figure = make(history, title)
        figure.savefig(directory / name, dpi=110)
        plt.close(figure)
        paths.append(directory / name)
    return paths
