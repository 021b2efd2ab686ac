"""The move that brings the robot to a trial's start between trials (docs/method.md §14).

A quintic path from where the robot is to the start, at rest at both ends,

    q_r(t) = q_a + (q_b - q_a) s(t / T),   s(x) = 10 x^3 - 15 x^4 + 6 x^5  (x in [0, 1]),

followed by PID with gravity compensation on the controller's model, its three poles at
-omega (omega = 2 pi f) for the inertia at the start, M_b = M(q_b) + J_floor (J_floor the
wire's return_inertia_floor times I, 0 by default):

    u = g(q) + M_b (3 omega^2 e + 3 omega e' + omega^3 integral of e),  e = q_r - q,

the integral accumulating only once the path has ended (t >= T) and its torque clipped
at a tenth of the effort limits and at what the proportional term gives for 0.05 of the
joint's unit (the integral with it: a joint's friction is held off, a wind-up is not), and
u at the limits. It is the robot's positioning, no trial: the learning never sees it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "RestTimer",
    "ReturnMove",
    "at_rest",
    "quintic_path",
]

INTEGRAL_SHARE = 0.1  # of the effort limits, the most the integral term applies
INTEGRAL_ERROR = 0.05  # rad or m: nor more than the proportional term for this error


def quintic_path(start: np.ndarray, goal: np.ndarray, duration: float,
                 t: float) -> tuple[np.ndarray, np.ndarray]:
    """(q_r(t), q_r'(t)) of the quintic path from ``start`` to ``goal`` over ``duration``;
    the goal at rest from ``duration`` on."""
    x = min(max(t / duration, 0.0), 1.0)
    shape = x**3 * (10 - 15 * x + 6 * x**2)
    rate = 30 * x**2 * (1 - x) ** 2 / duration if t < duration else 0.0
    return start + (goal - start) * shape, (goal - start) * rate


def at_rest(state: np.ndarray, goal: np.ndarray, position_tolerance: float,
            velocity_tolerance: float) -> bool:
    """Whether every joint of ``state`` = [q; v] is within ``position_tolerance`` of
    ``goal`` and slower than ``velocity_tolerance``."""
    size = goal.size
    return bool(np.all(np.abs(state[:size] - goal) <= position_tolerance)
                and np.all(np.abs(state[size:]) <= velocity_tolerance))


class ReturnMove:
    """The PID move of one return, from the state it starts at to ``goal``."""

    def __init__(self, model, start: np.ndarray, goal: np.ndarray, duration: float,
                 bandwidth_hz: float, inertia_floor: float = 0.0):
        """
        Args:
            model: the controller's ManipulatorModel (g(q), M(q), the effort limits).
            start: q where the move begins (N,).
            goal: the trial's start q (N,).
            duration: T (s), > 0.
            bandwidth_hz: f (Hz), > 0.
            inertia_floor: J_floor (kg m^2), >= 0.
        """
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"the return's duration must be > 0, got {duration}")
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
            raise ValueError(f"the return's bandwidth must be > 0, got {bandwidth_hz}")
        if not (math.isfinite(inertia_floor) and inertia_floor >= 0):
            raise ValueError(f"the return's inertia floor must be >= 0, got {inertia_floor}")
        self._model = model
        self._start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        self._duration = float(duration)
        omega = 2 * math.pi * bandwidth_hz
        inertia = model.mass_matrix(self.goal) + inertia_floor * np.eye(self.goal.size)
        self._gains = (3 * omega**2 * inertia, 3 * omega * inertia, omega**3 * inertia)
        self._limits = model.effort_limits()
        self._integral_limit = np.minimum(INTEGRAL_SHARE * self._limits,
                                          INTEGRAL_ERROR * np.abs(self._gains[0]).sum(axis=1))
        self._integral = np.zeros_like(self.goal)
        self._last_time: float | None = None

    def torque(self, t: float, state: np.ndarray) -> np.ndarray:
        """The command at time ``t`` (s since the move began) for the reading ``state``."""
        size = self.goal.size
        q, v = state[:size], state[size:]
        reference, rate = quintic_path(self._start, self.goal, self._duration, t)
        error = reference - q
        if self._last_time is not None and t >= self._duration:
            self._integral += error * (t - self._last_time)
        self._last_time = t
        proportional, derivative, integral = self._gains
        held = np.clip(integral @ self._integral, -self._integral_limit, self._integral_limit)
        self._integral = np.linalg.solve(integral, held)  # no wind-up past the clip
        command = (self._model.gravity(q) + proportional @ error
                   + derivative @ (rate - v) + held)
        return np.clip(command, -self._limits, self._limits)


class RestTimer:
    """Whether a return is done: the robot at rest for ``rest_time`` without a break."""

    def __init__(self, rest_time: float):
        """
        Args:
            rest_time: how long (s) the robot must rest without a break.
        """
        self._rest_time = rest_time
        self._since: float | None = None

    def done(self, t: float, resting: bool) -> bool:
        """Whether the robot, ``resting`` or not at time ``t`` (s), has rested long enough."""
        if not resting:
            self._since = None
            return False
        if self._since is None:
            self._since = t
        return t - self._since >= self._rest_time
