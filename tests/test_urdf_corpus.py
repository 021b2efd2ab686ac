"""A file Drake reads loads here: a corpus of valid but unusual URDFs, each loaded by
drake_sdre's loader (its own pass over the XML first, docs/method.md §10) and by Drake's
Parser on the file itself, both compared body by body and joint by joint: inertias, joint
frames, types and limits, damping, actuators and the visual geometry."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pydrake.geometry import Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder

from drake_sdre.model.model_loading import ModelSource, load_model

WORLD = '<link name="world"/>'
INERTIA = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'


def link(name: str, body: str = "", mass: float = 1.0) -> str:
    return (f'<link name="{name}"><inertial><mass value="{mass}"/>'
            f'<origin xyz="0 0 0.1"/>{INERTIA}</inertial>{body}</link>')


def joint(name: str, parent: str, child: str, kind: str = "revolute", more: str = "") -> str:
    limit = ('<limit lower="-2" upper="2" effort="10" velocity="3"/>'
             if kind in ("revolute", "prismatic") else "")
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="0 0 0.2" rpy="0.1 0 0"/>'
            f'<axis xyz="0 1 0"/>{limit}{more}</joint>')


def robot(*parts: str, name: str = "corpus", head: str = "") -> str:
    return f'{head}<robot name="{name}">' + "".join(parts) + "</robot>"


def visual(uri: str, extra: str = "") -> str:
    return (f'<visual><origin xyz="0.01 0 0" rpy="0 0.2 0"/><geometry>'
            f'<mesh filename="{uri}" {extra}/></geometry></visual>')


def write_meshes(folder: Path) -> None:
    """A box as OBJ and as STL in folder/meshes."""
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box((0.05, 0.05, 0.2))
    box.export(folder / "meshes" / "box.obj")
    box.export(folder / "meshes" / "box.stl")
    # a 1x1 PNG (a texture)
    (folder / "meshes" / "skin.png").write_bytes(bytes.fromhex(
        "89504e470d0a1a0a0000000d4948445200000001000000010806000000"
        "1f15c4890000000d49444154789c6360f8cfc0f01f0005000201a7d1d9"
        "460000000049454e44ae426082"))


def corpus(folder: Path) -> dict[str, str]:
    """name -> URDF text, each file to be written in ``folder`` (meshes beside it)."""
    mesh_file = "file://" + str(folder / "meshes" / "box.obj")  # Drake decodes no %20
    return {
        "relative_and_scaled_meshes": robot(
            WORLD, link("a", visual("meshes/box.obj", 'scale="0.5 0.5 2"')),
            link("b", visual("./meshes/../meshes/box.obj")),
            joint("fix", "world", "a", "fixed"), joint("j", "a", "b")),
        "package_and_file_uris": robot(
            WORLD, link("a", visual("package://corpus_meshes/meshes/box.obj")),
            link("b", visual(mesh_file)),
            joint("j1", "world", "a"), joint("j2", "a", "b")),
        "materials": robot(
            '<material name="blue"><color rgba="0 0 1 1"/></material>',
            WORLD,
            link("a", '<visual><geometry><box size="0.1 0.1 0.1"/></geometry>'
                      '<material name="blue"/></visual>'),
            link("b", '<visual><geometry><sphere radius="0.05"/></geometry>'
                      '<material name="blue">\n   <color rgba="0 0 1 1"/>\n</material>'
                      '</visual>'),
            link("c", '<visual><geometry><cylinder radius="0.02" length="0.1"/></geometry>'
                      '<material name="red"><color rgba="1 0 0 1"/></material></visual>'),
            joint("j1", "world", "a"), joint("j2", "a", "b"), joint("j3", "b", "c")),
        "joint_zoo": robot(
            joint("spin", "world", "a", "continuous", '<dynamics damping="0.3"/>'),
            joint("slide", "a", "b", "prismatic",
                  '<dynamics damping="1.5" friction="0.2"/>'
                  '<safety_controller soft_lower_limit="-1" soft_upper_limit="1" '
                  'k_position="10" k_velocity="1"/><calibration rising="0.1"/>'),
            joint("bend", "b", "c", "revolute", '<dynamics damping="0.02"/>'),
            WORLD, link("a"), link("b", mass=0.3), link("c", mass=1e-4)),
        "decorated": robot(
            "<!-- a comment -->", WORLD,
            '<gazebo reference="a"><material>Gazebo/Grey</material></gazebo>',
            link("a"), link("b"), joint("j1", "world", "a"),
            joint("j2", "a", "b", more="<!-- inside a joint -->"),
            '<transmission name="t1"><type>transmission_interface/SimpleTransmission</type>'
            '<joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface>'
            '</joint><actuator name="m1"><mechanicalReduction>1</mechanicalReduction>'
            '</actuator></transmission>',
            head='<?xml version="1.0" encoding="utf-8"?>\n'
                 '<!-- generated -->\n').replace(
                     '<robot name="corpus">',
                     '<robot name="corpus" xmlns:xacro="http://www.ros.org/wiki/xacro">'),
        "inertial_frames": robot(
            WORLD,
            '<link name="a"><inertial><origin xyz="0.01 -0.02 0.1" rpy="0.3 -0.2 0.5"/>'
            '<mass value="2.5"/><inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" '
            'iyz="0.0015" izz="0.025"/></inertial></link>',
            '<link name="massless_middle"/>',
            link("b", mass=1e-3),
            joint("j1", "world", "a"), joint("j2", "a", "massless_middle", "fixed"),
            joint("j3", "massless_middle", "b")),
        "drake_extensions": robot(
            WORLD, link("a"), link("b"),
            joint("j1", "world", "a"), joint("j2", "a", "b"),
            '<transmission><type>transmission_interface/SimpleTransmission</type>'
            '<joint name="j2"/><actuator name="m2"/></transmission>',
            '<transmission name="t1"><type>transmission_interface/SimpleTransmission</type>'
            '<joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface>'
            '</joint><actuator name="m1"><drake:rotor_inertia value="2e-4"/>'
            '<drake:gear_ratio value="50"/></actuator></transmission>').replace(
                '<robot name="corpus">',
                '<robot name="corpus" xmlns:drake="http://drake.mit.edu">'),
        "mimic": robot(
            WORLD, link("a"), link("b"), link("c"),
            joint("leader", "world", "a"), joint("other", "a", "b"),
            joint("follower", "b", "c", more='<mimic joint="leader" multiplier="-1" '
                                             'offset="0.1"/>')),
        "undeclared_drake_prefix": robot(
            WORLD, link("a"), joint("j1", "world", "a"),
            '<transmission name="t1"><type>transmission_interface/SimpleTransmission</type>'
            '<joint name="j1"/><actuator name="m1"><drake:rotor_inertia value="3e-4"/>'
            '</actuator></transmission>'),
        "textures_and_effort_zero": robot(
            WORLD,
            link("a", '<visual><geometry><box size="0.1 0.1 0.1"/></geometry>'
                      '<material name="skin"><texture filename="meshes/skin.png"/>'
                      '</material></visual>'),
            joint("j1", "world", "a", more="").replace('effort="10"', 'effort="0"'),
            '<transmission name="t1"><type>transmission_interface/SimpleTransmission</type>'
            '<joint name="j1"/><actuator name="m1"/></transmission>'),
        "unusual_names": robot(
            WORLD, link("arm.link-1 ü"), link("arm.link-2"),
            joint("fix", "world", "arm.link-1 ü", "fixed"),
            joint("joint.α", "arm.link-1 ü", "arm.link-2"), name="robot.β"),
    }


def body_facts(plant: MultibodyPlant) -> dict:
    """Every body's name and default spatial inertia."""
    facts = {}
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        inertia = body.default_spatial_inertia() if index > 0 else None
        facts[body.name()] = None if inertia is None else (
            inertia.get_mass(), inertia.get_com().tolist(),
            inertia.CalcRotationalInertia().CopyToFullMatrix3().tolist())
    return facts


def joint_facts(plant: MultibodyPlant) -> dict:
    """Every joint's type, bodies, frames' poses, limits and damping."""
    facts = {}
    for index in plant.GetJointIndices():
        item = plant.get_joint(index)
        facts[item.name()] = (
            item.type_name(), item.parent_body().name(), item.child_body().name(),
            item.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4().tolist(),
            item.frame_on_child().GetFixedPoseInBodyFrame().GetAsMatrix4().tolist(),
            item.position_lower_limits().tolist(), item.position_upper_limits().tolist(),
            item.velocity_lower_limits().tolist(), item.velocity_upper_limits().tolist(),
            item.acceleration_upper_limits().tolist(), item.default_damping_vector().tolist())
    return facts


def actuator_facts(plant: MultibodyPlant) -> dict:
    return {plant.get_joint_actuator(index).name(): (
        plant.get_joint_actuator(index).joint().name(),
        plant.get_joint_actuator(index).effort_limit(),
        plant.get_joint_actuator(index).default_rotor_inertia(),
        plant.get_joint_actuator(index).default_gear_ratio())
        for index in plant.GetJointActuatorIndices()}


def visual_facts(plant: MultibodyPlant, scene_graph) -> dict:
    """Per body: each illustration geometry's shape type and pose in the body, sorted."""
    inspector = scene_graph.model_inspector()
    facts = {}
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        frame = plant.GetBodyFrameIdIfExists(body.index())
        if frame is None:
            continue
        shapes = [(inspector.GetShape(geometry).__class__.__name__,
                   np.round(inspector.GetPoseInFrame(geometry).GetAsMatrix4(), 12).tolist())
                  for geometry in inspector.GetGeometries(frame, Role.kIllustration)]
        facts[body.name()] = sorted(shapes)
    return facts


def both_ways(file: Path, packages: dict, geometry: bool):
    """(ours, Drake's): (plant, scene graph or None) for the file, finalized."""
    loaded = []
    for ours in (True, False):
        if geometry:
            plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), time_step=0.0)
        else:
            plant, scene_graph = MultibodyPlant(time_step=0.0), None
        if ours:
            load_model(ModelSource(file, packages=packages), plant)
        else:
            parser = Parser(plant)
            for name, folder in packages.items():
                parser.package_map().Add(name, str(folder))
            parser.AddModels(str(file))
        plant.Finalize()
        loaded.append((plant, scene_graph))
    return loaded


NAMES = list(corpus(Path("/unused")))


@pytest.mark.parametrize("geometry", [False, True], ids=["no_scene_graph", "scene_graph"])
@pytest.mark.parametrize("name", NAMES)
def test_the_loader_reads_every_corpus_file_as_drakes_parser_does(tmp_path, name, geometry):
    folder = tmp_path / "a folder with spaces"
    write_meshes(folder)
    file = folder / f"{name}.urdf"
    file.write_text(textwrap.dedent(corpus(folder)[name]), encoding="utf-8")
    packages = {"corpus_meshes": folder}
    (ours, our_graph), (drakes, drake_graph) = both_ways(file, packages, geometry)
    assert body_facts(ours) == body_facts(drakes)
    assert joint_facts(ours) == joint_facts(drakes)
    assert actuator_facts(ours) == actuator_facts(drakes)
    context, theirs = ours.CreateDefaultContext(), drakes.CreateDefaultContext()
    q = np.random.default_rng(3).uniform(-1, 1, ours.num_positions())
    ours.SetPositions(context, q)
    drakes.SetPositions(theirs, q)
    np.testing.assert_allclose(ours.CalcMassMatrix(context), drakes.CalcMassMatrix(theirs),
                               rtol=1e-14, atol=1e-15)
    if geometry:
        assert visual_facts(ours, our_graph) == visual_facts(drakes, drake_graph)


def test_an_stl_visual_is_drawn_from_its_obj_with_the_same_shape_and_pose(tmp_path):
    """The one change the loader makes to a visual: an STL (Meshcat draws OBJ) becomes an
    OBJ of the same vertices, at the same pose and scale."""
    write_meshes(tmp_path)
    file = tmp_path / "stl.urdf"
    file.write_text(robot(WORLD, link("a", visual("meshes/box.stl", 'scale="2 2 2"')),
                          joint("j", "world", "a")))
    (ours, our_graph), (drakes, drake_graph) = both_ways(file, {}, True)
    inspector = our_graph.model_inspector()
    frame = ours.GetBodyFrameIdIfExists(ours.GetBodyByName("a").index())
    (geometry,) = inspector.GetGeometries(frame, Role.kIllustration)
    shape = inspector.GetShape(geometry)
    assert shape.extension() == ".obj" and shape.scale3().tolist() == [2.0, 2.0, 2.0]
    converted = trimesh.load(shape.source().path(), force="mesh")
    original = trimesh.load(tmp_path / "meshes" / "box.stl", force="mesh")
    np.testing.assert_allclose(np.sort(converted.vertices, axis=0),
                               np.sort(original.vertices, axis=0), atol=1e-12)
    assert visual_facts(ours, our_graph)["a"][0][1] == visual_facts(drakes, drake_graph)["a"][0][1]
