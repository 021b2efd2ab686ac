"""Layer 4, systems: the Drake LeafSystems of drake-sdre (docs/method.md §6, §10), thin
wrappers around the numerics.

The SDDRE controller (``sddre_controller``), the PD controller (``pd_controller``) and
Drake's inverse dynamics controller (``inverse_dynamics_baseline``) in the same ports
(``controller_ports``), gravity compensation (``gravity_compensation``), the ILC
feed-forward source (``feedforward_source``), sampling at scheduled instants
(``sampling``), and the VP bench's rotor (``rotor_actuator``), pivot friction
(``pivot_friction``) and encoder (``encoder``).

May import: core, model, control, learning.
"""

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
