"""Closed-form kinematics of the 3-DoF spherical (RRR articulated) arm of docs/method.md §10.

Conventions (models/spherical_3dof.urdf): joint 1 turns about the vertical z axis at
the base; joints 2 and 3 turn about horizontal axes, positive angles raising the links.
At q = 0 links 2 and 3 point along +x at the height d1. With r the horizontal distance
from the z axis and h the height above the shoulder:

    r = a2 cos q2 + a3 cos(q2 + q3),   h = a2 sin q2 + a3 sin(q2 + q3),
    p = (r cos q1, r sin q1, d1 + h).

Inverse kinematics keeps r >= 0 (the arm faces the target) and has two elbow branches:
"elbow_up" (q3 < 0: the elbow above the shoulder-to-tip line) and "elbow_down" (q3 > 0).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from drake_sdre.core import _validation

__all__ = [
    "Elbow",
    "SphericalArmGeometry",
]


class Elbow(enum.StrEnum):
    """The inverse kinematics' elbow branch."""

    UP = "elbow_up"  # q3 <= 0: the elbow above the shoulder-to-tip line
    DOWN = "elbow_down"  # q3 >= 0


@dataclass(frozen=True)
class SphericalArmGeometry:
    """Link lengths of the arm (m): d1 base height, a2 and a3 the upper links."""

    d1: float = 0.6
    a2: float = 0.5
    a3: float = 0.4

    def forward(self, q) -> np.ndarray:
        """Returns the end-effector position for joint angles q (3,)."""
        q1, q2, q3 = _validation.as_vector("q", q, 3)
        radius = self.a2 * np.cos(q2) + self.a3 * np.cos(q2 + q3)
        height = self.a2 * np.sin(q2) + self.a3 * np.sin(q2 + q3)
        return np.array([radius * np.cos(q1), radius * np.sin(q1), self.d1 + height])

    def inverse(self, position, elbow: Elbow | str = Elbow.UP) -> np.ndarray:
        """Returns joint angles q that put the end effector at ``position``.

        Args:
            position: the target (x, y, z) in metres.
            elbow: the branch (Elbow or its value).

        Returns:
            q (3,), with q1 in (-pi, pi].

        Raises:
            ValueError: an unknown branch, a target out of reach, or one on the joint-1
                axis (where q1 is undetermined).
        """
        elbow = _validation.choice("elbow", Elbow, elbow)
        x, y, z = _validation.as_vector("position", position, 3)
        radius = float(np.hypot(x, y))
        if radius < 1e-9:
            raise ValueError(f"target {position} lies on the joint-1 axis: q1 is undetermined")
        height = z - self.d1
        distance = float(np.hypot(radius, height))
        reach_max = self.a2 + self.a3
        reach_min = abs(self.a2 - self.a3)
        if distance > reach_max or distance < reach_min:
            raise ValueError(
                f"target {tuple(float(c) for c in (x, y, z))} is out of reach: its distance "
                f"from the shoulder is {distance:.4f} m, the arm reaches "
                f"[{reach_min:.4f}, {reach_max:.4f}] m")
        cosine = (distance**2 - self.a2**2 - self.a3**2) / (2.0 * self.a2 * self.a3)
        q3 = float(np.arccos(np.clip(cosine, -1.0, 1.0)))
        if elbow is Elbow.UP:
            q3 = -q3
        q2 = float(np.arctan2(height, radius)
                   - np.arctan2(self.a3 * np.sin(q3), self.a2 + self.a3 * np.cos(q3)))
        q1 = float(np.arctan2(y, x))
        return np.array([q1, q2, q3])
