"""A network namespace of the test's own, for the processes that talk LCM over UDP.

Inside it only the loopback interface is up, with the multicast routes on it, so every
packet the two processes send stays on this machine and inside the namespace; the
namespace is deleted when the block ends.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import uuid
from collections.abc import Iterator

import pytest


def _ip(*arguments: str) -> None:
    subprocess.run(["ip", *arguments], check=True, capture_output=True, timeout=30)


@contextlib.contextmanager
def private_network() -> Iterator[list[str]]:
    """Yields the command prefix that runs a command inside a fresh namespace.

    Skips the test where namespaces cannot be made (not root, no ``ip``), except under CI,
    where that fails it.
    """
    if shutil.which("ip") is None or os.geteuid() != 0:
        message = "network namespaces need root and iproute2's ip"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    name = f"drake-sdre-{uuid.uuid4().hex[:8]}"
    _ip("netns", "add", name)
    try:
        _ip("netns", "exec", name, "ip", "link", "set", "lo", "up")
        _ip("netns", "exec", name, "ip", "route", "add", "224.0.0.0/4", "dev", "lo")
        yield ["ip", "netns", "exec", name]
    finally:
        subprocess.run(["ip", "netns", "delete", name], capture_output=True, timeout=30)
