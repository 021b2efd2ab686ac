"""Meshcat animations of logged trials, written as standalone HTML pages.

The animation replays the logged joint positions of chosen trials through a separate
plant + SceneGraph + MeshcatVisualizer (no simulation: the trials' numbers are never
touched), one trial after another on the animation's time axis. Every trial's
end-effector path is drawn as a line colored by trial number (viridis, as in the plots)
and the target is marked by a red sphere. ``meshcat.StaticHtml()`` makes the page, which
plays offline from a file URL.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_sdre.dynamics import ManipulatorModel, parse_model_file
from drake_sdre.trials import TrialHistory

__all__ = [
    "CAMERA_POSITION",
    "CAMERA_TARGET",
    "FRAME_RATE",
    "TrialAnimator",
    "shared_meshcat",
]

FRAME_RATE = 32.0
CAMERA_POSITION = np.array([1.5, -1.5, 1.3])
CAMERA_TARGET = np.array([0.0, 0.0, 0.5])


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

    def __init__(self, model_file: str | Path, meshcat: Meshcat | None = None):
        """Args:
        model_file: the model to draw (its geometry and kinematics; inertias play no part).
        meshcat: the Meshcat to draw in (the process's shared one if None).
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
        self.model = ManipulatorModel.from_file(model_file)

    def draw_paths(self, history: TrialHistory) -> None:
        """Draws every trial's end-effector path, colored by trial, and the target (the
        end effector at the last trial's final desired position)."""
        count = len(history.data)
        for index, data in enumerate(history.data):
            valid = np.flatnonzero(np.all(np.isfinite(data.position), axis=0))
            points = np.array([self.model.end_effector_position(data.position[:, k])
                               for k in valid[:: max(1, valid.size // 400)]]).T
            color = _viridis(index / max(count - 1, 1))
            self.meshcat.SetLine(f"/drake_sdre/paths/trial_{index + 1:03d}", points, 2.0, color)
        target = self.model.end_effector_position(history.data[-1].desired_position[:, -1])
        self.meshcat.SetObject("/drake_sdre/target", Sphere(0.02), Rgba(0.9, 0.1, 0.1, 1.0))
        self.meshcat.SetTransform("/drake_sdre/target", RigidTransform(target))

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
                self.plant.SetPositions(plant_context, q)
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
        self.meshcat.SetCameraPose(CAMERA_POSITION, CAMERA_TARGET)
        self.draw_paths(history)
        self.record(history, trials)
        path = Path(path)
        path.write_text(self.meshcat.StaticHtml())
        return path
