"""The Drake LeafSystems of drake-sdre (docs/method.md §6, §10)."""

from drake_sdre.systems.encoder import Encoder
from drake_sdre.systems.feedforward_source import FeedforwardSource
from drake_sdre.systems.gravity_compensation import GravityCompensation
from drake_sdre.systems.inverse_dynamics_baseline import InverseDynamicsBaseline
from drake_sdre.systems.pd_controller import PDController, PDParameters
from drake_sdre.systems.pivot_friction import CoulombFriction
from drake_sdre.systems.rotor_actuator import PitchCommand, PitchServo, RotorTorque
from drake_sdre.systems.sddre_controller import GainMode, SDDREController, SDDREParameters

__all__ = [
    "CoulombFriction",
    "Encoder",
    "FeedforwardSource",
    "GainMode",
    "GravityCompensation",
    "InverseDynamicsBaseline",
    "PDController",
    "PDParameters",
    "PitchCommand",
    "PitchServo",
    "RotorTorque",
    "SDDREController",
    "SDDREParameters",
]
