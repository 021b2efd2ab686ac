"""TrialData: one trial's logs resampled onto the table's time grid."""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = [
    "TrialData",
]


@dataclasses.dataclass
class TrialData:
    """A trial's signals on the grid (K points); N x K arrays unless noted.

    Attributes:
        times: the grid (K,).
        position, velocity: q, v of the simulated plant.
        desired_position, desired_velocity: q_d, v_d.
        torque: the total actuation u = u_S + g + H.
        position_gain, velocity_gain: K_SP(t), K_SD(t) (K x N x N).
        scaling: r(t) (K,), NaN where the controller has none.
        lyapunov: V(t) (K,), NaN where the controller has none.
        scaling_rates: the rho1 term of [E16] and rho2 of [E34] (2 x K), NaN likewise.
        sensed_position, sensed_velocity: what the controller read (an encoder's q^, v^),
            or None where it read the plant's state.
        actuator_command: the actuator's command (the rotor's pitch command, rad), or
            None where the plant takes the torque itself.
    """

    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    desired_position: np.ndarray
    desired_velocity: np.ndarray
    torque: np.ndarray
    position_gain: np.ndarray
    velocity_gain: np.ndarray
    scaling: np.ndarray
    lyapunov: np.ndarray
    scaling_rates: np.ndarray
    sensed_position: np.ndarray | None = None
    sensed_velocity: np.ndarray | None = None
    actuator_command: np.ndarray | None = None

    @property
    def position_error(self) -> np.ndarray:
        """e(t) = q - q_d."""
        return self.position - self.desired_position

    @property
    def velocity_error(self) -> np.ndarray:
        """e'(t) = v - v_d."""
        return self.velocity - self.desired_velocity

    @property
    def final_position_error(self) -> np.ndarray:
        """e(t_f) (N,)."""
        return self.position_error[:, -1]

    @property
    def final_velocity_error(self) -> np.ndarray:
        """e'(t_f) (N,)."""
        return self.velocity_error[:, -1]

    @property
    def sensed_position_error(self) -> np.ndarray:
        """The position error the controller read: q^ - q_d (q - q_d without a sensor)."""
        sensed = self.position if self.sensed_position is None else self.sensed_position
        return sensed - self.desired_position

    @property
    def sensed_velocity_error(self) -> np.ndarray:
        """The velocity error the controller read: v^ - v_d (v - v_d without a sensor)."""
        sensed = self.velocity if self.sensed_velocity is None else self.sensed_velocity
        return sensed - self.desired_velocity

    def lyapunov_rate(self) -> np.ndarray:
        """V'(t) by central differences of the logged V (docs/method.md §5)."""
        return np.gradient(self.lyapunov, self.times)

    def arrays(self) -> dict[str, np.ndarray]:
        """Returns the fields that hold data as a dict (for saving)."""
        return {name: value for name, value in dataclasses.asdict(self).items()
                if value is not None}
