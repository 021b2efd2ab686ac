"""The Drake LeafSystems of drake-sdre (docs/method.md §6)."""

from drake_sdre.systems.feedforward_source import FeedforwardSource
from drake_sdre.systems.gravity_compensation import GravityCompensation
from drake_sdre.systems.pd_controller import PDController, PDParameters
from drake_sdre.systems.sddre_controller import GainMode, SDDREController, SDDREParameters

__all__ = [
    "FeedforwardSource",
    "GainMode",
    "GravityCompensation",
    "PDController",
    "PDParameters",
    "SDDREController",
    "SDDREParameters",
]
