"""Stand-ins for the other end of the wire, run as scripts inside a test's namespace.

    python wire_peers.py bad-status JOINTS SECONDS [--nan]
        publishes a status of JOINTS joints (or of 3 with a NaN position) every 10 ms for
        SECONDS and prints how many commands came back;
    python wire_peers.py listen SECONDS
        prints, as JSON, the robot modes of the statuses heard in SECONDS.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pydrake.lcm import DrakeLcm

from drake_sdre.wire.messages import RobotMode, RobotStatus, decode_status, encode_status


def bad_status(joints: int, seconds: float, nan: bool) -> None:
    lcm = DrakeLcm()
    commands = []
    lcm.Subscribe("PANDA_COMMAND", commands.append)
    position = np.zeros(joints)
    if nan:
        position[0] = np.nan
    end = time.monotonic() + seconds
    k = 0
    while time.monotonic() < end:
        lcm.Publish("PANDA_STATUS", encode_status(RobotStatus(
            time.time_ns() // 1000, k * 10_000, position, np.zeros(joints), np.zeros(joints),
            np.zeros(joints), RobotMode.IDLE, 1.0)))
        k += 1
        lcm.HandleSubscriptions(10)
    print(len(commands), flush=True)


def listen(seconds: float) -> None:
    lcm = DrakeLcm()
    modes = []
    lcm.Subscribe("PANDA_STATUS", lambda data: modes.append(
        int(decode_status(data, _joints(data)).mode)))
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        lcm.HandleSubscriptions(10)
    print(json.dumps({"modes": sorted(set(modes)), "statuses": len(modes)}), flush=True)


def _joints(data: bytes) -> int:
    from drake import lcmt_panda_status

    return lcmt_panda_status.decode(data).num_joints


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    commands = parser.add_subparsers(dest="command", required=True)
    bad = commands.add_parser("bad-status")
    bad.add_argument("joints", type=int)
    bad.add_argument("seconds", type=float)
    bad.add_argument("--nan", action="store_true")
    heard = commands.add_parser("listen")
    heard.add_argument("seconds", type=float)
    arguments = parser.parse_args()
    if arguments.command == "bad-status":
        bad_status(arguments.joints, arguments.seconds, arguments.nan)
    else:
        listen(arguments.seconds)
