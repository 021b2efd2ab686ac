"""The Panda driver's messages in torque mode, for any number of joints (docs/method.md §14).

The robot publishes ``drake.lcmt_panda_status``: ``utime`` (when it was sent, µs),
``robot_utime`` (the robot's clock at the sample, µs), the joints' position and velocity,
``joint_torque`` (what the actuators apply), ``joint_torque_desired`` (the command being
applied), ``control_mode`` torque, ``robot_mode`` (kIdle before the first command, kMove
while commanded, kReflex while its watchdog brakes it) and ``control_command_success_rate``
(the share of its last 100 periods whose command came in time, as libfranka reports it).
The controller answers each status with one ``drake.lcmt_panda_command`` in torque mode
whose ``utime`` is the status's ``robot_utime``: the robot knows which status it answers.
"""

from __future__ import annotations

import dataclasses
import enum
import struct

import numpy as np
from drake import lcmt_panda_command, lcmt_panda_status

from drake_sdre.core.errors import WireError

__all__ = [
    "RobotMode",
    "RobotStatus",
    "decode_command",
    "decode_status",
    "encode_command",
    "encode_status",
]

_TORQUE_MODE = lcmt_panda_status.CONTROL_MODE_TORQUE
# What LCM's Python decoder raises on bytes that are not its message: a wrong fingerprint
# (ValueError), an array length past the end or negative (struct.error).
_UNDECODABLE = (ValueError, struct.error)
_UNUSED_STATUS_ARRAYS = ("joint_position_desired", "joint_velocity_desired",
                         "joint_acceleration_desired", "joint_torque_external")


class RobotMode(enum.IntEnum):
    """The status's ``robot_mode`` values drake-sdre uses (libfranka's names)."""

    IDLE = lcmt_panda_status.kIdle  # no command yet
    MOVE = lcmt_panda_status.kMove  # under the controller's torque commands
    REFLEX = lcmt_panda_status.kReflex  # braked: the watchdog holds the joints


@dataclasses.dataclass(frozen=True)
class RobotStatus:
    """One status message.

    Attributes:
        utime: when it was published (µs).
        robot_utime: the robot's clock at the sample (µs).
        position, velocity: the joints' reading (N,).
        applied_torque: what the actuators apply (N,).
        commanded_torque: the command being applied (N,).
        mode: the robot's mode.
        command_success_rate: the share of the last 100 periods answered in time.
    """

    utime: int
    robot_utime: int
    position: np.ndarray
    velocity: np.ndarray
    applied_torque: np.ndarray
    commanded_torque: np.ndarray
    mode: RobotMode
    command_success_rate: float

    @property
    def state(self) -> np.ndarray:
        """[q; v] (2N,)."""
        return np.concatenate([self.position, self.velocity])


def encode_status(status: RobotStatus) -> bytes:
    """The lcmt_panda_status bytes of ``status``."""
    message = lcmt_panda_status()
    size = status.position.size
    message.utime, message.robot_utime = int(status.utime), int(status.robot_utime)
    message.num_joints = size
    message.joint_position = status.position.tolist()
    message.joint_velocity = status.velocity.tolist()
    message.joint_torque = status.applied_torque.tolist()
    message.joint_torque_desired = status.commanded_torque.tolist()
    for name in _UNUSED_STATUS_ARRAYS:
        setattr(message, name, [0.0] * size)
    message.control_mode = _TORQUE_MODE
    message.robot_mode = int(status.mode)
    message.control_command_success_rate = float(status.command_success_rate)
    return message.encode()


def decode_status(data: bytes, size: int) -> RobotStatus:
    """The status in ``data``, checked for a robot of ``size`` joints.

    Raises:
        WireError: not a status, another joint count, not torque mode, a robot mode
            drake-sdre does not know, non-finite joint values or a success rate outside
            [0, 1]; the message says which.
    """
    try:
        message = lcmt_panda_status.decode(data)
    except _UNDECODABLE:
        raise WireError(f"a status message that does not decode ({len(data)} bytes)") from None
    if message.num_joints != size:
        raise WireError(f"a status with {message.num_joints} joints; the controller's model "
                        f"has {size}")
    if message.control_mode != _TORQUE_MODE:
        raise WireError(f"a status in control mode {message.control_mode}; the controller "
                        f"commands torque (mode {_TORQUE_MODE})")
    try:
        mode = RobotMode(message.robot_mode)
    except ValueError:
        raise WireError(f"a status in robot mode {message.robot_mode}, which drake-sdre does "
                        "not know") from None
    arrays = {}
    for name in ("joint_position", "joint_velocity", "joint_torque", "joint_torque_desired"):
        values = np.asarray(getattr(message, name), dtype=float)
        if not np.all(np.isfinite(values)):
            raise WireError(f"a status at robot time {message.robot_utime} us with non-finite "
                            f"{name} {values.tolist()}")
        arrays[name] = values
    rate = message.control_command_success_rate
    if not 0.0 <= rate <= 1.0:  # NaN too
        raise WireError(f"a status at robot time {message.robot_utime} us with command "
                        f"success rate {rate}, outside [0, 1]")
    return RobotStatus(message.utime, message.robot_utime, arrays["joint_position"],
                       arrays["joint_velocity"], arrays["joint_torque"],
                       arrays["joint_torque_desired"], mode,
                       message.control_command_success_rate)


def encode_command(robot_utime: int, torque: np.ndarray) -> bytes:
    """The lcmt_panda_command bytes answering the status of ``robot_utime`` with ``torque``."""
    message = lcmt_panda_command()
    message.utime = int(robot_utime)
    message.control_mode_expected = _TORQUE_MODE
    message.num_joint_position = message.num_joint_velocity = 0
    message.num_joint_torque = torque.size
    message.joint_torque = np.asarray(torque, dtype=float).tolist()
    return message.encode()


def decode_command(data: bytes, size: int) -> tuple[int, np.ndarray]:
    """(the robot_utime it answers, the torque (N,)) of a command, checked.

    Raises:
        WireError: not a command, not torque mode, another joint count, or non-finite
            torque; the message says which.
    """
    try:
        message = lcmt_panda_command.decode(data)
    except _UNDECODABLE:
        raise WireError(f"a command message that does not decode ({len(data)} bytes)"
                        ) from None
    if message.control_mode_expected != _TORQUE_MODE:
        raise WireError(f"a command in control mode {message.control_mode_expected}; the "
                        f"robot takes torque (mode {_TORQUE_MODE})")
    torque = np.asarray(message.joint_torque, dtype=float)
    if torque.size != size:
        raise WireError(f"a command with {torque.size} torques for a robot of {size} joints")
    if not np.all(np.isfinite(torque)):
        raise WireError(f"a command with non-finite torque {torque.tolist()}")
    return message.utime, torque
