"""SampledSystem: a LeafSystem mixin for sampling, regular or at scheduled instants.

Regular: the update runs at t = k h (a periodic event). Scheduled (``tick`` > 0): a
periodic event every tick checks the clock against the sample instants held in the Context
(an abstract parameter, so each trial may set its own with ``SetSampleInstants``) and runs
the update only at those; between them it does nothing. Every instant is a whole number of
ticks, so the check is exact. The default schedule is every h.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import AbstractParameterIndex, EventStatus

__all__ = ["SampledSystem"]


class SampledSystem:
    """The mixin; call ``_declare_sampling`` from the LeafSystem's constructor."""

    _sample_tick: float = 0.0

    def _declare_sampling(self, period: float, tick: float, update, initialize, *,
                          unrestricted: bool = False) -> None:
        """Declares ``initialize(context, state)`` at the initialization and
        ``update(context, state)`` at every later sample.

        Args:
            period: h (s), > 0.
            tick: 0 for regular sampling; else the clock's resolution (s), of which h is
                a whole multiple.
            update: the handler (a discrete or an unrestricted update).
            initialize: the handler at Simulator.Initialize() (the sample at t = 0).
            unrestricted: an unrestricted update (it runs before the discrete ones at the
                same instant, so a sensor updated so is read fresh by a sampled controller).
        """
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"the sample period must be finite and > 0, got {period}")
        if not (math.isfinite(tick) and tick >= 0):
            raise ValueError(f"sample_tick must be finite and >= 0, got {tick}")
        declare_periodic = (self.DeclarePeriodicUnrestrictedUpdateEvent if unrestricted
                            else self.DeclarePeriodicDiscreteUpdateEvent)
        declare_initial = (self.DeclareInitializationUnrestrictedUpdateEvent if unrestricted
                           else self.DeclareInitializationDiscreteUpdateEvent)
        declare_initial(initialize)
        self._sample_tick = float(tick)
        if tick == 0:
            declare_periodic(period, period, update)
            return
        ticks = period / tick
        if abs(ticks - round(ticks)) > 1e-9 * ticks:
            raise ValueError(f"the sample period {period} is not a whole number of ticks "
                             f"{tick}")
        self._schedule_index = AbstractParameterIndex(self.DeclareAbstractParameter(
            Value(_Schedule(period_ticks=round(ticks)))))

        def on_tick(context, state):
            count = round(context.get_time() / tick)
            schedule = context.get_abstract_parameter(self._schedule_index).get_value()
            if not schedule.holds(count):
                return EventStatus.DidNothing()
            update(context, state)
            return EventStatus.Succeeded()

        declare_periodic(tick, tick, on_tick)

    def _sample_number(self, context) -> int:
        """k of the sample at the context's time (scheduled systems): its place in the
        schedule."""
        schedule = context.get_abstract_parameter(self._schedule_index).get_value()
        return schedule.number(round(context.get_time() / self._sample_tick))

    @property
    def sample_tick(self) -> float:
        """The clock's resolution (s); 0 for regular sampling."""
        return self._sample_tick

    def SetSampleInstants(self, context, instants) -> None:
        """Makes the samples in ``context`` fall at ``instants`` (s): 0 first, strictly
        increasing, each a whole number of ticks. Needs a scheduled system (tick > 0)."""
        if self._sample_tick == 0:
            raise RuntimeError("this system samples regularly; build it with a sample_tick "
                               "to schedule its samples")
        instants = np.asarray(instants, dtype=float)
        counts = np.round(instants / self._sample_tick)
        if (instants.ndim != 1 or instants.size < 1 or not np.all(np.isfinite(instants))
                or instants[0] != 0 or np.any(np.diff(instants) <= 0)):
            raise ValueError("the sample instants must be finite, start at 0 and increase")
        if np.max(np.abs(counts * self._sample_tick - instants)) > 1e-9 * self._sample_tick:
            raise ValueError(f"every sample instant must be a whole number of ticks "
                             f"({self._sample_tick} s)")
        context.get_mutable_abstract_parameter(self._schedule_index).set_value(
            _Schedule(counts=counts.astype(np.int64)))


class _Schedule:
    """Sample instants in ticks: every ``period_ticks``, or the sorted ``counts``."""

    def __init__(self, period_ticks: int = 0, counts: np.ndarray | None = None):
        self.period_ticks = period_ticks
        self.counts = counts

    def holds(self, count: int) -> bool:
        if self.counts is None:
            return count % self.period_ticks == 0
        index = int(np.searchsorted(self.counts, count))
        return index < self.counts.size and self.counts[index] == count

    def number(self, count: int) -> int:
        if self.counts is None:
            return count // self.period_ticks
        return int(np.searchsorted(self.counts, count))
