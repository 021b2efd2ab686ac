"""The compiled path's M(q) and C(q, v) (drake_sdre.model.kinematic_tree, .tree_kernels) against
the MultibodyPlant they are read from, and against identities of their own."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import ARM_URDF
from example_arms import EXAMPLE_ARMS, example_arm_source

from drake_sdre.control.kernels import KernelPath, path_override
from drake_sdre.control.sddre_evaluation import evaluate
from drake_sdre.control.sddre_parameters import SDDREParameters
from drake_sdre.model import tree_kernels
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.kinematic_tree import FIXED, UnsupportedTreeError, kinematic_tree
from drake_sdre.model.model_files import model_path

RTOL = 1e-12

# A prismatic joint, a revolute one with a rotor (reflected inertia J_r n^2 on M's
# diagonal), tilted axes and frames, and a link welded to the tip.
SLIDER_ARM = """<?xml version="1.0"?>
<robot name="slider_arm" xmlns:drake="http://drake.mit.edu">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0.01 0.02 -0.03" rpy="0.1 0.2 0.3"/><mass value="1.7"/>
      <inertia ixx="0.03" iyy="0.04" izz="0.05" ixy="0.001" ixz="-0.002" iyz="0.003"/>
    </inertial>
  </link>
  <link name="arm">
    <inertial><origin xyz="0.2 -0.01 0.05" rpy="-0.3 0.1 0.0"/><mass value="0.9"/>
      <inertia ixx="0.002" iyy="0.02" izz="0.021" ixy="0.0" ixz="0.0004" iyz="0.0"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial><origin xyz="0.0 0.0 0.04"/><mass value="0.3"/>
      <inertia ixx="0.0004" iyy="0.0004" izz="0.0002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="weld" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0.1 0.0 0.3" rpy="0.0 0.4 0.0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <joint name="turn" type="revolute">
    <parent link="carriage"/><child link="arm"/>
    <origin xyz="0.0 0.05 0.1" rpy="0.5 -0.2 0.1"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <joint name="tip" type="fixed">
    <parent link="arm"/><child link="tool"/><origin xyz="0.4 0 0" rpy="0 0 0.7"/>
  </joint>
  <transmission type="SimpleTransmission" name="slide_drive">
    <actuator name="slide_motor"/><joint name="slide"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <transmission type="SimpleTransmission" name="turn_drive">
    <actuator name="turn_motor"><drake:rotor_inertia value="2e-4"/>
      <drake:gear_ratio value="30"/></actuator>
    <joint name="turn"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
</robot>
"""

SCREW = """<?xml version="1.0"?>
<robot name="screw" xmlns:drake="http://drake.mit.edu">
  <link name="nut"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <drake:joint name="thread" type="screw"><parent link="world"/><child link="nut"/>
    <axis xyz="0 0 1"/><drake:screw_thread_pitch value="0.04"/></drake:joint>
  <transmission type="SimpleTransmission" name="drive"><actuator name="motor"/>
    <joint name="thread"/><mechanicalReduction>1</mechanicalReduction></transmission>
</robot>
"""


def _model_file(tmp_path, text: str, name: str):
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def slider_arm(tmp_path_factory) -> ManipulatorModel:
    return ManipulatorModel.from_file(_model_file(tmp_path_factory.mktemp("slider"),
                                                  SLIDER_ARM, "slider_arm"))


def _shipped(name: str) -> ManipulatorModel:
    from drake_sdre.model.dynamics import literal_spherical_arm_inertias

    if name == "literal_arm":
        return ManipulatorModel.from_file(ARM_URDF,
                                          inertia_overrides=literal_spherical_arm_inertias())
    if name == "arm_on_table":  # the robot within a world: a welded table, a free box
        return ManipulatorModel.from_file(model_path("arm_on_table.dmd.yaml"),
                                          robot="spherical_3dof")
    return ManipulatorModel.from_file(model_path(name))


def _states(rng, model: ManipulatorModel, count: int = 10):
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, model.num_coordinates),
               rng.uniform(-3.0, 3.0, model.num_coordinates))


def _relative(value: np.ndarray, reference: np.ndarray, scale: float | None = None) -> float:
    scale = np.linalg.norm(reference) if scale is None else scale
    return float(np.linalg.norm(value - reference) / scale)


def _assert_equals_the_plant(model: ManipulatorModel, rng) -> None:
    """M to 1e-12 of ||M||; C and c = C v to 1e-12 of ||M|| ||v|| and ||M|| ||v||^2 (their
    scales, which hold where they vanish: the pendulum's C is 0)."""
    tree = kinematic_tree(model.plant, model.context, model._velocity_indices)
    for q, v in _states(rng, model):
        mass, coriolis = tree_kernels.mass_and_coriolis(q, v, tree)
        reference = model.mass_matrix(q)
        scale = np.linalg.norm(reference) * np.linalg.norm(v)
        assert _relative(mass, reference) < RTOL
        assert _relative(coriolis, model.coriolis_matrix(q, v), scale) < RTOL
        assert _relative(coriolis @ v, model.bias(q, v), scale * np.linalg.norm(v)) < RTOL


@pytest.mark.parametrize("name", ["spherical_3dof.urdf", "literal_arm", "arm_7dof.urdf",
                                  "vp_pendulum.urdf", "arm_on_table"])
def test_m_and_c_equal_the_plants_on_the_shipped_models(name, rng):
    _assert_equals_the_plant(_shipped(name), rng)


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_m_and_c_equal_the_plants_on_real_arm_descriptions(name, rng):
    """The example-robot-data arms as they ship: fixed joints, grippers locked."""
    _assert_equals_the_plant(ManipulatorModel.from_file(example_arm_source(name)), rng)


def test_a_prismatic_joint_a_rotor_and_welded_links_are_modelled(slider_arm, rng):
    tree = kinematic_tree(slider_arm.plant, slider_arm.context,
                          slider_arm._velocity_indices)
    assert tree.reflected_inertia == pytest.approx([0.0, 2e-4 * 30**2])
    assert FIXED in tree.joints[:, 1]  # the tool, welded to the arm
    _assert_equals_the_plant(slider_arm, rng)


def test_m_is_symmetric_positive_definite_and_m_dot_minus_2c_is_skew(slider_arm, rng):
    """Ṁ (central differences of the kernel's own M along q' = v) - 2C is skew."""
    tree = slider_arm.compiled_tree()
    step = 1e-6
    for q, v in _states(rng, slider_arm, 5):
        mass, coriolis = tree_kernels.mass_and_coriolis(q, v, tree)
        np.testing.assert_array_equal(mass, mass.T)
        assert np.linalg.eigvalsh(mass).min() > 0
        forward = tree_kernels.mass_and_coriolis(q + step * v, v, tree)[0]
        backward = tree_kernels.mass_and_coriolis(q - step * v, v, tree)[0]
        skew = (forward - backward) / (2 * step) - 2 * coriolis
        assert np.linalg.norm(skew + skew.T) < 1e-7 * np.linalg.norm(coriolis)


def test_an_unmodelled_joint_leaves_the_plants_m_and_c_serving(tmp_path, rng):
    model = ManipulatorModel.from_file(_model_file(tmp_path, SCREW, "screw"))
    with pytest.raises(UnsupportedTreeError, match=r"thread.*screw"):
        kinematic_tree(model.plant, model.context, model._velocity_indices)
    assert model.compiled_tree() is None
    parameters = SDDREParameters(Q=np.diag([10.0, 1.0]), F=np.diag([50.0, 5.0]),
                                 R0=np.eye(1), r0=1.1)
    state = np.array([0.3, -0.2])
    with path_override(KernelPath.NUMBA):
        compiled = evaluate(model, state, 0.5, parameters.r0, parameters)
    with path_override(KernelPath.NUMPY):
        reference = evaluate(model, state, 0.5, parameters.r0, parameters)
    assert _relative(compiled.riccati_gain, reference.riccati_gain) < RTOL


def test_a_tree_that_disagrees_with_its_plant_is_refused(slider_arm):
    tree = slider_arm.compiled_tree()
    assert slider_arm.tree_agrees_with_plant(tree)
    heavier = dataclasses.replace(tree, inertias=tree.inertias * (1 + 1e-8))
    assert not slider_arm.tree_agrees_with_plant(heavier)


def test_a_model_whose_tree_disagrees_serves_the_plants_m_and_c_and_says_why(
        tmp_path, monkeypatch, caplog):
    """compiled_tree reaches the check: a tree read 1e-8 heavier than the plant (as a
    misread inertia would be) is refused, logged, and the compiled path's gains are the
    NumPy path's (the plant's M and C serve it)."""
    import logging

    from drake_sdre.model import dynamics

    def heavier(*arguments):
        tree = kinematic_tree(*arguments)
        return dataclasses.replace(tree, inertias=tree.inertias * (1 + 1e-8))

    monkeypatch.setattr(dynamics, "kinematic_tree", heavier)
    model = ManipulatorModel.from_file(_model_file(tmp_path, SLIDER_ARM, "slider_arm"))
    with caplog.at_level(logging.INFO, logger="drake_sdre"):
        assert model.compiled_tree() is None
    assert [record.getMessage() for record in caplog.records] == [
        f"model file {tmp_path / 'slider_arm.urdf'}: the tree kernels' M is 1.0e-08 off the "
        "plant's; the plant's M and C serve the compiled path"]
    parameters = SDDREParameters(Q=np.diag([10.0, 1.0, 10.0, 1.0]),
                                 F=np.diag([50.0, 5.0, 50.0, 5.0]), R0=np.eye(2), r0=1.1)
    state = np.array([0.3, 0.05, -0.2, 0.1])
    with path_override(KernelPath.NUMBA):
        compiled = evaluate(model, state, 0.5, parameters.r0, parameters)
    with path_override(KernelPath.NUMPY):
        reference = evaluate(model, state, 0.5, parameters.r0, parameters)
    np.testing.assert_array_equal(compiled.mass_matrix, reference.mass_matrix)
    assert _relative(compiled.riccati_gain, reference.riccati_gain) < RTOL
