"""The signal dispositions a test's child process starts with, and what an interrupted
run leaves."""

from __future__ import annotations

import signal
from pathlib import Path


def with_ctrl_c() -> None:
    """A ``preexec_fn``: SIGINT at its default in the child, so that Python turns it into
    KeyboardInterrupt there even where the test runs with SIGINT ignored (a shell's
    background job, ``nohup``), which a child would otherwise inherit and keep."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def assert_keeps_the_finished_trials(out: Path, stderr: str, at_least: int = 0) -> None:
    """The interrupted run's folder holds its finished trials' store alone (``at_least``
    of them), and the line says how many."""
    kept = len(list((out / ".run").glob("trial-*.npz")))
    assert kept >= at_least, stderr
    assert sorted(path.name for path in out.iterdir()) == ([".run"] if kept else [])
    line = stderr.strip().splitlines()[-1]
    assert line.endswith(f"{out} keeps the {kept} finished trial{'s' if kept > 1 else ''}; "
                         "--resume carries on" if kept else
                         f"no trial finished; {out} is as it was"), stderr
