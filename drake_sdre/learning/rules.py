"""Learning rules applied between trials on the table's time grid (docs/method.md §7).

A rule is any object with a ``name`` and ``update(table, trial) -> new_table``, where
``table`` is the N x K feedforward H^{i-1} used in trial i-1 and ``trial`` its TrialData
(logs resampled on the same grid). The trial loop knows nothing else about rules, so an
error-driven PD-type ILC, for one, plugs in unchanged:

    class ArimotoRule:
        name = "pd_type"
        def update(self, table, trial):
            return table + Gamma_P @ trial.position_error + Gamma_D @ trial.velocity_error
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from drake_sdre.learning.lifted_model import (
    LiftedTrial,
    newton_step,
    node_interpolation,
    norm_optimal_step,
)
from drake_sdre.learning.trial_data import TrialData

__all__ = [
    "LearningRule",
    "NewtonRule",
    "NoLearning",
    "NormOptimalRule",
    "PDTypeRule",
    "RegulationRule",
    "TrackingRule",
    "check_newton_step",
    "check_norm_optimal_weights",
]


class LearningRule(Protocol):
    """The interface of a learning rule."""

    name: str

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^i (N x K) from H^{i-1} and trial i-1's data."""


def _unit_interval(name: str, value: float) -> float:
    if not (math.isfinite(value) and 0.0 < value < 1.0):
        raise ValueError(f"{name} must lie in (0, 1), got {value}")
    return float(value)


class RegulationRule:
    """[E30-E31]: H^i = H^{i-1} - beta_R alpha_L (alpha_L H^{i-1} - W^{i-1} / alpha_L).

    W^{i-1}(t) = -K_SP^{i-1}(t) e^{i-1}(t_f) - K_SD^{i-1}(t) e'^{i-1}(t_f): the gains
    logged along trial i-1 times its final errors, as the controller read them (an
    encoder's, where the plant has one). With ``position_only`` W keeps only the position
    term (docs/method.md §11 g).
    """

    name = "regulation"

    def __init__(self, beta_R: float, alpha_L: float, position_only: bool = False):
        """
        Args:
            beta_R: the learning rate, in (0, 1).
            alpha_L: in (0, 1).
            position_only: drop the K_SD e'(t_f) term of W.
        """
        self.beta_R = _unit_interval("beta_R", beta_R)
        self.alpha_L = _unit_interval("alpha_L", alpha_L)
        self.position_only = position_only

    def correction(self, trial: TrialData) -> np.ndarray:
        """Returns W^{i-1} (N x K)."""
        correction = -np.einsum("kij,j->ik", trial.position_gain,
                                trial.sensed_position_error[:, -1])
        if not self.position_only:
            correction -= np.einsum("kij,j->ik", trial.velocity_gain,
                                    trial.sensed_velocity_error[:, -1])
        return correction

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^i."""
        alpha = self.alpha_L
        return table - self.beta_R * alpha * (alpha * table - self.correction(trial) / alpha)


class TrackingRule:
    """[E32-E33]: H^i = H^{i-1} - beta_T (H^{i-1} - S_d), S_d of [E25] on the grid."""

    name = "tracking"

    def __init__(self, beta_T: float, desired_torque: np.ndarray):
        """
        Args:
            beta_T: the learning rate, in (0, 1).
            desired_torque: S_d(t) = M(q_d) q''_d + C(q_d, q'_d) q'_d + D_f q'_d (N x K), from
                the controller's model.
        """
        self.beta_T = _unit_interval("beta_T", beta_T)
        self.desired_torque = np.asarray(desired_torque, dtype=float)

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^i."""
        if self.desired_torque.shape != table.shape:
            raise ValueError(f"S_d is {self.desired_torque.shape}, the table {table.shape}")
        return table - self.beta_T * (table - self.desired_torque)


class NoLearning:
    """Keeps the table (H^i = H^{i-1}); for runs without learning."""

    name = "none"

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^{i-1} unchanged."""
        return table


class PDTypeRule:
    """Error-driven PD-type (Arimoto) ILC with an optional zero-phase Q-filter.

        H^i(t) = Q[ H^{i-1}(t) - Gamma_P e^{i-1}(t + k dt) - Gamma_D e'^{i-1}(t + k dt) ]

    with e = q - q_d as the controller read it (docs/method.md §1; an encoder's q^ where
    the plant has one), so positive gains oppose the error (the SPEC's
    H^i = H^{i-1} + Gamma_P e + Gamma_D e' is written for the error q_d - q). k is the
    look-ahead in grid samples (the error's last value is held beyond the grid's end); Q
    is a Butterworth low-pass applied forwards and backwards (scipy.signal.filtfilt, zero
    phase), or the identity.
    """

    name = "pd_type"

    def __init__(self, gain_P, gain_D, *, grid_step: float, lookahead: int = 0,
                 cutoff_hz: float = 0.0, filter_order: int = 2):
        """
        Args:
            gain_P: Gamma_P (N x N).
            gain_D: Gamma_D (N x N).
            grid_step: the table grid's step dt (s).
            lookahead: k >= 0, in grid samples.
            cutoff_hz: the Q-filter's cutoff (Hz); 0 for no filter.
            filter_order: the Butterworth order (the zero-phase filter doubles it).
        """
        self.gain_P = np.asarray(gain_P, dtype=float)
        self.gain_D = np.asarray(gain_D, dtype=float)
        size = self.gain_P.shape[0] if self.gain_P.ndim == 2 else 0
        for label, gain in (("Gamma_P", self.gain_P), ("Gamma_D", self.gain_D)):
            if gain.shape != (size, size) or size == 0 or not np.all(np.isfinite(gain)):
                raise ValueError(f"{label} must be a finite square matrix, got {gain.shape}")
        if not (math.isfinite(grid_step) and grid_step > 0):
            raise ValueError(f"grid_step must be > 0, got {grid_step}")
        if int(lookahead) != lookahead or lookahead < 0:
            raise ValueError(f"lookahead must be a whole number >= 0, got {lookahead}")
        nyquist = 0.5 / grid_step
        if not (math.isfinite(cutoff_hz) and 0 <= cutoff_hz < nyquist):
            raise ValueError(f"cutoff_hz must lie in [0, {nyquist:g}) Hz, got {cutoff_hz}")
        self.lookahead = int(lookahead)
        self.cutoff_hz = float(cutoff_hz)
        self._filter = None
        if cutoff_hz > 0:
            from scipy.signal import butter

            self._filter = butter(filter_order, cutoff_hz / nyquist)

    def shifted(self, signal: np.ndarray) -> np.ndarray:
        """Returns signal(t + k dt) on the grid, holding the last value (N x K)."""
        if self.lookahead == 0:
            return signal
        tail = np.repeat(signal[:, -1:], self.lookahead, axis=1)
        return np.concatenate([signal[:, self.lookahead:], tail], axis=1)

    def q_filter(self, table: np.ndarray) -> np.ndarray:
        """Applies the zero-phase Q-filter along time (identity without a cutoff)."""
        if self._filter is None:
            return table
        from scipy.signal import filtfilt

        numerator, denominator = self._filter
        return filtfilt(numerator, denominator, table, axis=1)

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^i."""
        correction = (self.gain_P @ self.shifted(trial.sensed_position_error)
                      + self.gain_D @ self.shifted(trial.sensed_velocity_error))
        return self.q_filter(table - correction)


# (table, nodes, the trial the table ran) -> the lifted model
Linearization = Callable[[np.ndarray, np.ndarray, TrialData], LiftedTrial]


def _weight(name: str, value: float, positive: bool) -> float:
    if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
        raise ValueError(f"{name} must be finite and {'> 0' if positive else '>= 0'}, "
                         f"got {value}")
    return float(value)


def check_norm_optimal_weights(position_weight: float, velocity_weight: float,
                               input_weight: float) -> None:
    """Raises ValueError, naming the setting, unless Q >= 0 (not all 0) and R > 0."""
    _weight("norm_position_weight", position_weight, False)
    _weight("norm_velocity_weight", velocity_weight, False)
    _weight("norm_input_weight", input_weight, True)
    if position_weight == velocity_weight == 0:
        raise ValueError("norm_position_weight and norm_velocity_weight are both 0: the "
                         "rule would weigh no error")


def check_newton_step(step: float) -> None:
    """Raises ValueError unless the step factor lies in (0, 1]."""
    if not (math.isfinite(step) and 0 < step <= 1):
        raise ValueError(f"newton_step must lie in (0, 1], got {step}")


def _node_weights(times: np.ndarray) -> np.ndarray:
    """The trapezoid rule's weights at the nodes: sums over nodes approximate integrals
    over the trial, whatever the nodes' spacing."""
    steps = np.diff(times)
    return 0.5 * (np.concatenate([steps, [0.0]]) + np.concatenate([[0.0], steps]))


class NormOptimalRule:
    """Norm-optimal ILC on the lifted model of the trial (docs/method.md §15 (c)).

    The table's change dH is parametrised by its values at the nodes (linear or held in
    between); it minimises ‖e^i‖²_Q + ‖dH‖²_R with e^i = e^{i-1} + G dc predicted by the
    model loop linearised along trial i-1. For regulation e is the final [e; e'] (weights
    ``position_weight``, ``velocity_weight``); for tracking e is [e; e'] at every node,
    weighted by the trapezoid rule so the norm approximates the integral over the trial.
    ‖dH‖²_R = ``input_weight`` times the integral of ‖dH‖² over the trial. The errors
    are those the controller read (an encoder's, where the plant has one).
    """

    name = "norm_optimal"

    def __init__(self, linearize: Linearization, grid: np.ndarray, nodes: np.ndarray, *,
                 hold: bool, tracking: bool, position_weight: float, velocity_weight: float,
                 input_weight: float, input_scale: np.ndarray | float = 1.0):
        """
        Args:
            linearize: (the table, the nodes, its trial) -> the LiftedTrial
                (ModelLoopLinearizer or FrozenGainLinearizer).
            grid: the table's grid (K,).
            nodes: the nodes' indices into the grid.
            hold: the table is held between columns (indexed by sample).
            tracking: the error over the trial (else the final error).
            position_weight, velocity_weight: Q's entries (1/rad^2, s^2/rad^2), >= 0, not
                both 0.
            input_weight: R's (1/(N m)^2 s), > 0.
            input_scale: each joint's factor on R (N,) or one for all, > 0: under weights sized
                to the arm 1 / (omega^2 N_ii)^2, so that R weighs a table change by the joint
                error it equals under the nominal position gain (docs/method.md §16).
        """
        check_norm_optimal_weights(position_weight, velocity_weight, input_weight)
        scale = np.asarray(input_scale, dtype=float)
        if not (np.all(np.isfinite(scale)) and np.all(scale > 0)):
            raise ValueError(f"input_scale must be finite and > 0, got {scale}")
        self.input_scale = scale
        self.position_weight = float(position_weight)
        self.velocity_weight = float(velocity_weight)
        self.input_weight = float(input_weight)
        self._linearize = linearize
        self._nodes = np.asarray(nodes)
        self._interpolation = node_interpolation(grid, self._nodes, hold)
        self.tracking = bool(tracking)

    def _joint_input_weights(self, size: int) -> np.ndarray:
        """R per joint (N,): ``input_weight`` times ``input_scale``."""
        return self.input_weight * np.broadcast_to(self.input_scale, (size,))

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^i."""
        lifted_trial = self._linearize(table, self._nodes, trial)
        size = table.shape[0]
        lifted = lifted_trial.lifted()
        errors = np.vstack([trial.sensed_position_error, trial.sensed_velocity_error])
        weights = np.repeat([self.position_weight, self.velocity_weight], size)
        node_weights = _node_weights(lifted_trial.times[lifted_trial.nodes])
        if self.tracking:
            error = errors[:, self._nodes].T.ravel()
            error_weight = np.outer(node_weights, weights).ravel()
        else:
            lifted = lifted[-2 * size:]
            error, error_weight = errors[:, -1], weights
        change = norm_optimal_step(lifted, error, error_weight,
                                   np.outer(node_weights, self._joint_input_weights(size))
                                   .ravel())
        return table + change.reshape(-1, size).T @ self._interpolation.T


class NewtonRule:
    """The model-based update of the table's constant part for regulation (docs/method.md
    §15 (d)): W^i = W^{i-1} - step S^-1 e^{i-1}(t_f), S = de(t_f)/dW the sensitivity of
    the final position error to a constant change W of the whole table, from the model
    loop linearised along trial i-1. The error is the one the controller read.
    """

    name = "newton"

    def __init__(self, linearize: Linearization, nodes: np.ndarray, step: float):
        """
        Args:
            linearize: (the table, the nodes, its trial) -> the LiftedTrial
                (ModelLoopLinearizer or FrozenGainLinearizer).
            nodes: the nodes' indices into the table's grid.
            step: the step factor, in (0, 1].
        """
        check_newton_step(step)
        self.step = float(step)
        self._linearize = linearize
        self._nodes = np.asarray(nodes)

    def sensitivity(self, table: np.ndarray, trial: TrialData | None = None) -> np.ndarray:
        """S (N x N) along the trial ``table`` gives (``trial``, the one it ran, for a
        linearisation along the measured trial)."""
        size = table.shape[0]
        lifted = self._linearize(table, self._nodes, trial).lifted()
        final_position = lifted[-2 * size:-size]
        return final_position.reshape(size, -1, size).sum(axis=1)

    def update(self, table: np.ndarray, trial: TrialData) -> np.ndarray:
        """Returns H^i."""
        change = newton_step(self.sensitivity(table, trial),
                             trial.sensed_position_error[:, -1], self.step)
        return table + change[:, None]
