"""The arms of the example-robot-data package (a test dependency), as a user loads them."""

from __future__ import annotations

import os
import sysconfig
from pathlib import Path

import pytest

from drake_sdre.model.model_loading import ModelSource


def example_robot_data() -> Path:
    """The share folder of the example-robot-data package (a test dependency): its arms'
    descriptions under robots/, their meshes named package://example-robot-data/...
    Missing, the test fails under CI and skips elsewhere."""
    folder = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data"
    if not folder.is_dir():
        if os.environ.get("CI"):
            pytest.fail("example-robot-data is not installed (the test extra installs it)")
        pytest.skip("example-robot-data is not installed")
    return folder


# The arms of example-robot-data that are fully actuated once their root is welded and
# their gripper locked: description file and the gripper's locked joints.
EXAMPLE_ARMS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", {}),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", {}),
    "panda": ("panda_description/urdf/panda.urdf", {"panda_finger_joint1": 0.0}),
    "kinova": ("kinova_description/robots/kinova.urdf", {}),
    "z1": ("z1_description/urdf/z1.urdf", {"jointGripper": 0.0}),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", {}),
    "so100": ("so_arm_description/urdf/so100.urdf", {"gripper": 0.0}),
    "so101": ("so_arm_description/urdf/so101.urdf", {"gripper": 0.0}),
}


def example_arm_source(name: str, **options) -> ModelSource:
    """The ModelSource of an example-robot-data arm, its package mapped, gripper locked."""
    share = example_robot_data()
    file, locked = EXAMPLE_ARMS[name]
    settings = {"packages": {"example-robot-data": share}, "actuate": "all",
                "locked_joints": locked, **options}
    return ModelSource(share / "robots" / file, **settings)


def arm_settings(name: str, **more) -> dict:
    """The settings a user gives robot_regulation for an example-robot-data arm: its file,
    its package and its gripper's locked joints, nothing else."""
    source = example_arm_source(name)
    settings = {"model.file": str(source.file),
                "model.packages": {key: str(value) for key, value in source.packages.items()}}
    if EXAMPLE_ARMS[name][1]:
        settings["model.locked_joints"] = dict(EXAMPLE_ARMS[name][1])
    return {**settings, **more}
