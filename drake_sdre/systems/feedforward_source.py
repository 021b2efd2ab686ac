"""FeedforwardSource: the ILC table H(t) as a Context parameter [E8]."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import AbstractParameterIndex, BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

__all__ = [
    "FeedforwardSource",
]


def _table(times, values, size: int, zero_order_hold: bool) -> PiecewisePolynomial:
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
    if zero_order_hold:
        return PiecewisePolynomial.ZeroOrderHold(times, values)
    return PiecewisePolynomial.FirstOrderHold(times, values)


class FeedforwardSource(LeafSystem):
    """Outputs the learned feedforward H(t), linearly interpolated over a time grid.

    Before the grid's start and after its end the first and last values are held. With
    ``zero_order_hold`` H(t) = H_k on [t_k, t_{k+1}) instead (a table indexed by sample,
    its grid the sample instants; the last column is never output). The
    table is an abstract parameter of the Context, so one built diagram serves every trial
    (replace it with ``SetTable``) and each Context holds its own table.

    Ports: output ``feedforward`` (H(t), N); no inputs.
    """

    def __init__(self, size: int, times, values=None, zero_order_hold: bool = False):
        """
        Args:
            size: N, the number of generalized coordinates.
            times: the default table's time grid (s), strictly increasing, >= 2 points.
            values: N x len(times) default values (zeros if None).
            zero_order_hold: hold each value until the next time instead of interpolating.
        """
        super().__init__()
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        self._size = size
        self._zero_order_hold = bool(zero_order_hold)
        values = np.zeros((size, len(times))) if values is None else values
        self._table_index = AbstractParameterIndex(self.DeclareAbstractParameter(
            Value(_table(times, values, size, self._zero_order_hold))))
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
        table = _table(times, values, self._size, self._zero_order_hold)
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
