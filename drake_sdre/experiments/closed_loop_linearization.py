"""The controller's model in closed loop, linearised along a trial (docs/method.md §15).

The model loop is the diagram of docs/method.md §6 with the controller's model as its
plant (its payload and damping, no bench) and the controller continuous, so its state is
continuous alone. ``ModelLoopLinearizer`` runs it from x(0) with a table and, at each node
of the table's grid, differentiates the loop's time derivatives numerically: A_j by central
differences in each state (the step eps^(1/3) scaled to the state's size, which balances
truncation and rounding: about 1e-10 relative, and exact to rounding for a linear loop),
B_j by a change of the table (the loop is affine in the feedforward, so one difference is
exact to rounding). The
result is a LiftedTrial (drake_sdre.learning.lifted_model).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from drake_sdre.experiments.diagram import ControlledPlant
from drake_sdre.learning.lifted_model import LiftedTrial, linearisation_points

__all__ = [
    "ModelLoopLinearizer",
]

_RELATIVE_STEP = 6e-6  # central differences in z: h = eps^(1/3) (1 + |z_k|)
_TABLE_STEP = 1.0  # N m (or N): the change of the table for B (exact: the loop is affine in it)


class ModelLoopLinearizer:
    """Linearises the model loop along the trial a table gives (a callable for the rules)."""

    def __init__(self, model_loop: ControlledPlant, initial_state: np.ndarray,
                 table_times: np.ndarray, *, hold: bool,
                 simulator_config: SimulatorConfig | None = None):
        """
        Args:
            model_loop: the model loop's diagram (continuous state only).
            initial_state: x(0) = [q; v].
            table_times: the table's grid in time (s), its columns' instants.
            hold: the table is held from each column to the next (a table indexed by sample).
            simulator_config: the integrator (Drake's default if None).

        Raises:
            ValueError: the model loop has discrete or abstract state (a sampled
                controller).
        """
        self._loop = model_loop
        self._initial_state = np.asarray(initial_state, dtype=float)
        self._times = np.asarray(table_times, dtype=float)
        self._hold = bool(hold)
        self._simulator = Simulator(model_loop.diagram)
        self._simulator_config = simulator_config or SimulatorConfig()
        ApplySimulatorConfig(self._simulator_config, self._simulator)
        root = self._simulator.get_mutable_context()
        if root.num_discrete_state_groups() or root.num_abstract_states():
            raise ValueError("the model loop must have continuous state only (a continuous "
                             "controller)")
        self._size = model_loop.controller_model.num_coordinates
        self._scratch = root.Clone()
        self._shifted = [root.Clone() for _ in range(self._size)]
        self._output = self._output_matrix()

    @property
    def controller(self):
        """The model loop's controller (its tunables live in ``root_context``)."""
        return self._loop.controller

    @property
    def table_times(self) -> np.ndarray:
        """The table's grid in time (s)."""
        return self._times

    @property
    def root_context(self):
        """The model loop's root Context."""
        return self._simulator.get_mutable_context()

    def _output_matrix(self) -> np.ndarray:
        """C: the robot's [q; v] from the loop's continuous state (probed, so any order of
        the diagram's states and any other models in the plant are handled)."""
        loop, scratch = self._loop, self._scratch
        plant_context = loop.plant.GetMyContextFromRoot(scratch)
        count = scratch.num_continuous_states()
        scratch.SetContinuousState(np.zeros(count))
        base = loop.robot_state(plant_context)
        columns = []
        for k in range(count):
            unit = np.zeros(count)
            unit[k] = 1.0
            scratch.SetContinuousState(unit)
            columns.append(loop.robot_state(plant_context) - base)
        return np.array(columns).T

    def _set_table(self, context, table: np.ndarray) -> None:
        feedforward = self._loop.feedforward
        feedforward.SetTable(feedforward.GetMyMutableContextFromRoot(context), self._times,
                             table)

    def _derivatives(self, context, state: np.ndarray) -> np.ndarray:
        context.SetContinuousState(state)
        return self._loop.diagram.EvalTimeDerivatives(context).CopyToVector()

    def _jacobians(self, root) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) at the root Context's time and state."""
        state = root.get_continuous_state_vector().CopyToVector()
        scratch, t = self._scratch, root.get_time()
        scratch.SetTime(t)
        nominal = self._derivatives(scratch, state)
        A = np.empty((state.size, state.size))
        for k in range(state.size):
            up, down = state.copy(), state.copy()
            up[k] += _RELATIVE_STEP * (1.0 + abs(state[k]))
            down[k] -= _RELATIVE_STEP * (1.0 + abs(state[k]))
            A[:, k] = ((self._derivatives(scratch, up) - self._derivatives(scratch, down))
                       / (up[k] - down[k]))
        B = np.empty((state.size, self._size))
        for i, shifted in enumerate(self._shifted):
            shifted.SetTime(t)
            B[:, i] = (self._derivatives(shifted, state) - nominal) / _TABLE_STEP
        return A, B

    def __call__(self, table: np.ndarray, nodes: np.ndarray,
                 refinement: np.ndarray | None = None) -> LiftedTrial:
        """Runs the model loop with ``table`` (N x K) and linearises it at ``nodes``
        (indices into the table's grid, increasing from 0 to its last) and at the times
        ``refinement`` (s) between them.

        Raises:
            ValueError: bad nodes or refinement times.
            RuntimeError: the model loop's simulation failed.
        """
        points, node_times = linearisation_points(self._times, nodes, refinement)
        loop, simulator = self._loop, self._simulator
        # A fresh integrator each call (its step-size memory would carry over from the
        # call before): the lifted trial depends on the table and the trial alone.
        ApplySimulatorConfig(self._simulator_config, simulator)
        root = simulator.get_mutable_context()
        root.SetTime(0.0)
        loop.apply_plant_settings(root)
        loop.reset_plant_state(loop.plant.GetMyMutableContextFromRoot(root),
                               self._initial_state)
        self._set_table(root, table)
        for logger in loop.loggers.values():
            logger.FindMutableLog(root).Clear()
        simulator.Initialize()
        self._scratch.SetTimeStateAndParametersFrom(root)
        for i, shifted in enumerate(self._shifted):
            shifted.SetTimeStateAndParametersFrom(root)
            change = np.zeros_like(table)
            change[i] = _TABLE_STEP
            self._set_table(shifted, table + change)
        state_matrices, input_matrices = [], []
        for t in points:
            if t > root.get_time():
                simulator.AdvanceTo(t)
            A, B = self._jacobians(root)
            state_matrices.append(A)
            input_matrices.append(B)
        return LiftedTrial(points, np.array(state_matrices), np.array(input_matrices),
                           self._output.copy(), self._hold,
                           np.searchsorted(points, node_times))
