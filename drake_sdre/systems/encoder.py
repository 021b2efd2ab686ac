"""Encoder: what a sampled controller reads of the plant's state (docs/method.md §10)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_sdre.model.vp_hardware import encoder_reading
from drake_sdre.systems.sampling import SampledSystem

__all__ = ["Encoder"]


class Encoder(SampledSystem, LeafSystem):
    """Optical encoders read at each sample: the angles rounded to whole counts, the
    velocities their backward difference over the interval that elapsed.

        q^_k = round(q(t_k) / c) c  (c = 2 pi / counts),
        v^_k = (q^_k - q^_{k-1}) / (t_k - t_{k-1}),

    with v^_0 = 0 (no earlier reading). Both are held until the next sample. The update is
    an unrestricted one, so a sampled controller's discrete update at the same instant
    reads this sample's values, not the previous ones.

    Ports: input ``state`` (x = [q; v], 2N); output ``measured_state`` ([q^; v^], 2N),
    which depends on this system's state alone.
    """

    def __init__(self, size: int, counts_per_revolution: int, sample_period: float,
                 sample_tick: float = 0.0):
        """
        Args:
            size: N, the number of joints (all revolute).
            counts_per_revolution: counts per turn (quadrature counts), >= 1.
            sample_period: h (s), > 0.
            sample_tick: 0 for samples every h; > 0 the clock's resolution of scheduled ones.
        """
        super().__init__()
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        if int(counts_per_revolution) != counts_per_revolution or counts_per_revolution < 1:
            raise ValueError(f"counts_per_revolution must be a whole number >= 1, got "
                             f"{counts_per_revolution}")
        self._size = size
        self._counts = int(counts_per_revolution)
        self._state_port = self.DeclareVectorInputPort("state", 2 * size)
        self.DeclareDiscreteState(2 * size + 1)
        self._measured_port = self.DeclareVectorOutputPort(
            "measured_state", 2 * size, self.CalcMeasuredState,
            prerequisites_of_calc={self.xd_ticket()})
        self._declare_sampling(sample_period, sample_tick, self._Read, self._ReadFirst,
                               unrestricted=True)

    @property
    def counts_per_revolution(self) -> int:
        """The encoder's counts per turn."""
        return self._counts

    def get_input_port_state(self):
        """The ``state`` input x = [q; v] (2N)."""
        return self._state_port

    def get_output_port_measured_state(self):
        """The ``measured_state`` output [q^; v^] (2N)."""
        return self._measured_port

    def _hold(self, context, state, previous) -> None:
        t = context.get_time()
        angles, velocities = encoder_reading(self._state_port.Eval(context)[: self._size], t,
                                             previous, self._counts)
        state.get_mutable_discrete_state().get_mutable_vector().SetFromVector(
            np.concatenate([angles, velocities, [t]]))

    def _ReadFirst(self, context, state) -> None:
        self._hold(context, state, None)

    def _Read(self, context, state) -> None:
        held = context.get_discrete_state_vector().value()
        self._hold(context, state, (held[: self._size], held[-1]))

    def CalcMeasuredState(self, context, output: BasicVector) -> None:
        """Writes the held [q^; v^]."""
        output.SetFromVector(context.get_discrete_state_vector().value()[: 2 * self._size])
