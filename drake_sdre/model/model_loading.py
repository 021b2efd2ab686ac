"""Loading a robot's description as it ships: one function for the controller's model and
the simulated plant alike (docs/method.md §12, "Your own robot").

A ``ModelSource`` carries every loading option: the file, the ROS packages it names, strict
or lenient parsing, the link welded to the world, which joints get actuators, and the
joints held fixed. ``load_model`` applies them to an unfinalized MultibodyPlant:

1. URDF files are read as XML first: every mesh URI is resolved (``package://`` through
   the packages, ``ROS_PACKAGE_PATH`` and drake_sdre's own package; relative paths from
   the file's folder), each link's inertia is checked against the triangle inequality,
   the joints' ``<limit effort>`` and ``<mimic>`` are read, and, on a plant with a
   SceneGraph and no contact asked for, the robot's collision geometry is left out (Drake
   reads OBJ, VTK and glTF collision meshes only, and regulation needs no contact); the
   meshes Drake cannot read (STL visuals, which its Meshcat does not draw; STL and DAE
   collisions kept for contact) are converted to OBJ once (``drake_sdre.model.mesh_cache``).
2. Drake's parser reads the file, leniently by default: the warnings it gives for what it
   ignores are collected and summarised once per file in one warning.
3. Locked joints are removed and their two frames welded at the locked position (a mimic
   joint follows its leader); the root link is welded to the world where asked, or where
   it is the model's only floating body; with ``actuate: all`` every moving joint without
   an actuator gets one, its effort limit from the description.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import io
import logging
import math
import os
import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from drake_sdre.core.errors import MeshError, ModelError
from drake_sdre.model.mesh_cache import (
    MESHCAT_SUFFIXES,
    PROXIMITY_SUFFIXES,
    as_obj,
    cache_folder,
    visual_problem,
)
from drake_sdre.model.model_files import add_model_package, resolve_model_file

__all__ = [
    "Actuation",
    "LoadReport",
    "ModelSource",
    "as_model_source",
    "load_model",
]

_LOGGER = logging.getLogger(__name__)
_REPORTED: set[str] = set()
_TRIANGLE_RTOL = 1e-9


class Actuation(enum.StrEnum):
    """Which joints get actuators."""

    TRANSMISSIONS = "transmissions"  # those the description's <transmission>s name
    ALL = "all"  # every joint that moves (effort limits from <limit effort>)


@dataclasses.dataclass(frozen=True)
class ModelSource:
    """Where a robot comes from and how to load it; the controller's model and the
    simulated plant load the same source, so they cannot load the arm differently.

    Attributes:
        file: the model file: a path, a ``package://`` URL or a shipped model's name.
        packages: ROS package name -> folder, for ``package://`` URIs in the file.
        strict: Drake's strict parsing (its warnings become errors).
        weld: a link to weld to the world; None welds the root link of a file that holds one
            model (not a world) when it is that model's only floating body.
        actuate: which joints get actuators (``Actuation``).
        locked_joints: joint name -> position (rad or m) held fixed.
        contact: keep the robot's collision geometry in a plant with a SceneGraph.
    """

    file: str | Path
    packages: Mapping[str, str | Path] = dataclasses.field(default_factory=dict)
    strict: bool = False
    weld: str | None = None
    actuate: Actuation = Actuation.TRANSMISSIONS
    locked_joints: Mapping[str, float] = dataclasses.field(default_factory=dict)
    contact: bool = False

    def __post_init__(self):
        try:
            object.__setattr__(self, "actuate", Actuation(self.actuate))
        except ValueError:
            raise ModelError(f"actuate must be one of {[item.value for item in Actuation]}, "
                             f"got {self.actuate!r}") from None
        for name, position in self.locked_joints.items():
            if not (isinstance(position, int | float) and math.isfinite(position)):
                raise ModelError(f"locked joint {name!r}: position must be a finite number, "
                                 f"got {position!r}")
        for name, folder in self.packages.items():
            if not Path(folder).is_dir():
                raise ModelError(f"package {name!r}: {folder} is not a folder "
                                 "(model.packages maps a package name to its folder)")

    def package_map(self) -> PackageMap:
        """A PackageMap with drake_sdre's package, ``ROS_PACKAGE_PATH`` and ``packages``."""
        package_map = PackageMap()
        add_model_package(package_map)
        if os.environ.get("ROS_PACKAGE_PATH"):
            package_map.PopulateFromRosPackagePath()
        for name, folder in self.packages.items():
            if package_map.Contains(name):
                package_map.Remove(name)
            package_map.Add(name, str(Path(folder).resolve()))
        return package_map

    def path(self) -> Path:
        """The model file on disk.

        Raises:
            ModelError: no such file, or a ``package://`` URL no package maps.
        """
        text = str(self.file)
        if text.startswith("package://") and text.split("/")[2] != "drake_sdre":
            return Path(_resolve_uri(text, self.package_map(), "model file"))
        try:
            return resolve_model_file(self.file)
        except FileNotFoundError as error:
            raise ModelError(str(error)) from None


def as_model_source(model: str | Path | ModelSource, **options) -> ModelSource:
    """``model`` as a ModelSource: a file gets ``options`` (those given as None keep their
    defaults); a ModelSource is returned as it is, with no option given beside it.

    Raises:
        ModelError: options given beside a ModelSource.
    """
    given = {key: value for key, value in options.items() if value is not None}
    if isinstance(model, ModelSource):
        if given:
            raise ModelError(f"give the loading options {sorted(given)} in the ModelSource, "
                             "not beside it")
        return model
    return ModelSource(model, **given)


@dataclasses.dataclass
class LoadReport:
    """What ``load_model`` did to a model, for the user to read.

    Attributes:
        file: the model file.
        instances: the model instances added.
        ignored: what Drake's parser ignored (its warning, file and line left out) -> count.
        welded: the link welded to the world, or None.
        auto_welded: whether it was welded because it was the only floating body.
        added_actuators: the joints that got an actuator (``actuate: all``).
        locked: joint -> the position it is held at (mimic followers included).
        collisions_left_out: how many collision geometries were left out.
        converted_meshes: how many meshes were converted to OBJ (``drake_sdre.model.mesh_cache``).
        visuals_left_out: mesh file -> what is wrong with it, for the visuals left out
            (only the picture needs them: the link is drawn without).
        effort_limits: joint -> the description's effort limit (N m or N).
    """

    file: Path
    instances: list = dataclasses.field(default_factory=list)
    ignored: dict[str, int] = dataclasses.field(default_factory=dict)
    welded: str | None = None
    auto_welded: bool = False
    added_actuators: list[str] = dataclasses.field(default_factory=list)
    locked: dict[str, float] = dataclasses.field(default_factory=dict)
    collisions_left_out: int = 0
    converted_meshes: int = 0
    visuals_left_out: dict[str, str] = dataclasses.field(default_factory=dict)
    effort_limits: dict[str, float] = dataclasses.field(default_factory=dict)

    def ignored_summary(self) -> str | None:
        """One line: what the parser ignored and how often, or None."""
        if not self.ignored:
            return None
        parts = [f"{text} (x{count})" for text, count in self.ignored.items()]
        return f"{self.file.name}: Drake ignored: " + "; ".join(parts)

    def actions(self) -> list[str]:
        """One line per thing the loader changed (welds, actuators, locks, geometry)."""
        lines = []
        if self.welded:
            why = " (its only floating body; model.weld names another)" if self.auto_welded \
                else ""
            lines.append(f"welded link {self.welded!r} to the world{why}")
        if self.added_actuators:
            lines.append(f"added actuators to {self.added_actuators} (model.actuate: all)")
        if self.locked:
            lines.append(f"locked joints {self.locked}")
        if self.collisions_left_out:
            lines.append(f"left out {self.collisions_left_out} collision geometries "
                         "(model.contact is off)")
        if self.converted_meshes:
            lines.append(f"converted {self.converted_meshes} meshes to OBJ, the format Drake "
                         f"reads (cached in {cache_folder()})")
        for file, problem in self.visuals_left_out.items():
            lines.append(f"left out the visual {file}: {problem}; the picture goes without it")
        return lines


class _DrakeWarnings(logging.Handler):
    """Collects the records of the ``drake`` logger while a file is parsed."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _warning_kind(message: str) -> str:
    """A warning without its file, line and quoted names: what was ignored."""
    first = message.strip().splitlines()[0]
    first = re.sub(r"^.*?:\d+: warning: ", "", first)
    first = re.sub(r"^warning: ", "", first)
    return re.sub(r'"[^"]*"', '"…"', first)


def _resolve_uri(uri: str, package_map: PackageMap, where: str) -> str:
    package = uri[len("package://"):].split("/", 1)[0]
    if not package_map.Contains(package):
        raise ModelError(f"{where}: {uri} names package {package!r}, which no package maps; "
                         f"set model.packages: {{{package}: FOLDER}} (or ROS_PACKAGE_PATH)")
    try:
        return package_map.ResolveUrl(uri)
    except RuntimeError as error:
        raise ModelError(f"{where}: {uri} does not resolve: "
                         f"{str(error).splitlines()[0]}") from None


@dataclasses.dataclass
class _UrdfFacts:
    text: str
    effort_limits: dict[str, float]
    mimics: dict[str, tuple[str, float, float]]  # follower -> (leader, multiplier, offset)
    collisions_left_out: int
    converted_meshes: int
    visuals_left_out: dict[str, str]


def _check_inertia(link: str, element, where: str) -> None:
    """The triangle inequality of a URDF or SDFormat link's rotational inertia."""
    def value(name):
        text = element.get(name) if element.get(name) is not None else element.findtext(name)
        return float(text or 0.0)

    ixx, iyy, izz = value("ixx"), value("iyy"), value("izz")
    ixy, ixz, iyz = value("ixy"), value("ixz"), value("iyz")
    moments = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz],
                                           [ixz, iyz, izz]]))
    tolerance = _TRIANGLE_RTOL * max(1e-300, float(np.max(np.abs(moments))))
    if np.any(moments < -tolerance) or moments[2] > moments[0] + moments[1] + tolerance:
        raise ModelError(f"{where}: link {link!r} has a non-physical inertia (principal "
                         f"moments {moments.tolist()} break the triangle inequality)")


def _check_limit_order(joint: str, limit, path: Path) -> None:
    """Refuses a joint whose lower limit is above its upper one (Drake's Joint aborts the
    process on it, past any handler)."""
    try:
        lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
    except ValueError:
        return  # Drake's parser names a limit that is not a number
    if lower > upper:
        raise ModelError(f"model file {path}: joint {joint!r} has its lower limit {lower:g} "
                         f"above its upper limit {upper:g}")


def _read_urdf(path: Path, package_map: PackageMap, geometry: bool, contact: bool,
               locked: Mapping[str, float]) -> _UrdfFacts:
    """Reads a URDF: mesh and texture URIs made absolute, inertias checked, effort limits and mimics
    read, the mimic tags of locked joints (and of their followers) removed (a locked joint
    is welded, and Drake's coupler constraint would hold the joint alive). For a plant with
    ``geometry`` (a SceneGraph): the collision elements dropped unless ``contact``, and the
    meshes Drake cannot read (STL visuals; STL and DAE collisions) converted to OBJ."""
    root = _parse_xml(path)
    where = f"model file {path}"
    _check_inertias(root, where)
    for element in root.iter():  # meshes and textures
        uri = element.get("filename", "")
        if uri.startswith("package://"):
            element.set("filename", "file://" + _resolve_uri(uri, package_map, where))
        elif uri and "://" not in uri:
            element.set("filename", "file://" + str((path.parent / uri).resolve()))
    _rename_conflicting_materials(root)
    left_out = converted = 0
    for link in root.iter("link"):
        for collision in link.findall("collision"):
            if geometry and not contact:
                link.remove(collision)
                left_out += 1
    visuals_left_out: dict[str, str] = {}
    if geometry:
        for role, readable in (("visual", MESHCAT_SUFFIXES), ("collision", PROXIMITY_SUFFIXES)):
            for link in root.iter("link"):
                for element in link.findall(role):
                    mesh = element.find("geometry/mesh")
                    if mesh is None:
                        continue
                    file = Path(mesh.get("filename", "")[len("file://"):])
                    if file.suffix.lower() in readable:
                        problem = visual_problem(file) if role == "visual" else None
                        if problem is not None:  # the browser would draw it as nothing
                            visuals_left_out[str(file)] = problem
                            link.remove(element)
                        continue
                    try:
                        mesh.set("filename", "file://" + str(as_obj(file)))
                        converted += 1
                    except MeshError as error:
                        if role == "collision":  # contact needs it
                            raise
                        visuals_left_out[str(file)] = error.problem
                        link.remove(element)
    limits, mimics = {}, {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None:
            _check_limit_order(joint.get("name"), limit, path)
        if limit is not None and limit.get("effort") is not None:
            limits[joint.get("name")] = float(limit.get("effort"))
        mimic = joint.find("mimic")
        if mimic is not None:
            mimics[joint.get("name")] = (mimic.get("joint"),
                                         float(mimic.get("multiplier", 1.0)),
                                         float(mimic.get("offset", 0.0)))
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and (joint.get("name") in locked or mimic.get("joint") in locked):
            joint.remove(mimic)
    return _UrdfFacts(ElementTree.tostring(root, encoding="unicode"), limits, mimics, left_out,
                      converted, visuals_left_out)


def _rename_conflicting_materials(root) -> None:
    """Gives a material that a visual defines anew under a name already defined differently
    a name of its own (Drake refuses the redefinition; other URDF readers take the last)."""
    definitions: dict[str, str] = {}
    renamed = collections.Counter()
    for material in root.iter("material"):
        name = material.get("name")
        body = "".join(ElementTree.tostring(child, encoding="unicode") for child in material)
        if not name or not body.strip():
            continue
        if name in definitions and definitions[name] != body:
            renamed[name] += 1
            material.set("name", f"{name}__{renamed[name]}")
        else:
            definitions.setdefault(name, body)


# The namespace Drake's own tags carry where a file declares it.
DRAKE_NAMESPACE = "http://drake.mit.edu"
_PREFIXED_NAME = re.compile(r"(?:</?|\s)([A-Za-z_][\w.-]*):[A-Za-z_][\w.-]*")
_DECLARED_PREFIX = re.compile(r"xmlns:([A-Za-z_][\w.-]*)\s*=")
_ROOT_TAG = re.compile(r"<(?![?!])[A-Za-z_][\w.:-]*")


def _parse_xml(path: Path):
    """The file's XML tree, its namespace prefixes kept when it is written back (Drake reads
    tags such as ``drake:rotor_inertia`` by their prefix). A prefix the file uses without
    declaring it (Drake's parser does not ask for the declaration) is declared on the root,
    ``drake`` as Drake's namespace, on the root's own line (the line numbers stay)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ModelError(f"model file {path} cannot be read: {error}") from None
    used = {prefix for prefix in _PREFIXED_NAME.findall(text)} - {"xmlns", "xml"}
    undeclared = sorted(used - set(_DECLARED_PREFIX.findall(text)))
    root_tag = _ROOT_TAG.search(text)
    if undeclared and root_tag is not None:
        declarations = "".join(
            f' xmlns:{prefix}="{DRAKE_NAMESPACE if prefix == "drake" else "urn:" + prefix}"'
            for prefix in undeclared)
        text = text[:root_tag.end()] + declarations + text[root_tag.end():]
    try:
        for _, (prefix, uri) in ElementTree.iterparse(io.StringIO(text), events=("start-ns",)):
            ElementTree.register_namespace(prefix, uri)
        return ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise ModelError(f"model file {path} does not parse: {error}") from None


def _check_inertias(root, where: str) -> None:
    """The triangle inequality of every link's inertia in a URDF or SDFormat tree (not the
    world's nor a ``drake_ignore`` link's: Drake reads neither)."""
    for link in root.iter("link"):
        inertia = link.find("inertial/inertia")
        ignored = link.get("name") == "world" or link.get("drake_ignore") == "true"
        if inertia is not None and not ignored:
            _check_inertia(link.get("name"), inertia, where)


def _parse(source: ModelSource, path: Path, plant: MultibodyPlant,
           report: LoadReport) -> tuple[list[ModelInstanceIndex], _UrdfFacts | None]:
    parser = Parser(plant)
    package_map = source.package_map()
    parser.package_map().AddMap(package_map)
    if source.strict:
        parser.SetStrictParsing()
    facts = None
    is_urdf = path.suffix.lower() == ".urdf"
    if is_urdf:
        facts = _read_urdf(path, package_map, plant.geometry_source_is_registered(),
                           source.contact, source.locked_joints)
        report.collisions_left_out = facts.collisions_left_out
        report.converted_meshes = facts.converted_meshes
        report.visuals_left_out = facts.visuals_left_out
        report.effort_limits = dict(facts.effort_limits)
    elif path.suffix.lower() == ".sdf":
        _check_inertias(_parse_xml(path), f"model file {path}")
    collector = _DrakeWarnings()
    drake_logger = logging.getLogger("drake")
    drake_logger.addHandler(collector)
    propagate = drake_logger.propagate
    drake_logger.propagate = False
    try:
        if is_urdf:
            instances = parser.AddModelsFromString(facts.text, "urdf")
        else:
            instances = parser.AddModels(str(path))
    except RuntimeError as error:
        message = str(error).replace("<literal-string>.urdf", str(path)).strip()
        raise ModelError(f"model file {path} does not parse: "
                         f"{' '.join(message.split())}") from None
    finally:
        drake_logger.removeHandler(collector)
        drake_logger.propagate = propagate
    for message in collector.messages:
        if "triangle inequality" in message or "invalid inertia" in message:
            raise ModelError(f"model file {path}: a non-physical inertia: "
                             f"{' '.join(message.split())[:300]}")
    kinds = collections.Counter(_warning_kind(message) for message in collector.messages)
    report.ignored = dict(kinds)
    return list(instances), facts


def _joint_named(plant: MultibodyPlant, name: str, instances, path: Path, setting: str):
    for instance in instances:
        if plant.HasJointNamed(name, instance):
            return plant.GetJointByName(name, instance)
    moving = [plant.get_joint(index).name() for instance in instances
              for index in plant.GetJointIndices(instance)
              if plant.get_joint(index).num_velocities() > 0]
    raise ModelError(f"{setting}: model file {path} has no joint {name!r}; its joints: {moving}")


def _lock(plant: MultibodyPlant, joint, position: float, path: Path) -> None:
    """Removes ``joint`` and welds its frames at ``position``."""
    kind = joint.type_name()
    if kind not in ("revolute", "prismatic"):
        raise ModelError(f"model.locked_joints: joint {joint.name()!r} of {path} is "
                         f"{kind}; only revolute and prismatic joints can be locked")
    lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
    if not lower - 1e-12 <= position <= upper + 1e-12:
        raise ModelError(f"model.locked_joints: {joint.name()} = {position} is outside its "
                         f"limits [{lower}, {upper}]")
    if kind == "revolute":
        pose = RigidTransform(_axis_rotation(joint.revolute_axis(), position))
    else:
        pose = RigidTransform(np.asarray(joint.translation_axis()) * position)
    parent, child = joint.frame_on_parent(), joint.frame_on_child()
    for index in plant.GetJointActuatorIndices():
        if plant.get_joint_actuator(index).joint().index() == joint.index():
            plant.RemoveJointActuator(plant.get_joint_actuator(index))
    plant.RemoveJoint(joint)
    plant.WeldFrames(parent, child, pose)


def _axis_rotation(axis, angle: float) -> RotationMatrix:
    axis = np.asarray(axis, dtype=float)
    return RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis)))


def _floating_roots(plant: MultibodyPlant, instances) -> list:
    """The bodies of ``instances`` that no joint moves them relative to (floating once
    finalized)."""
    children = {plant.get_joint(index).child_body().index()
                for index in plant.GetJointIndices()}
    return [plant.get_body(index) for instance in instances
            for index in plant.GetBodyIndices(instance)
            if index not in children and index != plant.world_body().index()]


def load_model(source: ModelSource, plant: MultibodyPlant) -> LoadReport:
    """Adds the robot of ``source`` to the unfinalized ``plant`` (docs/method.md §12).

    Args:
        source: the file and its loading options.
        plant: an unfinalized MultibodyPlant (with or without a SceneGraph).

    Returns:
        The LoadReport; the parser's ignored tags and the loader's actions are also
        logged once per file.

    Raises:
        ModelError: the file is missing or does not parse, a package is not mapped, an
            inertia is non-physical, a named joint or link does not exist.
    """
    path = source.path()
    report = LoadReport(path)
    instances, facts = _parse(source, path, plant, report)
    report.instances = instances
    mimics = facts.mimics if facts is not None else {}
    locked = dict(source.locked_joints)
    for follower, (leader, multiplier, offset) in mimics.items():
        if leader in locked and follower not in locked:
            locked[follower] = multiplier * locked[leader] + offset
    for name, position in locked.items():
        joint = _joint_named(plant, name, instances, path, "model.locked_joints")
        _lock(plant, joint, float(position), path)
    report.locked = locked
    if source.weld is not None:
        if not any(plant.HasBodyNamed(source.weld, instance) for instance in instances):
            raise ModelError(f"model.weld: model file {path} has no link {source.weld!r}")
        body = next(plant.GetBodyByName(source.weld, instance) for instance in instances
                    if plant.HasBodyNamed(source.weld, instance))
        if body.index() not in {root.index() for root in _floating_roots(plant, instances)}:
            raise ModelError(f"model.weld: link {source.weld!r} of {path} is moved by a "
                             "joint already; name the model's root link")
        plant.WeldFrames(plant.world_frame(), body.body_frame())
        report.welded = source.weld
    elif len(instances) == 1 and not path.name.endswith(".dmd.yaml"):  # a robot, not a world
        roots = _floating_roots(plant, instances)
        if len(roots) == 1:
            plant.WeldFrames(plant.world_frame(), roots[0].body_frame())
            report.welded, report.auto_welded = roots[0].name(), True
    if source.actuate is Actuation.ALL:
        actuated = {plant.get_joint_actuator(index).joint().index()
                    for index in plant.GetJointActuatorIndices()}
        for instance in instances:
            for index in plant.GetJointIndices(instance):
                joint = plant.get_joint(index)
                if joint.num_velocities() == 0 or index in actuated:
                    continue
                if joint.num_velocities() > 1:  # Drake actuates one-DoF joints alone
                    raise ModelError(
                        f"model file {path}: joint {joint.name()!r} ({joint.type_name()}) has "
                        f"{joint.num_velocities()} degrees of freedom, and an actuator drives "
                        "one; model it as one-DoF joints")
                limit = report.effort_limits.get(joint.name(), math.inf)
                plant.AddJointActuator(f"{joint.name()}_actuator", joint,
                                       limit if limit > 0 else math.inf)
                report.added_actuators.append(joint.name())
    _log_once(report)
    return report


def _log_once(report: LoadReport) -> None:
    """Logs what the parser ignored and what the loader did, each line once per file and
    process (the controller's model and the simulated plant load the same file)."""
    summary = report.ignored_summary()
    lines = ([summary] if summary else []) + [f"{report.file.name}: {line}"
                                              for line in report.actions()]
    for line in lines:
        key = f"{report.file}: {line}"
        if key not in _REPORTED:
            _REPORTED.add(key)
            _LOGGER.warning("%s", line)
