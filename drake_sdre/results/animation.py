"""Meshcat animations of logged trials, written as standalone HTML pages.

The animation replays the logged joint positions of chosen trials through a separate
plant + SceneGraph + MeshcatVisualizer (no simulation: the trials' numbers are never
touched), one trial after another on the animation's time axis. Every trial's
end-effector path is drawn as a line colored by trial number (viridis, as in the plots)
and the target is marked by a red sphere. The camera frames what the page shows: it
looks from CAMERA_DIRECTION at the centre of the bodies' and the paths' points, from the
distance at which the sphere around them fills the view (``framing_camera``).
``meshcat.StaticHtml()`` makes the page, which plays offline from a file URL.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder

from drake_sdre.experiments.trials import TrialHistory
from drake_sdre.model.dynamics import (
    ManipulatorModel,
    instance_scope,
    parse_model_file,
    robot_instance,
)
from drake_sdre.model.model_loading import ModelSource

__all__ = [
    "CAMERA_DIRECTION",
    "FIELD_OF_VIEW",
    "FRAME_RATE",
    "TrialAnimator",
    "framing_camera",
    "shared_meshcat",
]

FRAME_RATE = 32.0
CAMERA_DIRECTION = np.array([1.5, -1.5, 1.3])  # from the target towards the camera
FIELD_OF_VIEW = np.radians(75.0)  # Meshcat's default vertical field of view


def framing_camera(points: np.ndarray, direction=CAMERA_DIRECTION,
                   field_of_view: float = FIELD_OF_VIEW,
                   margin: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, target) from which the sphere around ``points`` fills the view.

    The target is the centre of the points' bounding box; the camera looks at it from
    ``direction``, at the distance where the sphere through the farthest point, enlarged
    by ``margin``, touches the edges of the vertical field of view.

    Args:
        points: 3 x P points (m) in the world.
        direction: the direction from the target to the camera.
        field_of_view: the camera's vertical field of view (rad).
        margin: > 1 leaves room around the sphere (which already bounds the points loosely).
    """
    points = np.asarray(points, dtype=float).reshape(3, -1)
    target = 0.5 * (points.min(axis=1) + points.max(axis=1))
    radius = max(float(np.max(np.linalg.norm(points - target[:, None], axis=0))), 0.05)
    distance = margin * radius / np.sin(field_of_view / 2)
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return target + distance * unit, target


_SHARED: list[Meshcat] = []


def shared_meshcat() -> Meshcat:
    """One Meshcat server per process (each instance holds a port and a thread)."""
    if not _SHARED:
        _SHARED.append(Meshcat())
    return _SHARED[0]


def _viridis(fraction: float) -> Rgba:
    from matplotlib import colormaps

    red, green, blue, _ = colormaps["viridis"](fraction)
    return Rgba(red, green, blue, 1.0)


class TrialAnimator:
    """Replays trials of one model in a Meshcat (built once; reusable for many pages)."""

    def __init__(self, model_file: str | Path | ModelSource, meshcat: Meshcat | None = None,
                 robot: str | None = None, end_effector: str | None = None):
        """
        Args:
            model_file: the model to draw (its geometry and kinematics; inertias play no part),
                or its ModelSource (loaded as the trials loaded it).
            meshcat: the Meshcat to draw in (the process's shared one if None).
            robot: the robot's model instance when the file holds other models too (they are
                drawn at their default poses).
            end_effector: the body whose path is drawn (None: the model's last body).
        """
        self.meshcat = meshcat or shared_meshcat()
        builder = DiagramBuilder()
        self.plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        parse_model_file(model_file, self.plant)
        self.plant.Finalize()
        params = MeshcatVisualizerParams()
        params.publish_period = 1.0 / FRAME_RATE
        self.visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, self.meshcat,
                                                         params)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.model = ManipulatorModel.from_file(model_file, robot=robot,
                                                end_effector=end_effector)
        self._scope = instance_scope(None if robot is None else robot_instance(self.plant, robot))
        self.camera: tuple[np.ndarray, np.ndarray] | None = None  # of the last page written

    def _body_origins(self, plant_context) -> np.ndarray:
        """3 x B: every body's origin in the world at the plant context's positions."""
        return np.array([self.plant.EvalBodyPoseInWorld(
            plant_context, self.plant.get_body(BodyIndex(index))).translation()
            for index in range(self.plant.num_bodies())]).T

    def draw_paths(self, history: TrialHistory) -> np.ndarray:
        """Draws every trial's end-effector path, colored by trial, and the target (the
        end effector at the last trial's final desired position).

        Returns:
            3 x P points that the page shows: the paths, the target and every body's
            origin along the paths (for ``framing_camera``).
        """
        count = len(history.data)
        shown = []
        plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        for index, data in enumerate(history.data):
            valid = np.flatnonzero(np.all(np.isfinite(data.position), axis=0))
            samples = valid[:: max(1, valid.size // 400)]
            points = np.array([self.model.end_effector_position(data.position[:, k])
                               for k in samples]).T
            color = _viridis(index / max(count - 1, 1))
            self.meshcat.SetLine(f"/drake_sdre/paths/trial_{index + 1:03d}", points, 2.0, color)
            shown.append(points)
            for k in samples[:: max(1, samples.size // 20)]:
                self.plant.SetPositions(plant_context, *self._scope, data.position[:, k])
                shown.append(self._body_origins(plant_context))
        target = self.model.end_effector_position(history.data[-1].desired_position[:, -1])
        # 2 cm for an arm a metre across or more, down to 5 mm for a small one (SO-100).
        extent = float(np.ptp(np.concatenate(shown, axis=1), axis=1).max())
        radius = 0.02 * float(np.clip(extent, 0.25, 1.0))
        self.meshcat.SetObject("/drake_sdre/target", Sphere(radius), Rgba(0.9, 0.1, 0.1, 1.0))
        self.meshcat.SetTransform("/drake_sdre/target", RigidTransform(target))
        shown.append(target[:, None])
        return np.concatenate(shown, axis=1)

    def record(self, history: TrialHistory, trials: Sequence[int]) -> None:
        """Records the chosen trials (1-based) one after another and publishes them."""
        self.visualizer.DeleteRecording()
        self.visualizer.StartRecording(False)
        plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        offset = 0.0
        for number in trials:
            data = history.data[number - 1]
            times = np.arange(0.0, data.times[-1] + 1e-9, 1.0 / FRAME_RATE)
            for time in times:
                q = np.array([np.interp(time, data.times, row) for row in data.position])
                if not np.all(np.isfinite(q)):
                    break
                self.context.SetTime(offset + time)
                self.plant.SetPositions(plant_context, *self._scope, q)
                self.diagram.ForcedPublish(self.context)
            offset += times[-1] + 1.0 / FRAME_RATE
        self.visualizer.StopRecording()
        self.visualizer.PublishRecording()

    def write_html(self, path: str | Path, history: TrialHistory,
                   trials: Sequence[int] | None = None) -> Path:
        """Writes a standalone page animating ``trials`` (default: the first and the last).

        Args:
            path: the HTML file to write.
            history: the trials.
            trials: 1-based trial numbers to animate.

        Returns:
            The path written.
        """
        if trials is None:
            trials = sorted({1, len(history.data)})
        self.meshcat.Delete("/drake_sdre")
        self.camera = framing_camera(self.draw_paths(history))
        self.meshcat.SetCameraPose(*self.camera)
        self.record(history, trials)
        path = Path(path)
        path.write_text(self.meshcat.StaticHtml())
        return path
