"""End-effector paths for tracking on any arm (docs/method.md §10, robot_tracking): a
line, a circle of a given radius and plane, or straight segments through waypoints, each
timed by the rest-to-rest quintic. Pure numerics: points in metres, times in seconds.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from drake_sdre.core import _validation

__all__ = [
    "CartesianPath",
    "PathKind",
    "circle_path",
    "line_path",
    "waypoint_path",
]


class PathKind(enum.StrEnum):
    """The shape of an end-effector path."""

    LINE = "line"  # start to target
    CIRCLE = "circle"  # one turn about a centre, in the plane normal to a vector
    WAYPOINTS = "waypoints"  # straight segments, at rest at each waypoint


def _quintic(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


@dataclasses.dataclass(frozen=True)
class CartesianPath:
    """A path of the end effector and its timing over ``duration``.

    Attributes:
        kind: its shape.
        points: the corner points (line and waypoints: the ends of each segment), or for a
            circle its start point.
        duration: the time to run it (s); the last point is held after it.
        center, axis_u, axis_w, radius: a circle's centre, the unit vectors of its plane
            (the start is center + radius axis_u) and its radius (m); unused otherwise.
    """

    kind: PathKind
    points: np.ndarray
    duration: float
    center: np.ndarray | None = None
    axis_u: np.ndarray | None = None
    axis_w: np.ndarray | None = None
    radius: float = 0.0

    @property
    def start(self) -> np.ndarray:
        """The point the path starts at."""
        return self.points[0].copy()

    def positions(self, times) -> np.ndarray:
        """p(t) at ``times`` (K x 3)."""
        times = np.asarray(times, dtype=float)
        if self.kind is PathKind.CIRCLE:
            angle = 2.0 * math.pi * _quintic(times / self.duration)
            return (self.center + self.radius * (np.cos(angle)[:, None] * self.axis_u
                                                 + np.sin(angle)[:, None] * self.axis_w))
        ends = self.points
        lengths = np.linalg.norm(np.diff(ends, axis=0), axis=1)
        boundaries = self.duration * np.concatenate([[0.0], np.cumsum(lengths)]) / lengths.sum()
        segment = np.clip(np.searchsorted(boundaries, times, side="right") - 1, 0,
                          lengths.size - 1)
        span = boundaries[segment + 1] - boundaries[segment]
        fraction = _quintic((times - boundaries[segment]) / span)
        return ends[segment] + fraction[:, None] * (ends[segment + 1] - ends[segment])


def _duration(duration: float) -> float:
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"the path's duration must be > 0 s, got {duration}")
    return float(duration)


def line_path(start, target, duration: float) -> CartesianPath:
    """The straight line from ``start`` to ``target`` (m) in ``duration`` (s)."""
    start = _validation.as_vector("start", start, 3)
    target = _validation.as_vector("target", target, 3)
    if np.linalg.norm(target - start) == 0:
        raise ValueError("a line needs a target other than its start")
    return CartesianPath(PathKind.LINE, np.array([start, target]), _duration(duration))


def waypoint_path(waypoints, duration: float) -> CartesianPath:
    """Straight segments through ``waypoints`` (P x 3, P >= 2), each timed by the quintic
    over a share of ``duration`` proportional to its length (at rest at each waypoint)."""
    points = np.asarray(waypoints, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f"waypoints must be two or more points (x, y, z), got shape "
                         f"{points.shape}")
    if not np.isfinite(points).all():
        raise ValueError("waypoints must be finite")
    if np.any(np.linalg.norm(np.diff(points, axis=0), axis=1) == 0):
        raise ValueError("two consecutive waypoints are the same point")
    return CartesianPath(PathKind.WAYPOINTS, points, _duration(duration))


def circle_path(start, radius: float, normal, duration: float) -> CartesianPath:
    """One turn of the circle of ``radius`` (m) that starts at ``start`` in the plane normal
    to ``normal``: its centre lies ``radius`` from the start along the plane's direction
    closest to -x (or -y where the normal is along x), so the circle is drawn the same way
    whatever the arm."""
    start = _validation.as_vector("start", start, 3)
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"the circle's radius must be > 0 m, got {radius}")
    normal = _validation.as_vector("normal", normal, 3)
    if np.linalg.norm(normal) == 0:
        raise ValueError("the circle's normal must not be zero")
    normal = normal / np.linalg.norm(normal)
    reference = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    axis_u = reference - (reference @ normal) * normal
    axis_u /= np.linalg.norm(axis_u)
    axis_w = np.cross(normal, axis_u)
    center = start - radius * axis_u
    return CartesianPath(PathKind.CIRCLE, start[None, :].copy(), _duration(duration),
                         center, axis_u, axis_w, float(radius))
