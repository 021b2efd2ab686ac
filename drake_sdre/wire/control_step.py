"""The control diagram stepped by its own discrete update, one robot state at a time
(docs/method.md §14 f).

A robot on the wire gives the controller one state per sample and wants the command
back within a fraction of the period. Advancing a Simulator to each sample costs more
than the law (event collection, the step's bookkeeping, an integrator over a diagram with
no continuous state). Nothing changes between samples in the control diagram (the sampled
controller's state is discrete, the sources are functions of time), so a sample is: the
state written into the fixed input, the clock set to the sample instant, the diagram's
one periodic discrete update evaluated and stored, the outputs read. That is what the
Simulator does at the sample, without the rest: the same LeafSystem computes the law, and
the same numbers come out (tests/test_franka.py compares a trial both ways).
"""

from __future__ import annotations

import numpy as np

from drake_sdre.experiments.diagram import ControlDiagram

__all__ = [
    "ControlStep",
]


class ControlStep:
    """One sample of a ControlDiagram at a time, by its discrete update."""

    def __init__(self, control: ControlDiagram, size: int, *, robot_gravity: bool = False):
        """
        Args:
            control: the control diagram (a sampled controller: one periodic discrete update,
                or none for a law without state).
            size: N, the number of joints.
            robot_gravity: the robot compensates gravity itself; the command then leaves out
                the diagram's gravity compensation (u_S + H, ``feedback`` plus ``feedforward``:
                g(q) is not computed for it).

        Raises:
            ValueError: the diagram has discrete updates of more than one period.
        """
        diagram = control.diagram
        self._diagram = diagram
        self._context = diagram.CreateDefaultContext()
        self._size = size
        self._robot_gravity = robot_gravity
        self._input = diagram.GetInputPort("estimated_state").FixValue(
            self._context, np.zeros(2 * size))
        self._updates = diagram.GetUniquePeriodicDiscreteUpdateAttribute() is not None
        if not self._updates and self._context.num_discrete_state_groups():
            raise ValueError("the control diagram's discrete updates have more than one "
                             "period; step it with a Simulator")
        self._control = diagram.GetOutputPort("control")
        self._feedback = diagram.GetOutputPort("feedback")
        self._feedforward = diagram.GetOutputPort("feedforward")
        self._table_system = control.feedforward
        self._table_context = control.feedforward.GetMyMutableContextFromRoot(self._context)
        self.outputs = {name: diagram.GetOutputPort(name) for name in
                        ("desired_state", "gains", "scaling", "lyapunov", "scaling_rates")
                        if diagram.HasOutputPort(name)}

    @property
    def context(self):
        """The diagram's Context (the outputs of ``outputs`` evaluate in it)."""
        return self._context

    def set_table(self, times: np.ndarray, table: np.ndarray) -> None:
        """The feedforward table H over ``times`` (N x len(times))."""
        self._table_system.SetTable(self._table_context, times, table)

    def start(self, state: np.ndarray) -> np.ndarray:
        """The command of the sample at t = 0 for the reading ``state`` ([q; v]): the
        initialization events run (the controller's first sample)."""
        self._write(state)
        self._context.SetTime(0.0)
        self._diagram.ExecuteInitializationEvents(self._context)
        return self._command()

    def step(self, time: float, state: np.ndarray) -> np.ndarray:
        """The command of the sample at ``time`` (s) for the reading ``state``."""
        self._write(state)
        self._context.SetTime(time)
        if self._updates:
            self._context.SetDiscreteState(
                self._diagram.EvalUniquePeriodicDiscreteUpdate(self._context))
        return self._command()

    def _write(self, state: np.ndarray) -> None:
        """The reading into the fixed input; GetMutableData each time, as it is what
        tells the systems downstream (the gravity compensation's cache) of the change."""
        self._input.GetMutableData().get_mutable_value().SetFromVector(state)

    def control(self) -> np.ndarray:
        """The diagram's whole torque (u_S + g + H) of the last sample, gravity included."""
        return self._control.Eval(self._context)

    def _command(self) -> np.ndarray:
        if self._robot_gravity:
            return self._feedback.Eval(self._context) + self._feedforward.Eval(self._context)
        return self._control.Eval(self._context)
