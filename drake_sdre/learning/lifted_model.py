"""The lifted model of a trial and the model-based learning steps (docs/method.md §15;
(a)-(d) are its equations).

A trial linearised along its trajectory is the linear time-varying system

    dz' = A(t) dz + B(t) du,   dz(0) = 0,

with z the closed loop's continuous state (plant and controller), du a change of the
feedforward table and y = C z the robot's [q; v]. The table's change is parametrised by its
values dc_j at nodes tau_0 < ... < tau_J (a subset of the table's grid): linear between
nodes (a first-order-hold table) or held from each node to the next (a table indexed by
sample). Over [tau_j, tau_{j+1}] A and B are taken constant (the mean of their values at
the two nodes) and the interval is solved exactly with a matrix exponential, so

    dz_{j+1} = Phi_j dz_j + Gamma0_j dc_j + Gamma1_j dc_{j+1}    (a)

(Gamma1 = 0 for a held table); an interval may be cut at more points where the loop
changes fast, its input still the two nodes' values interpolated. Stacking gives the
lifted map dy = G dc (b). Everything
here is numpy and scipy: the linearisation itself (the A_j, B_j) comes from
``drake_sdre.experiments.closed_loop_linearization``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

__all__ = [
    "LiftedTrial",
    "end_refinement",
    "hold_transition",
    "linear_transition",
    "linearisation_points",
    "newton_step",
    "node_interpolation",
    "norm_optimal_step",
]


def linear_transition(A: np.ndarray, B: np.ndarray, step: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact solution over ``step`` of z' = A z + B u with u linear from u0 to u1:
    z(step) = Phi z(0) + Gamma0 u0 + Gamma1 u1, (a).

    Returns:
        (Phi, Gamma0, Gamma1).
    """
    n, m = B.shape
    augmented = np.zeros((n + 2 * m, n + 2 * m))
    augmented[:n, :n] = A * step
    augmented[:n, n:n + m] = B * step
    augmented[n:n + m, n + m:] = np.eye(m)  # in s = t / step: u' = u1 - u0
    exponential = scipy.linalg.expm(augmented)
    from_start, from_change = exponential[:n, n:n + m], exponential[:n, n + m:]
    return exponential[:n, :n], from_start - from_change, from_change


def hold_transition(A: np.ndarray, B: np.ndarray, step: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact solution over ``step`` of z' = A z + B u with u held at u0:
    z(step) = Phi z(0) + Gamma0 u0 (Gamma1 = 0, for the same shape as linear_transition).

    Returns:
        (Phi, Gamma0, Gamma1).
    """
    n, m = B.shape
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = A * step
    augmented[:n, n:] = B * step
    exponential = scipy.linalg.expm(augmented)
    return exponential[:n, :n], exponential[:n, n:], np.zeros((n, m))


def end_refinement(end: float, grid_step: float, node_step: float, grading: float = 0.1,
                   halvings: int = 6) -> np.ndarray:
    """Points where the loop is linearised besides the nodes, graded towards the trial's
    end: where the time to go tau is below node_step / grading, spaced grading tau down to
    one grid step; then ``halvings`` points in the last grid step, halving the time to go.
    The gains change fastest as it vanishes (the regulation's velocity gain grows from 35
    to 2230 1/s over the last 20 ms, half of that in the last 0.5 ms).

    Args:
        end: t_f (s).
        grid_step: the table's grid step in time (s).
        node_step: the nodes' spacing (s).
        grading: the spacing's share of the time to go, in (0, 1).
        halvings: the points inside the last grid step.

    Returns:
        The points (s), increasing, inside (0, end).
    """
    to_go, graded = min(node_step / grading, end), []
    while to_go > grid_step:
        graded.append(to_go)
        to_go *= 1.0 - grading
    graded += list(grid_step * 0.5 ** np.arange(1, halvings + 1))
    points = end - np.array(graded)
    return points[points > 0]


def linearisation_points(times: np.ndarray, nodes, refinement=None
                         ) -> tuple[np.ndarray, np.ndarray]:
    """(the points a trial is linearised at, the nodes' times): the nodes (indices into
    the grid ``times``, increasing from 0 to the last) and the ``refinement`` times (s)
    inside the trial, merged and sorted.

    Raises:
        ValueError: bad nodes or refinement times.
    """
    nodes = np.asarray(nodes)
    if (nodes.ndim != 1 or nodes.size < 2 or nodes[0] != 0
            or nodes[-1] != times.size - 1 or np.any(np.diff(nodes) <= 0)):
        raise ValueError("the nodes must be increasing grid indices from 0 to the last")
    node_times = times[nodes]
    extra = np.asarray([] if refinement is None else refinement, dtype=float)
    if np.any(extra <= 0) or np.any(extra >= node_times[-1]):
        raise ValueError("the refinement times must lie inside the trial")
    return np.union1d(node_times, extra), node_times


def node_interpolation(grid: np.ndarray, nodes: np.ndarray, hold: bool) -> np.ndarray:
    """P (K x J+1): the table's change on its grid from the nodes' values, dH = dc P^T.

    Args:
        grid: the table's grid (K,), increasing.
        nodes: the nodes' indices into the grid, increasing, the first 0 and the last K-1.
        hold: each node's value held up to the next node (else linear between nodes).
    """
    grid = np.asarray(grid, dtype=float)
    nodes = np.asarray(nodes)
    node_times = grid[nodes]
    interpolation = np.zeros((grid.size, nodes.size))
    if hold:
        owner = np.searchsorted(nodes, np.arange(grid.size), side="right") - 1
        interpolation[np.arange(grid.size), owner] = 1.0
        return interpolation
    for j in range(nodes.size):
        unit = np.zeros(nodes.size)
        unit[j] = 1.0
        interpolation[:, j] = np.interp(grid, node_times, unit)
    return interpolation


@dataclasses.dataclass
class LiftedTrial:
    """A trial linearised at points t_0 < ... < t_P, some of them the table's nodes.

    Attributes:
        times: the points t_p (P+1,), where the loop was linearised.
        state_matrices: A_p (P+1 x n x n).
        input_matrices: B_p (P+1 x n x m).
        output: C (p x n), y = C z the robot's [q; v].
        hold: the table is held between nodes (else linear).
        nodes: the nodes' places among the points (J+1,), increasing, the first 0 and the
            last P; the points between two nodes refine that interval.
    """

    times: np.ndarray
    state_matrices: np.ndarray
    input_matrices: np.ndarray
    output: np.ndarray
    hold: bool
    nodes: np.ndarray

    def lifted(self) -> np.ndarray:
        """G ((J+1) p x (J+1) m), (b): dy at every node, node after node, from dc (node
        after node, m values each); dy_0 = 0. Over each interval between points A and B
        are the mean of their ends' and the interval is solved exactly, (a), with the
        input there the nodes' values interpolated."""
        times, nodes = self.times, np.asarray(self.nodes)
        A, B = self.state_matrices, self.input_matrices
        n, m = B.shape[1:]
        response = np.zeros((n, nodes.size * m))  # dz at the point, a function of dc
        rows = [self.output @ response]
        solve = hold_transition if self.hold else linear_transition
        for j in range(nodes.size - 1):
            begin, end = times[nodes[j]], times[nodes[j + 1]]
            left, right = slice(j * m, (j + 1) * m), slice((j + 1) * m, (j + 2) * m)
            for point in range(nodes[j], nodes[j + 1]):
                phi, start, finish = solve(0.5 * (A[point] + A[point + 1]),
                                           0.5 * (B[point] + B[point + 1]),
                                           times[point + 1] - times[point])
                share_a = (times[point] - begin) / (end - begin)  # the right node's share
                share_b = (times[point + 1] - begin) / (end - begin)
                response = phi @ response
                if self.hold:
                    response[:, left] += start
                else:
                    response[:, left] += start * (1 - share_a) + finish * (1 - share_b)
                    response[:, right] += start * share_a + finish * share_b
            rows.append(self.output @ response)
        return np.vstack(rows)


def norm_optimal_step(lifted: np.ndarray, error: np.ndarray, error_weight: np.ndarray,
                      input_weight: np.ndarray) -> np.ndarray:
    """The change dc minimising |e + G dc|^2_Q + |dc|^2_R, (c):
    dc = -(G^T Q G + R)^-1 G^T Q e.

    Args:
        lifted: G (p x q).
        error: e (p,), the last trial's error on the same rows.
        error_weight: Q (p,) diagonal, >= 0.
        input_weight: R (q,) diagonal, > 0.
    """
    weighted = lifted.T * error_weight  # G^T Q
    normal = weighted @ lifted + np.diag(input_weight)
    return -scipy.linalg.solve(normal, weighted @ error, assume_a="pos")


def newton_step(sensitivity: np.ndarray, final_error: np.ndarray, step: float) -> np.ndarray:
    """dW = -step S^-1 e_f, (d).

    Raises:
        ValueError: S is singular (the final error does not depend on the table).
    """
    try:
        return -step * np.linalg.solve(sensitivity, final_error)
    except np.linalg.LinAlgError:
        raise ValueError("the final error's sensitivity to the table is singular") from None
