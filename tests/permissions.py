"""Ways to run a command that meets the file system's refusals, for the fault tests."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys


def honouring_permissions() -> list[str] | None:
    """A command prefix under which a process honours permission bits, or None.

    Any user but root does; root does without CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH,
    which ``setpriv`` drops. None where neither is to be had.
    """
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        return None
    prefix = [setpriv, "--bounding-set=-dac_override,-dac_read_search"]
    probe = subprocess.run([*prefix, sys.executable, "-c", "pass"], capture_output=True)
    return prefix if probe.returncode == 0 else None


def in_a_read_only_mount(folder: str) -> list[str] | None:
    """A command prefix that runs the command in a private mount namespace with ``folder``
    (existing) a read-only tmpfs, or None where mounting is not allowed."""
    unshare = shutil.which("unshare")
    if unshare is None:
        return None
    prefix = [unshare, "--mount", "sh", "-c",
              f'mount -t tmpfs -o ro,size=1m tmpfs "{folder}" && exec "$@"', "sh"]
    probe = subprocess.run([*prefix, "true"], capture_output=True)
    return prefix if probe.returncode == 0 else None
