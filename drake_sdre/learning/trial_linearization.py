"""The closed loop linearised along the measured trial with its gains frozen
(docs/method.md §15 (e)): a cheaper LiftedTrial for the model-based rules.

Along trial i-1 the controller logged K_SP(t), K_SD(t) and the torque u(t). Holding the
gains at their logged values, the controller's model in closed loop,
M(q) a + c(q, v) + g(q) + D_f v = -K_SP (q - q_d) - K_SD (v - v_d) + g(q) + H, varies as

    dz' = A(t) dz + B(t) dH,   z = [q; v],
    A = [[0, I], [-M^-1 (K_SP + d(M a + c)/dq), -M^-1 (K_SD + D_f + 2 C)]],   B = [[0], [M^-1]],

at the logged (q, v), with a = M^-1 (u - c - g - D_f v) the model's acceleration under the
logged torque, d(M a + c)/dq by central differences of M(q) a + c(q, v) (gravity cancels
against its compensation) and dc/dv = 2 C exactly (c is quadratic in v). No simulation is
run: one evaluation of M and c per state coordinate and point, against the model loop's
whole trial and (2n + N) loop derivatives per point. What it leaves out is how the gains
and r change with the state; the rules only need the lifted map to be near enough.
"""

from __future__ import annotations

import numpy as np

from drake_sdre.learning.lifted_model import LiftedTrial, linearisation_points
from drake_sdre.learning.trial_data import TrialData
from drake_sdre.model.dynamics import ManipulatorModel

__all__ = [
    "FrozenGainLinearizer",
    "frozen_gain_jacobians",
]

_RELATIVE_STEP = 6e-6  # central differences in q: h = eps^(1/3) (1 + |q_k|)


def frozen_gain_jacobians(model: ManipulatorModel, q: np.ndarray, v: np.ndarray,
                          torque: np.ndarray, position_gain: np.ndarray,
                          velocity_gain: np.ndarray, computed_torque: bool = False
                          ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the module's notes at one state.

    Args:
        model: the controller's model.
        q, v: the state.
        torque: the total actuation u (N).
        position_gain, velocity_gain: K_SP, K_SD.
        computed_torque: the controller cancels M a + c + D_f v itself (Drake's inverse
            dynamics controller, whose gains are M kp and M kd): then
            A = [[0, I], [-M^-1 K_SP, -M^-1 K_SD]].
    """
    size = model.num_coordinates
    mass = model.mass_matrix(q)
    if computed_torque:
        mass_inverse = np.linalg.inv(mass)
        A = np.zeros((2 * size, 2 * size))
        A[:size, size:] = np.eye(size)
        A[size:, :size] = -mass_inverse @ position_gain
        A[size:, size:] = -mass_inverse @ velocity_gain
        return A, np.vstack([np.zeros((size, size)), mass_inverse])
    bias = model.bias(q, v)
    mass_inverse = np.linalg.inv(mass)
    acceleration = mass_inverse @ (torque - bias - model.gravity(q) - model.damping() @ v)
    stiffness = np.empty((size, size))
    for k in range(size):
        step = _RELATIVE_STEP * (1.0 + abs(q[k]))
        up, down = q.copy(), q.copy()
        up[k] += step
        down[k] -= step
        stiffness[:, k] = ((model.mass_matrix(up) @ acceleration + model.bias(up, v)
                            - model.mass_matrix(down) @ acceleration - model.bias(down, v))
                           / (up[k] - down[k]))
    A = np.zeros((2 * size, 2 * size))
    A[:size, size:] = np.eye(size)
    A[size:, :size] = -mass_inverse @ (position_gain + stiffness)
    A[size:, size:] = -mass_inverse @ (velocity_gain + model.damping()
                                       + 2.0 * model.coriolis_matrix(q, v))
    B = np.zeros((2 * size, size))
    B[size:] = mass_inverse
    return A, B


class FrozenGainLinearizer:
    """Linearises the loop along the measured trial with frozen gains (a callable for the
    rules, like ModelLoopLinearizer, that reads the trial instead of simulating)."""

    def __init__(self, model: ManipulatorModel, table_times: np.ndarray, *, hold: bool,
                 computed_torque: bool = False):
        """
        Args:
            model: the controller's model.
            table_times: the table's grid in time (s).
            hold: the table is held from each column to the next.
            computed_torque: the controller cancels the model's dynamics
                (``frozen_gain_jacobians``).
        """
        self._model = model
        self._computed_torque = bool(computed_torque)
        self._times = np.asarray(table_times, dtype=float)
        self._hold = bool(hold)

    @property
    def table_times(self) -> np.ndarray:
        """The table's grid in time (s)."""
        return self._times

    def __call__(self, table: np.ndarray, nodes: np.ndarray,
                 refinement: np.ndarray | None = None,
                 trial: TrialData | None = None) -> LiftedTrial:
        """Linearises along ``trial`` (the table is the one it ran) at ``nodes`` (indices
        into the grid, from 0 to the last) and at the times ``refinement`` (s), the logs
        interpolated linearly between grid points.

        Raises:
            ValueError: bad nodes or refinement times, or no trial.
        """
        if trial is None:
            raise ValueError("the frozen-gain linearisation needs the trial it runs along")
        points, node_times = linearisation_points(self._times, nodes, refinement)
        logged = trial.times

        def at(signal: np.ndarray, t: float) -> np.ndarray:
            """A logged N x K (or K x N x N) signal at time t, linear between samples."""
            moved = np.moveaxis(signal, -1, 0) if signal.ndim == 2 else signal
            index = np.clip(np.searchsorted(logged, t) - 1, 0, logged.size - 2)
            share = (t - logged[index]) / (logged[index + 1] - logged[index])
            return (1 - share) * moved[index] + share * moved[index + 1]

        state_matrices, input_matrices = [], []
        for t in points:
            A, B = frozen_gain_jacobians(
                self._model, at(trial.position, t), at(trial.velocity, t),
                at(trial.torque, t), at(trial.position_gain, t), at(trial.velocity_gain, t),
                self._computed_torque)
            state_matrices.append(A)
            input_matrices.append(B)
        size = self._model.num_coordinates
        return LiftedTrial(points, np.array(state_matrices), np.array(input_matrices),
                           np.eye(2 * size), self._hold, np.searchsorted(points, node_times))
