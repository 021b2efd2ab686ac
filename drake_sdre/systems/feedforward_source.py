"""FeedforwardSource: the ILC table H(t) as a Context parameter [E8]."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import AbstractParameterIndex, BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial


def _first_order_hold(times, values, size: int) -> PiecewisePolynomial:
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.ndim != 1 or times.size < 2:
        raise ValueError(f"the table's times must be a vector of >= 2 entries, got {times.shape}")
    if not np.all(np.diff(times) > 0):
        raise ValueError("the table's times must be strictly increasing")
    if values.shape != (size, times.size):
        raise ValueError(
            f"the table's values must be {size}x{times.size} (one column per time), got "
            f"{values.shape}")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
        raise ValueError("the table has a non-finite entry")
    return PiecewisePolynomial.FirstOrderHold(times, values)


class FeedforwardSource(LeafSystem):
    """Outputs the learned feedforward H(t), linearly interpolated over a time grid.

    Before the grid's start and after its end the first and last values are held. The
    table is an abstract parameter of the Context, so one built diagram serves every trial
    (replace it with ``SetTable``) and each Context holds its own table.

    Ports: output ``feedforward`` (H(t), N); no inputs.
    """

    def __init__(self, size: int, times, values=None):
        """Args:
        size: N, the number of generalized coordinates.
        times: the default table's time grid (s), strictly increasing, >= 2 points.
        values: N x len(times) default values (zeros if None).
        """
        super().__init__()
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        self._size = size
        values = np.zeros((size, len(times))) if values is None else values
        self._table_index = AbstractParameterIndex(
            self.DeclareAbstractParameter(Value(_first_order_hold(times, values, size))))
        self._feedforward_port = self.DeclareVectorOutputPort(
            "feedforward", size, self.CalcFeedforward,
            prerequisites_of_calc={self.time_ticket(),
                                   self.abstract_parameter_ticket(self._table_index)})

    def get_output_port_feedforward(self):
        """The ``feedforward`` output H(t) (N)."""
        return self._feedforward_port

    def SetTable(self, context, times, values) -> None:
        """Replaces the table in ``context`` (checked: grid, shape, finiteness).

        Args:
            context: this system's Context.
            times: the time grid (s), strictly increasing.
            values: N x len(times).
        """
        table = _first_order_hold(times, values, self._size)
        context.get_mutable_abstract_parameter(self._table_index).set_value(table)

    def GetTable(self, context) -> tuple[np.ndarray, np.ndarray]:
        """Returns (times, values) of the table in ``context``."""
        table = context.get_abstract_parameter(self._table_index).get_value()
        times = np.asarray(table.get_segment_times())
        return times, table.vector_values(times)

    def CalcFeedforward(self, context, output: BasicVector) -> None:
        """Writes H(t) at the context's time."""
        table = context.get_abstract_parameter(self._table_index).get_value()
        output.SetFromVector(table.value(context.get_time()).ravel())
