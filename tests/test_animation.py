"""The animation page's framing camera, against the geometry of a cone of view."""

from __future__ import annotations

import numpy as np

from drake_sdre.results.animation import CAMERA_DIRECTION, FIELD_OF_VIEW, framing_camera


def test_every_point_lies_in_the_view_and_the_farthest_touches_its_edge(rng):
    points = rng.normal(size=(3, 200)) * [[0.4], [0.2], [0.3]] + [[0.3], [-0.1], [0.6]]
    camera, target = framing_camera(points)
    axis = (target - camera) / np.linalg.norm(target - camera)
    assert np.allclose(-axis, CAMERA_DIRECTION / np.linalg.norm(CAMERA_DIRECTION))
    assert np.allclose(target, 0.5 * (points.min(axis=1) + points.max(axis=1)))
    rays = points - camera[:, None]
    angles = np.arccos(axis @ rays / np.linalg.norm(rays, axis=0))
    assert np.all(angles <= FIELD_OF_VIEW / 2)
    # the bounding sphere touches the edge: its angular radius is half the field of view
    radius = np.max(np.linalg.norm(points - target[:, None], axis=0))
    assert np.isclose(np.arcsin(radius / np.linalg.norm(target - camera)), FIELD_OF_VIEW / 2)


def test_a_wider_margin_moves_the_camera_back_along_the_same_line(rng):
    points = rng.uniform(-1, 1, size=(3, 50))
    near, target = framing_camera(points)
    far, same_target = framing_camera(points, margin=1.5)
    assert np.array_equal(target, same_target)
    assert np.isclose(np.linalg.norm(far - target), 1.5 * np.linalg.norm(near - target))
