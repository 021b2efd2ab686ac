"""Loading real arm descriptions as they ship (example-robot-data): lenient parsing with
one summary of what Drake ignored, packages, welds, actuators, locked joints, geometry."""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
from example_arms import EXAMPLE_ARMS, example_arm_source, example_robot_data
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from drake_sdre.model import model_loading
from drake_sdre.model.dynamics import ManipulatorModel, ModelError, parse_model_file
from drake_sdre.model.model_loading import Actuation, ModelSource, load_model


def _loaded(source: ModelSource, geometry: bool = False) -> tuple[MultibodyPlant, object]:
    if geometry:
        plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), time_step=0.0)
    else:
        plant = MultibodyPlant(time_step=0.0)
    report = load_model(source, plant)
    plant.Finalize()
    return plant, report


@pytest.fixture(scope="module")
def meshcat():
    from pydrake.geometry import Meshcat

    return Meshcat()


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_every_example_arm_loads_fully_actuated_with_its_geometry(name, meshcat, caplog):
    """With its package mapped and its gripper locked, every arm loads into a plant with a
    SceneGraph (visuals kept, collisions left out) and is fully actuated and fixed; Drake's
    Meshcat draws every visual (an STL one, which it does not draw, is converted)."""
    from pydrake.geometry import Mesh, MeshcatVisualizer, Role

    source = example_arm_source(name)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    report = load_model(source, plant)
    plant.Finalize()
    assert plant.num_positions() == plant.num_velocities() == plant.num_actuators()
    assert not plant.GetFloatingBaseBodies()
    assert report.collisions_left_out > 0
    inspector = scene_graph.model_inspector()
    assert inspector.NumGeometriesWithRole(Role.kIllustration) > 0
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 0
    meshes = [inspector.GetShape(geometry) for geometry in inspector.GetAllGeometryIds()
              if isinstance(inspector.GetShape(geometry), Mesh)]
    drawn = {".obj", ".gltf", ".dae"}  # Drake 1.51's Meshcat draws these alone
    assert meshes and all(mesh.extension() in drawn for mesh in meshes)
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    with caplog.at_level(logging.WARNING, logger="drake"):
        diagram.ForcedPublish(diagram.CreateDefaultContext())
    assert not [r for r in caplog.records if "will not be visualized" in r.getMessage()]
    meshcat.Delete()
    model = ManipulatorModel.from_file(source)
    assert model.num_coordinates == plant.num_velocities()
    assert np.all(np.isfinite(model.effort_limits())) and np.all(model.effort_limits() > 0)


def test_what_drake_ignores_is_one_warning_per_file(monkeypatch, caplog):
    monkeypatch.setattr(model_loading, "_REPORTED", set())
    with caplog.at_level(logging.WARNING):
        for _ in range(2):
            ManipulatorModel.from_file(example_arm_source("panda"))
    ignored = [r.getMessage() for r in caplog.records if "Drake ignored" in r.getMessage()]
    assert len(ignored) == 1
    assert "'safety_controller'" in ignored[0] and "(x7)" in ignored[0]
    assert not [r for r in caplog.records if r.name == "drake"]  # collected, not repeated
    report = ManipulatorModel.from_file(example_arm_source("panda")).load_report
    assert sum(report.ignored.values()) == 7


@pytest.mark.parametrize(("name", "tag"), [
    ("panda", "safety_controller"), ("kinova", "mechanicalReduction"),
    ("xarm7", "friction"), ("z1", "friction")])
def test_strict_parsing_stays_an_option(name, tag):
    with pytest.raises(ModelError, match=f"does not parse.*{tag}"):
        ManipulatorModel.from_file(example_arm_source(name, strict=True))


def test_a_non_physical_inertia_is_refused_without_strict_parsing(tmp_path):
    inertia = 'ixx="0.000625" iyy="0.0417" izz="0.000625" ixy="0" ixz="0" iyz="0"'
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(f'<robot name="r"><link name="upper"><inertial><mass value="2"/><inertia '
                    f'{inertia}/></inertial></link><joint name="j" type="revolute"><parent '
                    'link="world"/><child link="upper"/><axis xyz="0 1 0"/><limit effort="1" '
                    'lower="-1" upper="1" velocity="1"/></joint></robot>')
    with pytest.raises(ModelError, match=r"link 'upper' has a non-physical inertia.*triangle"):
        ManipulatorModel.from_file(urdf)
    sdf = tmp_path / "bad.sdf"
    sdf.write_text('<sdf version="1.7"><model name="m"><link name="upper"><inertial><mass>2'
                   '</mass><inertia><ixx>0.000625</ixx><iyy>0.0417</iyy><izz>0.000625</izz>'
                   '</inertia></inertial></link></model></sdf>')
    with pytest.raises(ModelError, match="link 'upper' has a non-physical inertia"):
        parse_model_file(sdf, MultibodyPlant(time_step=0.0))


def test_an_unmapped_package_is_one_line_naming_it_and_the_setting():
    share = example_robot_data()
    source = ModelSource(share / "robots/ur_description/urdf/ur5_robot.urdf")
    with pytest.raises(ModelError) as raised:
        _loaded(source, geometry=True)
    message = str(raised.value)
    assert "\n" not in message
    assert "names package 'example-robot-data'" in message and "model.packages" in message
    with pytest.raises(ModelError, match="is not a folder"):
        ModelSource(source.file, packages={"example-robot-data": share / "absent"})


def test_ros_package_path_is_honoured(tmp_path, monkeypatch):
    share = example_robot_data()
    package = tmp_path / "ros" / "example-robot-data"
    package.mkdir(parents=True)
    (package / "package.xml").write_text(
        '<?xml version="1.0"?><package format="2"><name>example-robot-data</name>'
        '<version>1.0.0</version><description>d</description><maintainer email="a@b.c">m'
        '</maintainer><license>BSD</license></package>')
    (package / "robots").symlink_to(share / "robots")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    plant, _ = _loaded(ModelSource(share / "robots/ur_description/urdf/ur5_robot.urdf"),
                       geometry=True)
    assert plant.num_velocities() == 6


def test_the_only_floating_root_is_welded_and_a_named_weld_is_checked():
    _, report = _loaded(example_arm_source("panda"))
    assert (report.welded, report.auto_welded) == ("panda_link0", True)
    assert "welded link 'panda_link0' to the world" in report.actions()[0]
    _, report = _loaded(example_arm_source("panda", weld="panda_link0"))
    assert (report.welded, report.auto_welded) == ("panda_link0", False)
    with pytest.raises(ModelError, match=r"link 'panda_link3' .* moved by a joint"):
        _loaded(example_arm_source("panda", weld="panda_link3"))
    with pytest.raises(ModelError, match="no link 'gripper'"):
        _loaded(example_arm_source("panda", weld="gripper"))


def test_actuate_all_takes_the_effort_limits_of_the_description():
    plant, report = _loaded(example_arm_source("panda"))
    assert report.added_actuators == [f"panda_joint{i}" for i in range(1, 8)]
    limits = [plant.get_joint_actuator(index).effort_limit()
              for index in plant.GetJointActuatorIndices()]
    assert limits == [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]  # panda.urdf's <limit effort>
    share = example_robot_data()
    transmissions = ModelSource(share / "robots/panda_description/urdf/panda.urdf",
                                packages={"example-robot-data": share},
                                actuate=Actuation.TRANSMISSIONS,
                                locked_joints={"panda_finger_joint1": 0.0})
    with pytest.raises(ModelError, match=r"joint\(s\) \['panda_joint1', .*'panda_joint7'\] "
                                         r"have no actuator.*model\.actuate: all"):
        ManipulatorModel.from_file(transmissions)


def test_a_locked_joint_takes_its_mimic_follower_along():
    plant, report = _loaded(example_arm_source("panda", locked_joints={
        "panda_finger_joint1": 0.03}))
    assert report.locked == {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03}
    context = plant.CreateDefaultContext()
    left = plant.GetBodyByName("panda_leftfinger").EvalPoseInWorld(context)
    right = plant.GetBodyByName("panda_rightfinger").EvalPoseInWorld(context)
    assert np.linalg.norm(left.translation() - right.translation()) == pytest.approx(0.06)


@pytest.mark.parametrize(("locked", "message"), [
    ({"finger": 0.0}, "no joint 'finger'"),
    ({"panda_finger_joint1": 0.5}, r"panda_finger_joint1 = 0.5 is outside its limits"),
    ({"panda_finger_joint1": float("nan")}, "must be a finite number"),
])
def test_bad_locked_joints(locked, message):
    with pytest.raises(ModelError, match=message):
        _loaded(example_arm_source("panda", locked_joints=locked))


def test_an_underactuated_model_names_its_unactuated_joint():
    with pytest.raises(ModelError) as raised:
        ManipulatorModel.from_file("package://drake/examples/acrobot/Acrobot.urdf")
    assert "\n" not in str(raised.value)
    assert "joint(s) ['shoulder'] have no actuator" in str(raised.value)


def test_contact_keeps_collision_geometry_converted_to_what_drake_reads():
    _, report = _loaded(example_arm_source("ur5", contact=True))  # no SceneGraph: no geometry
    assert (report.collisions_left_out, report.converted_meshes) == (0, 0)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    report = load_model(example_arm_source("ur5", contact=True), plant)
    plant.Finalize()
    from pydrake.geometry import Role

    assert report.collisions_left_out == 0 and report.converted_meshes == 7  # its STL ones
    assert scene_graph.model_inspector().NumGeometriesWithRole(Role.kProximity) == 8
    with pytest.raises(ModelError, match=r"base\.dae cannot be converted to OBJ"):
        _loaded(example_arm_source("kinova", contact=True), geometry=True)


def test_relative_mesh_paths_resolve_from_the_file_folder(tmp_path):
    share = example_robot_data()
    copy = tmp_path / "so_arm"
    shutil.copytree(share / "robots/so_arm_description", copy)
    urdf = copy / "urdf/so100.urdf"
    urdf.write_text(urdf.read_text().replace(
        "package://example-robot-data/robots/so_arm_description/", "../"))
    plant, report = _loaded(ModelSource(copy / "urdf/so100.urdf",
                                        locked_joints={"gripper": 0.0}), geometry=True)
    assert report.welded == "base" and plant.num_velocities() == 5


def test_options_beside_a_model_source_are_refused():
    with pytest.raises(ModelError, match="in the ModelSource, not beside it"):
        ManipulatorModel.from_file(example_arm_source("ur5"), weld="base_link")
    with pytest.raises(ModelError, match="actuate must be one of"):
        ModelSource("spherical_3dof.urdf", actuate="some")


def _plant_facts(plant: MultibodyPlant, rng) -> dict:
    context = plant.CreateDefaultContext()
    q = rng.uniform(-1.0, 1.0, plant.num_positions())
    plant.SetPositions(context, q)
    joints = [plant.get_joint(index) for index in plant.GetJointIndices()
              if plant.get_joint(index).num_velocities() > 0]
    actuators = [plant.get_joint_actuator(index) for index in plant.GetJointActuatorIndices()]
    return {
        "mass": plant.CalcMassMatrix(context),
        "gravity": plant.CalcGravityGeneralizedForces(context),
        "damping": [joint.default_damping() for joint in joints],
        "limits": [(joint.position_lower_limits().tolist(), joint.position_upper_limits()
                    .tolist(), joint.velocity_upper_limits().tolist()) for joint in joints],
        "actuators": [(actuator.name(), actuator.effort_limit(),
                       actuator.default_rotor_inertia(), actuator.default_gear_ratio())
                      for actuator in actuators],
    }


@pytest.mark.parametrize("name", ["spherical_3dof.urdf", "arm_7dof.urdf", "vp_pendulum.urdf",
                                  "vp_pendulum_inverted.urdf", "spherical_3dof.sdf"])
def test_the_loader_reads_a_shipped_model_as_drakes_parser_does(name):
    """The URDF read as XML and handed to Drake as text keeps everything Drake reads from
    the file itself, Drake's own tags (drake:rotor_inertia, drake:gear_ratio) included."""
    from pydrake.multibody.parsing import Parser

    from drake_sdre.model.model_files import model_path

    direct = MultibodyPlant(time_step=0.0)
    Parser(direct).AddModels(str(model_path(name)))
    direct.Finalize()
    loaded, _ = _loaded(ModelSource(name))
    ours, theirs = (_plant_facts(plant, np.random.default_rng(7)) for plant in (loaded, direct))
    for key in ("mass", "gravity"):
        np.testing.assert_array_equal(ours[key], theirs[key])
    for key in ("damping", "limits", "actuators"):
        assert ours[key] == theirs[key]
    if name == "arm_7dof.urdf":
        assert theirs["actuators"][0][2:] == (4e-05, 100.0)  # the reflected inertia is there


# --- what the loader decides on small descriptions (issue 35's audit survivors) ---------

_LINK = ('<link name="{name}"{extra}><inertial><mass value="1"/><inertia ixx="{ixx}" iyy="0.1" '
         'izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _link(name: str, extra: str = "", ixx: float = 0.1) -> str:
    return _LINK.format(name=name, extra=extra, ixx=ixx)


def _joint(name: str, parent: str, child: str, more: str = "", effort: float = 10) -> str:
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child '
            f'link="{child}"/><axis xyz="0 0 1"/><limit effort="{effort}" lower="-3" '
            f'upper="3" velocity="5"/>{more}</joint>')


def _urdf(folder: Path, *parts: str, name: str = "arm.urdf") -> Path:
    path = folder / name
    path.write_text('<robot name="arm"><link name="world"/>' + "".join(parts) + "</robot>")
    return path


def _mimic_arm(folder: Path) -> Path:
    return _urdf(folder, _link("a"), _link("b"), _link("c"),
                 _joint("leader", "world", "a"), _joint("other", "a", "b"),
                 _joint("follower", "b", "c",
                        '<mimic joint="leader" multiplier="2" offset="0.1"/>'))


def test_a_locked_leader_places_its_follower_at_multiplier_times_it_plus_offset(tmp_path):
    _, report = _loaded(ModelSource(_mimic_arm(tmp_path), actuate="all",
                                    locked_joints={"leader": 0.3}))
    assert report.locked == {"leader": 0.3, "follower": pytest.approx(2 * 0.3 + 0.1,
                                                                      abs=1e-15)}


def test_a_follower_locked_by_name_keeps_its_own_position_when_its_leader_is_locked(tmp_path):
    plant, report = _loaded(ModelSource(_mimic_arm(tmp_path), actuate="all",
                                        locked_joints={"leader": 0.3, "follower": -0.5}))
    assert report.locked == {"leader": 0.3, "follower": -0.5}
    assert plant.num_velocities() == 1  # "other" alone moves


def test_a_drake_ignore_links_inertia_is_not_checked(tmp_path):
    """Drake reads no drake_ignore link, so its inertia (here breaking the triangle
    inequality) cannot refuse the model; the same inertia on a read link does."""
    ignored = _urdf(tmp_path, _link("a"), _link("ghost", ' drake_ignore="true"', ixx=5.0),
                    _joint("j1", "world", "a"), name="ignored.urdf")
    plant, _ = _loaded(ModelSource(ignored, actuate="all"))
    assert not plant.HasBodyNamed("ghost") and plant.num_velocities() == 1
    read = _urdf(tmp_path, _link("a"), _link("ghost", ixx=5.0), _joint("j1", "world", "a"),
                 name="read.urdf")
    with pytest.raises(ModelError, match="link 'ghost' has a non-physical inertia"):
        _loaded(ModelSource(read, actuate="all"))


def test_an_effort_limit_of_zero_means_none_under_actuate_all(tmp_path):
    """URDF's effort="0" is "no limit" in ROS's use; Drake refuses a zero limit, so the
    actuator the loader adds has none."""
    path = _urdf(tmp_path, _link("a"), _link("b"), _joint("j1", "world", "a", effort=0),
                 _joint("j2", "a", "b", effort=7.5))
    plant, report = _loaded(ModelSource(path, actuate="all"))
    limits = [plant.get_joint_actuator(index).effort_limit()
              for index in plant.GetJointActuatorIndices()]
    assert report.effort_limits == {"j1": 0.0, "j2": 7.5}
    assert limits == [np.inf, 7.5]


def test_a_single_model_with_two_floating_bodies_is_welded_only_where_asked(tmp_path):
    sdf = tmp_path / "two.sdf"
    body = ('<link name="{0}"><inertial><mass>1</mass><inertia><ixx>0.1</ixx><iyy>0.1</iyy>'
            '<izz>0.1</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial></link>')
    sdf.write_text('<sdf version="1.7"><model name="m">' + body.format("one")
                   + body.format("two") + "</model></sdf>")
    plant, report = _loaded(ModelSource(sdf))
    assert (report.welded, report.auto_welded) == (None, False)
    assert plant.num_positions() == 14  # both still free
    plant, report = _loaded(ModelSource(sdf, weld="one"))
    assert (report.welded, report.auto_welded) == ("one", False)
    assert plant.num_positions() == 7


def test_model_packages_override_a_package_of_the_same_name_on_ros_package_path(
        tmp_path, monkeypatch):
    def package(folder: Path, joints: int) -> Path:
        folder.mkdir(parents=True)
        (folder / "package.xml").write_text(
            '<?xml version="1.0"?><package format="2"><name>mine</name><version>1.0.0'
            '</version><description>d</description><maintainer email="a@b.c">m</maintainer>'
            '<license>BSD</license></package>')
        links = [_link(f"l{i}") for i in range(joints)]
        moves = [_joint(f"j{i}", "world" if i == 0 else f"l{i - 1}", f"l{i}")
                 for i in range(joints)]
        _urdf(folder, *links, *moves)
        return folder

    package(tmp_path / "ros" / "mine", joints=1)
    ours = package(tmp_path / "ours" / "mine", joints=2)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    source = ModelSource("package://mine/arm.urdf", actuate="all")
    assert _loaded(source)[0].num_velocities() == 1  # ROS_PACKAGE_PATH's
    source = ModelSource("package://mine/arm.urdf", actuate="all", packages={"mine": ours})
    assert source.path() == ours.resolve() / "arm.urdf"
    assert _loaded(source)[0].num_velocities() == 2


def _one_joint_arm(folder: Path, joint: str, limit: str) -> Path:
    urdf = folder / "arm.urdf"
    urdf.write_text(f"""<robot name="arm"><link name="base"/>
  <link name="upper"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="{joint}"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit {limit}/></joint></robot>""")
    return urdf


@pytest.mark.parametrize(("lower", "upper", "refused"), [
    (3.0, -3.0, True), (0.5, 0.4999, True), (0.5, 0.5, False), (-1.0, 1.0, False),
    (None, 0.5, False), (None, -0.5, True)])
def test_limits_the_wrong_way_round_are_refused_before_drake_reads_them(tmp_path, lower,
                                                                        upper, refused):
    """Drake's Joint aborts the whole process on them (past any handler); an equal pair
    (a joint held still) is Drake's to take. A limit not given is 0, as URDF has it."""
    given = "" if lower is None else f'lower="{lower}" '
    urdf = _one_joint_arm(tmp_path, "revolute",
                          f'effort="10" {given}upper="{upper}" velocity="5"')
    lower = 0.0 if lower is None else lower
    if not refused:
        plant, _ = _loaded(ModelSource(urdf, weld="base", actuate=Actuation.ALL))
        assert plant.num_actuators() == 1
        return
    with pytest.raises(ModelError) as raised:
        _loaded(ModelSource(urdf, weld="base", actuate=Actuation.ALL))
    assert str(raised.value) == (f"model file {urdf}: joint 'shoulder' has its lower limit "
                                 f"{lower:g} above its upper limit {upper:g}")


def test_a_joint_of_several_degrees_of_freedom_is_refused_under_actuate_all(tmp_path):
    urdf = _one_joint_arm(tmp_path, "planar", 'effort="10"')
    with pytest.raises(ModelError) as raised:
        _loaded(ModelSource(urdf, weld="base", actuate=Actuation.ALL))
    assert str(raised.value) == (f"model file {urdf}: joint 'shoulder' (planar) has 3 "
                                 "degrees of freedom, and an actuator drives one; model it "
                                 "as one-DoF joints")
