"""Layer 7, wire: the controller and a robot on LCM, in the Panda driver's convention, or a
Franka robot through libfranka (docs/method.md §14).

``messages`` (status and command), ``loop_timing`` (period, latency, missed deadlines),
``return_move`` (the move to a trial's start), ``control_step`` (the control diagram
stepped one reading at a time), ``trial_logs``, ``robot`` (the simulated robot, paced to
real time), ``controller_node`` and ``franka_node`` (one command per status, the trial
protocol) and ``serve`` (the results store and ``--resume``).

May import: core, model, control, learning, systems, experiments, results.
"""

from drake_sdre.wire.controller_node import ControllerNode
from drake_sdre.wire.messages import RobotMode, RobotStatus
from drake_sdre.wire.robot import SimulatedRobot
from drake_sdre.wire.serve import run_robot, serve

__all__ = [
    "ControllerNode",
    "RobotMode",
    "RobotStatus",
    "SimulatedRobot",
    "run_robot",
    "serve",
]
