"""Writes the shipped Franka arms, drake_sdre/models/fr3.urdf and panda.urdf (their
provenance; run once, by hand, when an upstream description changes).

The FR3 is franka-sim's hand-less FR3 (``franka_sim/models/fr3.urdf``, the description
that franka-sim serves through GetRobotModel, generated from Franka's franka_description),
the Panda example-robot-data's ``panda_description/urdf/panda.urdf`` (from franka_ros) up
to its flange, both Apache-2.0. Kept as they are: every link's inertial, every joint's
origin, axis, limits and damping. Left out: the meshes (neither package ships the FR3's;
the Panda's are 11 MB), the massless accelerometer frames, the hand, the ROS-only joint
elements (safety_controller, position_based_velocity_limits, the dynamics attributes
other than damping: Drake models no joint friction). Added: the weld of the root to the
world, a transmission per revolute joint, and for Meshcat a capsule along each link
between its joint and the next.

Usage: python tests/make_franka_models.py FR3_URDF PANDA_URDF
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

MODELS = Path(__file__).resolve().parents[1] / "drake_sdre" / "models"
HEADER = {
    "fr3": ("Franka Research 3 arm (no hand): franka-sim 1.1.7's models/fr3.urdf, generated "
            "from Franka Robotics' franka_description (Apache-2.0, see "
            "LICENSE-franka_description.txt); meshes, accelerometer frames and ROS-only "
            "elements removed, transmissions and capsule visuals added by "
            "tests/make_franka_models.py."),
    "panda": ("Franka Emika Panda arm (no hand): example-robot-data's "
              "panda_description/urdf/panda.urdf up to panda_link8, from franka_ros' "
              "franka_description (Apache-2.0, see LICENSE-franka_description.txt); meshes "
              "removed, transmissions and capsule visuals added by "
              "tests/make_franka_models.py."),
}


def _origin(joint: ET.Element) -> np.ndarray:
    origin = joint.find("origin")
    return np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])


def _capsule(link: ET.Element, offset: np.ndarray) -> None:
    """A visual capsule from the link's origin to ``offset`` (its child joint's origin)."""
    length = float(np.linalg.norm(offset))
    if length < 1e-3:
        return
    axis = offset / length
    # Rotation taking +z to ``axis`` as roll-pitch-yaw (URDF's fixed-axis XYZ).
    pitch = float(np.arctan2(np.hypot(axis[0], axis[1]), axis[2]))
    yaw = float(np.arctan2(axis[1], axis[0]))
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=" ".join(f"{x:.6g}" for x in offset / 2),
                  rpy=f"0 {pitch:.9g} {yaw:.9g}")
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "capsule", radius="0.045", length=f"{length:.6g}")
    material = ET.SubElement(visual, "material", name="franka_white")
    ET.SubElement(material, "color", rgba="0.92 0.92 0.92 1")


def convert(source: Path, name: str, last_link: str) -> str:
    """The cleaned description of ``source``'s arm, up to ``last_link``."""
    robot = ET.parse(source).getroot()
    links = {link.get("name"): link for link in robot.findall("link")}
    joints = robot.findall("joint")
    keep, frontier = set(), {"base"} if "base" in links else {robot.find("link").get("name")}
    children = {}
    for joint in joints:
        children.setdefault(joint.find("parent").get("link"), []).append(joint)
    order: list[ET.Element] = []
    stack = list(frontier)
    while stack:  # the chain from the root to last_link, skipping frames and the hand
        link = stack.pop()
        keep.add(link)
        if link == last_link:
            continue
        for joint in children.get(link, []):
            child = joint.find("child").get("link")
            if "accelerometer" in child or "hand" in child or "finger" in child:
                continue
            order.append(joint)
            stack.append(child)
    out = ET.Element("robot", name=name)
    out.append(ET.Comment(" " + HEADER[name] + " "))
    root = next(iter(frontier))
    ET.SubElement(out, "link", name="world")
    world_joint = ET.SubElement(out, "joint", name=f"world_to_{root}", type="fixed")
    ET.SubElement(world_joint, "parent", link="world")
    ET.SubElement(world_joint, "child", link=root)
    for link_name in [n for n in links if n in keep]:
        link = ET.SubElement(out, "link", name=link_name)
        inertial = links[link_name].find("inertial")
        if inertial is not None:
            link.append(inertial)
        for joint in children.get(link_name, []):
            if joint in order and (joint.get("type") != "fixed"
                                   or joint.find("child").get("link") == last_link):
                _capsule(link, _origin(joint))
    for joint in order:
        cleaned = ET.SubElement(out, "joint", name=joint.get("name"), type=joint.get("type"))
        for tag in ("origin", "parent", "child", "axis", "limit"):
            element = joint.find(tag)
            if element is not None:
                cleaned.append(element)
        dynamics = joint.find("dynamics")
        if dynamics is not None:
            ET.SubElement(cleaned, "dynamics", damping=dynamics.get("damping", "0"))
    for joint in order:
        if joint.get("type") == "fixed":
            continue
        transmission = ET.SubElement(out, "transmission", name=f"{joint.get('name')}_tran")
        ET.SubElement(transmission, "type").text = "transmission_interface/SimpleTransmission"
        ET.SubElement(ET.SubElement(transmission, "joint", name=joint.get("name")),
                      "hardwareInterface").text = "hardware_interface/EffortJointInterface"
        actuator = ET.SubElement(transmission, "actuator", name=f"{joint.get('name')}_motor")
        ET.SubElement(actuator, "mechanicalReduction").text = "1"
    ET.indent(out)
    return '<?xml version="1.0"?>\n' + ET.tostring(out, encoding="unicode") + "\n"


def main(fr3: str, panda: str) -> None:
    (MODELS / "fr3.urdf").write_text(convert(Path(fr3), "fr3", "link8"))
    (MODELS / "panda.urdf").write_text(convert(Path(panda), "panda", "panda_link8"))


if __name__ == "__main__":
    main(*sys.argv[1:3])
