"""Shared fixtures: the shipped models, loaded with the real Drake."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre.model.dynamics import ManipulatorModel, literal_spherical_arm_inertias
from drake_sdre.model.model_files import model_path

ARM_URDF = model_path("spherical_3dof.urdf")
PENDULUM_URDF = model_path("vp_pendulum.urdf")


@pytest.fixture(scope="session")
def arm() -> ManipulatorModel:
    """The 3-DoF arm with the URDF's (physically valid) inertias."""
    return ManipulatorModel.from_file(ARM_URDF)


@pytest.fixture(scope="session")
def literal_arm() -> ManipulatorModel:
    """The 3-DoF arm with the source's literal inertia table applied in the Context."""
    return ManipulatorModel.from_file(ARM_URDF, inertia_overrides=literal_spherical_arm_inertias())


@pytest.fixture(scope="session")
def pendulum() -> ManipulatorModel:
    """The 1-DoF variable-pitch rotor pendulum."""
    return ManipulatorModel.from_file(PENDULUM_URDF)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test draws the same numbers on every run."""
    return np.random.default_rng(20261213)

