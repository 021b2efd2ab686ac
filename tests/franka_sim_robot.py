"""franka-sim, a Franka robot on its own network protocol over MuJoCo, for the tests: run
in a network namespace of the test's own (only its loopback up), from its own virtual
environment (franka-sim pins numpy 1.26 and mujoco < 3.3; ``make`` builds it in
.venv-franka-sim), on the physics model of tests/franka_sim_model.py.

Skips the test where that environment or namespaces are missing, except under CI, where
that fails it.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.network_namespace import private_network

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(os.environ.get("FRANKA_SIM_VENV", ROOT / ".venv-franka-sim"))
SERVER = VENV / "bin" / "run-franka-sim-server"
READY = "Server ready for new client connection"
START_TIMEOUT = 60.0  # s for the server to compile its model and listen


@dataclass
class FrankaSim:
    """A running franka-sim: the command prefix into its namespace, its log."""

    prefix: list[str]
    log: Path
    process: subprocess.Popen

    @property
    def url(self) -> str:
        """The robot URL for ``drake-sdre serve --robot`` (no PREEMPT_RT here)."""
        return "franka://127.0.0.1?realtime=ignore"

    def text(self) -> str:
        """The server's log so far."""
        return self.log.read_text(errors="replace")

    def run(self, arguments: list[str], **options) -> subprocess.CompletedProcess:
        """Runs a command in the robot's namespace."""
        return subprocess.run([*self.prefix, *arguments], **options)

    def popen(self, arguments: list[str], **options) -> subprocess.Popen:
        """Starts a command in the robot's namespace."""
        return subprocess.Popen([*self.prefix, *arguments], **options)


def _require(condition: bool, message: str) -> None:
    if not condition:
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


@contextlib.contextmanager
def franka_sim(folder: Path, enforce: bool = True) -> Iterator[FrankaSim]:
    """A franka-sim FR3 (no gripper; ``enforce``: communication constraints enforced, 20
    lost commands in a row stop a motion) in a namespace of its own, stopped after."""
    _require(SERVER.is_file(), f"franka-sim is not installed in {VENV} (make "
                               ".venv-franka-sim/.installed)")
    model = folder / "fr3_physics.xml"
    subprocess.run([str(VENV / "bin" / "python"), str(ROOT / "tests" / "franka_sim_model.py"),
                    str(model)], check=True, timeout=120)
    with private_network() as prefix:
        log = folder / "franka_sim.log"
        flags = ["--enforce-comm-constraints"] if enforce else ["--no-enforce-comm-constraints"]
        with log.open("w") as sink:
            process = subprocess.Popen(
                [*prefix, str(SERVER), "--no-gripper", *flags],
                stdout=sink, stderr=subprocess.STDOUT,
                env={**os.environ, "FR3_MJCF": str(model), "PYTHONUNBUFFERED": "1"})
        robot = FrankaSim(prefix, log, process)
        try:
            deadline = time.monotonic() + START_TIMEOUT
            while READY not in robot.text():
                if process.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"franka-sim did not start:\n{robot.text()[-2000:]}")
                time.sleep(0.1)
            yield robot
        finally:
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def drake_sdre(*arguments: str) -> list[str]:
    """The command line of this environment's drake-sdre."""
    return [sys.executable, "-m", "drake_sdre.apps.cli", *arguments]
