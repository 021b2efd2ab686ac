"""Writes the physics model that franka-sim runs in the tests ($FR3_MJCF): the FR3 of the
description franka-sim serves (its bundled models/fr3.urdf, the kinematics and inertias
the controller's model has too), with each joint's armature, viscous damping and Coulomb
friction those of MuJoCo Menagerie's franka_fr3 (fr3.xml, Apache-2.0), which the
controller's model does not have: the mismatch the table learns through
(docs/method.md §14 f). No meshes (franka-sim ships none for the FR3), so no contacts.

Runs in franka-sim's own virtual environment (it needs mujoco and franka_sim):
    .venv-franka-sim/bin/python tests/franka_sim_model.py OUT.xml
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import franka_sim
import mujoco

# Menagerie franka_fr3 (fr3.xml): joints 1-4 armature 0.195, frictionloss 1.137; joints
# 5-7 armature 0.074, frictionloss 0.763, 0.44, 0.248; damping 0.21 on every joint.
ARMATURE = (0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074)
FRICTION_LOSS = (1.137, 1.137, 1.137, 1.137, 0.763, 0.44, 0.248)
DAMPING = 0.21


def physics_model() -> str:
    """The MJCF text."""
    urdf = (Path(franka_sim.__file__).parent / "models" / "fr3.urdf").read_text()
    urdf = re.sub(r"<(visual|collision)\b.*?</\1>", "", urdf, flags=re.S)
    spec = mujoco.MjSpec.from_string(urdf)
    joints = [joint for joint in spec.joints if re.fullmatch(r"joint[1-7]", joint.name)]
    if len(joints) != 7:
        raise SystemExit(f"franka-sim's fr3.urdf has joints {[j.name for j in spec.joints]}")
    for joint, armature, friction in zip(joints, ARMATURE, FRICTION_LOSS, strict=True):
        joint.armature, joint.frictionloss, joint.damping = armature, friction, DAMPING
    spec.compile()
    return spec.to_xml()


if __name__ == "__main__":
    Path(sys.argv[1]).write_text(physics_model())
