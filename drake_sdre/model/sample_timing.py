"""Irregular sampling like the source's bench (docs/method.md §10, vp_experiment).

Each trial draws its own mean interval mu_i uniformly from [mean - trial_spread,
mean + trial_spread]; each of its sample intervals is mu_i + step_spread * xi, xi standard
normal, clipped to [min_interval, max_interval] and rounded to whole ``tick``s (a
controller's clock counts ticks). The draws come from numpy's default generator seeded
with (seed, trial), so a trial's instants depend on the seed and its number alone.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = [
    "SampleTiming",
]


@dataclasses.dataclass(frozen=True)
class SampleTiming:
    """The distribution of sample intervals (s).

    Attributes:
        samples: intervals per trial (the source: 250).
        mean: the mean interval over trials.
        trial_spread: half the range of a trial's own mean.
        step_spread: the standard deviation of an interval about its trial's mean.
        min_interval, max_interval: the range of an interval.
        tick: the clock's resolution; every instant is a whole number of ticks.
        seed: the generator's seed.
    """

    samples: int = 250
    mean: float = 0.028
    trial_spread: float = 0.002
    step_spread: float = 0.003
    min_interval: float = 0.02
    max_interval: float = 0.045
    tick: float = 2.0**-10
    seed: int = 1

    def __post_init__(self):
        if int(self.samples) != self.samples or self.samples < 1:
            raise ValueError(f"samples must be a whole number >= 1, got {self.samples}")
        for name in ("mean", "min_interval", "max_interval", "tick"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        for name in ("trial_spread", "step_spread"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if not self.tick <= self.min_interval <= self.max_interval:
            raise ValueError(f"need tick <= min_interval <= max_interval, got {self.tick}, "
                             f"{self.min_interval}, {self.max_interval}")
        if self.trial_spread >= self.mean:
            raise ValueError("trial_spread must be smaller than mean")

    def intervals(self, trial: int) -> np.ndarray:
        """Trial ``trial``'s sample intervals (``samples``,), whole ticks."""
        generator = np.random.default_rng([self.seed, trial])
        trial_mean = generator.uniform(self.mean - self.trial_spread,
                                       self.mean + self.trial_spread)
        drawn = trial_mean + self.step_spread * generator.standard_normal(self.samples)
        # tick <= min_interval: every interval is at least one tick
        ticks = np.round(np.clip(drawn, self.min_interval, self.max_interval) / self.tick)
        return ticks * self.tick

    def instants(self, trial: int) -> np.ndarray:
        """Trial ``trial``'s sample instants t_0 = 0 < ... < t_samples (``samples`` + 1,)."""
        return np.concatenate([[0.0], np.cumsum(self.intervals(trial))])
