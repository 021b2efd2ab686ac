"""The VP pendulum bench's imperfections as pure numerics (docs/method.md §10, vp_experiment).

The rotor: a blade pitch beta gives a thrust linear in pitch, T = s (beta - beta_0) for
beta >= beta_0 and T = a s (beta - beta_0) below, with s = k omega^2 / beta_ref the slope at
the rotor speed omega that the PWM fraction gives, a the negative side's ratio (the blades
move asymmetrically) and beta_0 the zero-pitch offset; the torque about the pivot is
T times the lever arm. The controller's software inverts the ideal map (a = 1, beta_0 = 0):
beta_cmd = tau / (lever s). The servo: a first-order lag towards the command clipped to
the pitch range, its rate clipped to the servo's rate limit. The pivot: Coulomb friction
smoothed over a small velocity. The encoder: the angle rounded to whole counts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = [
    "BenchEffects",
    "PivotFriction",
    "RotorActuator",
    "encoder_reading",
    "quantize_angle",
]


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value}")


@dataclasses.dataclass(frozen=True)
class RotorActuator:
    """The variable-pitch rotor and its pitch servo (models/README.md gives each value's case).

    Attributes:
        lift_constant: k of the source's Table 3 (N s^2 / rad^2): T = k omega^2 at beta_ref.
        full_power_speed: the rotor speed at 100 % PWM (rad/s).
        pwm_fraction: the PWM power the motors run at (the source: 0.66).
        reference_pitch: beta_ref, the blade pitch at which T = k omega^2 (rad).
        lever_arm: pivot to rotor shaft (m).
        pitch_limit: the blades' range +-beta_max (rad).
        servo_time_constant: the servo's first-order lag (s).
        servo_rate_limit: the servo's largest |beta'| (rad/s).
        negative_pitch_ratio: a, thrust per pitch below beta_0 over that above it.
        zero_pitch_offset: beta_0, the blade angle that gives no thrust (rad).
    """

    lift_constant: float = 3.32e-6
    full_power_speed: float = 1150.0
    pwm_fraction: float = 0.66
    reference_pitch: float = math.radians(10.0)
    lever_arm: float = 0.58
    pitch_limit: float = math.radians(25.0)
    servo_time_constant: float = 0.025
    servo_rate_limit: float = 8.0
    negative_pitch_ratio: float = 0.85
    zero_pitch_offset: float = math.radians(0.6)

    def __post_init__(self):
        for item in dataclasses.fields(self):
            value = getattr(self, item.name)
            if item.name == "zero_pitch_offset":
                if not math.isfinite(value):
                    raise ValueError(f"zero_pitch_offset must be finite, got {value}")
            else:
                _positive(item.name, value)
        if self.pwm_fraction > 1:
            raise ValueError(f"pwm_fraction must lie in (0, 1], got {self.pwm_fraction}")

    @property
    def rotor_speed(self) -> float:
        """omega = pwm_fraction * full_power_speed (rad/s)."""
        return self.pwm_fraction * self.full_power_speed

    @property
    def thrust_slope(self) -> float:
        """s = k omega^2 / beta_ref (N/rad), the ideal thrust per pitch."""
        return self.lift_constant * self.rotor_speed**2 / self.reference_pitch

    @property
    def torque_limit(self) -> float:
        """The largest torque the ideal map gives inside the pitch range (N m)."""
        return self.lever_arm * self.thrust_slope * self.pitch_limit

    def pitch_command(self, torque: float) -> float:
        """The controller's inverse of the ideal map: beta_cmd = tau / (lever s) (rad)."""
        return torque / (self.lever_arm * self.thrust_slope)

    def servo_rate(self, pitch: float, command: float) -> float:
        """beta' = clip((clip(command, +-beta_max) - beta) / T_s, +-rate limit) (rad/s)."""
        target = min(max(command, -self.pitch_limit), self.pitch_limit)
        rate = (target - pitch) / self.servo_time_constant
        return min(max(rate, -self.servo_rate_limit), self.servo_rate_limit)

    def torque(self, pitch: float) -> float:
        """The torque about the pivot at blade pitch ``pitch`` (N m), asymmetric, offset."""
        angle = pitch - self.zero_pitch_offset
        slope = self.thrust_slope * (1.0 if angle >= 0 else self.negative_pitch_ratio)
        return self.lever_arm * slope * angle


@dataclasses.dataclass(frozen=True)
class PivotFriction:
    """Coulomb friction at the pivot, -F_c tanh(v / v_s) (the viscous D_f is the URDF's).

    Attributes:
        coulomb_torque: F_c (N m), >= 0.
        smoothing_velocity: v_s (rad/s), > 0: below it the friction ramps through zero.
    """

    coulomb_torque: float = 0.02
    smoothing_velocity: float = 0.01

    def __post_init__(self):
        if not (math.isfinite(self.coulomb_torque) and self.coulomb_torque >= 0):
            raise ValueError(f"coulomb_torque must be finite and >= 0, got "
                             f"{self.coulomb_torque}")
        _positive("smoothing_velocity", self.smoothing_velocity)

    def torque(self, velocity: np.ndarray) -> np.ndarray:
        """-F_c tanh(v / v_s) per joint (N m)."""
        return -self.coulomb_torque * np.tanh(np.asarray(velocity) / self.smoothing_velocity)


def quantize_angle(angle: np.ndarray, counts_per_revolution: int) -> np.ndarray:
    """The angle an encoder of ``counts_per_revolution`` reads: rounded to whole counts."""
    step = 2.0 * math.pi / counts_per_revolution
    return np.round(np.asarray(angle, dtype=float) / step) * step


def encoder_reading(position: np.ndarray, t: float, previous: tuple[np.ndarray, float] | None,
                    counts_per_revolution: int) -> tuple[np.ndarray, np.ndarray]:
    """An encoder's reading at ``t``: the angles rounded to whole counts and the velocities
    their backward difference from the ``previous`` reading (its angles, its time), zero at
    the first.

    Returns:
        (the angles, the velocities).
    """
    angles = quantize_angle(position, counts_per_revolution)
    if previous is None:
        return angles, np.zeros_like(angles)
    return angles, (angles - previous[0]) / (t - previous[1])


@dataclasses.dataclass(frozen=True)
class BenchEffects:
    """The simulated bench's imperfections, each None when switched off (all None: the
    ideal plant, which the controller's model describes).

    Attributes:
        actuator: the rotor and its servo between the commanded torque and the plant (1 DoF).
        friction: the pivot's Coulomb friction.
        encoder_counts: the encoders' counts per revolution (read at the controller's
            samples; needs a sampled controller).
    """

    actuator: RotorActuator | None = None
    friction: PivotFriction | None = None
    encoder_counts: int | None = None

    def check_robot(self, actuation: np.ndarray) -> None:
        """Refuses a rotor for a robot other than one joint with one actuator.

        Args:
            actuation: the robot's actuation matrix.
        """
        if self.actuator is not None and not np.array_equal(actuation, np.eye(1)):
            raise ValueError("the rotor actuator drives a plant of one actuated joint")
