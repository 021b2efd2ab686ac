"""The signal dispositions a test's child process starts with."""

from __future__ import annotations

import signal


def with_ctrl_c() -> None:
    """A ``preexec_fn``: SIGINT at its default in the child, so that Python turns it into
    KeyboardInterrupt there even where the test runs with SIGINT ignored (a shell's
    background job, ``nohup``), which a child would otherwise inherit and keep."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
