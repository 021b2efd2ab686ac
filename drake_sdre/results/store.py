"""The results store: a run's folder on disk, written whole or not at all, and its readers.

A run's folder holds summary.json (docs/method.md §12), history.npz (every trial's logs,
``TrialHistory.load``) and the plots; they are written into a staging folder and renamed
into place, summary.json last, so a folder is finished exactly when its summary.json exists
and both files load (``stored_run_problem``). A command holds an OS-level lock on its
output folder while it runs (``output_lock``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import signal
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from drake_sdre.core.errors import ScenarioError, StoreError, error_detail
from drake_sdre.experiments.settings import Scenario
from drake_sdre.experiments.trials import KeptLogs, TrialHistory

__all__ = [
    "atomic_write",
    "check_free_space",
    "is_finished",
    "leftover_staging",
    "output_lock",
    "prepare_output_folder",
    "read_failure",
    "read_summary",
    "read_sweep_plan",
    "store_failure",
    "store_run",
    "stored_failures",
    "stored_run_problem",
    "summary",
    "write_results",
]


def atomic_write(path: Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through a temporary file and a rename; a write that fails
    or is interrupted leaves neither (``path`` as it was). The file and then its folder are
    flushed to the disk (fsync) before the call returns: what it wrote survives a crash
    or a power cut, and no deferred write-back lands later, in a robot's trial."""
    temporary = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with temporary.open("wb") as sink:
            sink.write(data)
            sink.flush()
            os.fsync(sink.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)  # the rename itself on the disk
    finally:
        os.close(folder)


def is_finished(folder: Path) -> bool:
    """Whether ``folder`` holds a finished run (its summary.json exists; whether it loads
    is ``stored_run_problem``'s question)."""
    return (folder / "summary.json").is_file()


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise StoreError(f"{path}: does not load ({error_detail(error)})") from None


def read_summary(folder: str | Path) -> dict:
    """The summary.json of the run in ``folder`` (a path or its text).

    Raises:
        StoreError: it is missing, does not parse, or holds no list of trial records.
    """
    path = Path(folder) / "summary.json"
    document = _read_json(path)
    trials = document.get("trials") if isinstance(document, dict) else None
    if not (isinstance(trials, list)
            and all(isinstance(trial, dict) and "status" in trial for trial in trials)):
        raise StoreError(f"{path}: not a drake-sdre summary (no list of trial records)")
    return document


def read_failure(folder: Path) -> str | None:
    """The reason recorded in ``folder``'s failed.json, None where there is none.

    Raises:
        StoreError: failed.json does not load or holds no reason.
    """
    path = folder / "failed.json"
    if not path.is_file():
        return None
    document = _read_json(path)
    if not (isinstance(document, dict) and isinstance(document.get("reason"), str)):
        raise StoreError(f"{path}: not a drake-sdre failure record (no reason)")
    return document["reason"]


def read_sweep_plan(out: Path) -> dict:
    """OUT/sweep.json: the sweep's scenario, fixed overrides and points.

    Raises:
        StoreError: it does not load, or lists no points.
    """
    path = out / "sweep.json"
    document = _read_json(path)
    if not (isinstance(document, dict) and isinstance(document.get("points"), list)):
        raise StoreError(f"{path}: not a drake-sdre sweep plan (no list of points)")
    return document


def stored_run_problem(folder: Path) -> str | None:
    """Why ``folder`` does not hold a finished run that loads, None where it does: its
    summary.json loads (``read_summary``), its history.npz opens as an archive whose
    records are the summary's trials."""
    try:
        trials = read_summary(folder)["trials"]
    except StoreError as error:
        return str(error)
    path = folder / "history.npz"
    try:
        with np.load(path) as archive:
            records = json.loads(str(archive["records"]))
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as error:
        return f"{path}: does not load ({error_detail(error)})"
    if [record.get("trial") for record in records] != [trial.get("trial") for trial in trials]:
        return f"{path}: its trials are not summary.json's"
    return None


def stored_failures(out: Path) -> list[str]:
    """One line per failure stored under ``out``: a trial of a run (or of a series' run, or
    of a sweep's point) whose status is not "ok", a sweep's failed or missing point; each
    names where its record is. Empty where everything finished."""
    out = Path(out)
    if (out / "sweep.json").is_file():
        points = [point["point_id"] for point in read_sweep_plan(out)["points"]]
        folders = [(f"point {point}", out / point) for point in points]
    elif (out / "summary.json").is_file():
        folders = [("", out)]
    else:
        folders = [(f"run {folder.name}", folder) for folder in sorted(out.iterdir())
                   if (folder / "summary.json").is_file()]
    failures = []
    for label, folder in folders:
        prefix = f"{label}, " if label else ""
        reason = read_failure(folder)
        if reason is not None:
            failures.append(f"{label} failed: {reason} (record: {folder / 'failed.json'})")
            continue
        if not is_finished(folder):
            failures.append(f"{label} did not run (no {folder / 'summary.json'})")
            continue
        for trial in read_summary(folder)["trials"]:
            if trial["status"] != "ok":
                failures.append(f"{prefix}trial {trial.get('trial')}: {trial['status']} "
                                f"(record: {folder / 'summary.json'})")
    return failures


_LOCK_NAME = ".drake-sdre.lock"
_HELD_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}  # held while the store changes


@contextlib.contextmanager
def output_lock(folder: Path) -> Iterator[None]:
    """Holds an OS-level lock on the output ``folder`` while the block runs: flock on its
    .drake-sdre.lock, which dies with the process (a killed command leaves no stale lock)
    and is removed when the block ends.

    Raises:
        ScenarioError: another process holds it; the message names its pid.
    """
    path = Path(folder) / _LOCK_NAME
    held = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)  # no lock file left half-made
    try:
        descriptor = _acquire(path, folder)
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, f"{os.getpid()}\n".encode(), 0)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
    try:
        yield
    finally:
        # still locked: a process that opened it sees it gone and retries; a folder that
        # turned read-only keeps it, unlocked (the lock is the flock, not the file)
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(descriptor)


def _acquire(path: Path, folder: Path) -> int:
    """The descriptor of ``path``, flock-ed, and still the file at ``path``."""
    while True:
        descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(descriptor, 32, 0).decode(errors="replace").strip() or "?"
            os.close(descriptor)
            raise ScenarioError(f"{folder} is in use by another drake-sdre command (process "
                                f"{holder}); wait for it to end or choose another --out"
                                ) from None
        try:
            current = os.stat(path).st_ino
        except FileNotFoundError:
            current = None
        if current == os.fstat(descriptor).st_ino:
            return descriptor
        os.close(descriptor)  # its holder removed it as we opened it: take the new one


def leftover_staging(folder: Path) -> list[str]:
    """The staging folders a failed ``write_results`` could not remove under ``folder`` (a
    folder that turned read-only while the run wrote), as paths relative to it."""
    with contextlib.suppress(OSError):
        return sorted(str(path.relative_to(folder))
                      for path in Path(folder).glob("**/.incoming-*"))
    return []


def check_free_space(folder: Path, needed_bytes: int) -> None:
    """Refuses a run whose results will not fit in the file system that holds ``folder``
    (or its nearest existing parent, before it is made).

    Raises:
        ScenarioError: the file system is mounted read-only, or fewer than
            ``needed_bytes`` are free there.
    """
    existing = Path(folder).absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if os.statvfs(existing).f_flag & os.ST_RDONLY:
        raise ScenarioError(f"cannot write results to {folder}: {existing} is on a "
                            "read-only file system; choose another --out")
    free = shutil.disk_usage(existing).free
    if free < needed_bytes:
        raise ScenarioError(f"{folder} has {free / 1e6:.0f} MB free and the run's results "
                            f"need up to {needed_bytes / 1e6:.0f} MB; free some space or "
                            "choose another --out")


def summary(scenario: Scenario, history: TrialHistory) -> dict:
    """The summary.json content of docs/method.md §12."""
    return {"scenario": scenario.name, "config": scenario.as_config(),
            "trials": [record.as_summary() for record in history.records]}


def store_run(folder: Path, document: dict, history: bytes) -> None:
    """Writes history.npz, then summary.json (``document``), each atomically; clears a
    failure recorded before."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "failed.json").unlink(missing_ok=True)
    atomic_write(folder / "history.npz", history)
    atomic_write(folder / "summary.json",
                 (json.dumps(document, indent=2, allow_nan=False) + "\n").encode())


def store_failure(folder: Path, reason: str) -> None:
    """Records that the run of ``folder`` failed, with its one-line reason."""
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write(folder / "failed.json", (json.dumps({"reason": reason}) + "\n").encode())


def prepare_output_folder(directory: str | Path) -> Path:
    """Creates ``directory`` (and its parents) or checks the existing one is a writable
    folder, before anything runs.

    Raises:
        ScenarioError: it is an existing file, cannot be created, or is not writable.
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ScenarioError(f"cannot write results to {directory}: it is an existing file; "
                            "choose another --out")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ScenarioError(f"cannot create the output folder {directory}: "
                            f"{error.strerror or error}; choose another --out") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise ScenarioError(f"the output folder {directory} is not writable; choose another "
                            "--out")
    return directory


def write_results(directory: str | Path, scenario: Scenario, history: TrialHistory,
                  html: bool = False, kept: KeptLogs = KeptLogs.ALL,
                  extra_files: Callable[[Path], None] | None = None) -> Path:
    """Stores a run (summary.json, history.npz) with its plots and (``html``)
    animation.html; ``extra_files(folder)`` writes more files beside them (the wire's loop
    timing), published with the rest.

    ``kept`` chooses whose logs history.npz keeps (``TrialHistory.save``); the plots and
    the animation are made from the whole history first. Everything is written into a
    staging folder inside ``directory`` first and moved into place at the end with the
    signals held (summary.json last), so the folder holds either the run before, finished
    and untouched, or this one, finished: an interruption or a failed write (a full disk)
    leaves the run before as it was and removes what this call wrote (all but the empty
    staging folder, where ``directory`` turned read-only meanwhile: ``leftover_staging``).

    Returns:
        ``directory``.

    Raises:
        OSError: a write failed (no space, a quota, a folder that turned read-only).
    """
    import io
    import tempfile
    from concurrent.futures import ThreadPoolExecutor

    from drake_sdre.model.dynamics import ManipulatorModel
    from drake_sdre.results import plots

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)  # checked before the trials, if by the CLI
    staging = Path(tempfile.mkdtemp(prefix=".incoming-", dir=directory))
    # history.npz is compressed while the plots are drawn (zlib releases the GIL; the
    # history is only read meanwhile)
    buffer = io.BytesIO()
    compressor = ThreadPoolExecutor(max_workers=1)
    compressed = compressor.submit(history.save, buffer, kept)
    try:
        model = ManipulatorModel.from_file(scenario.model.source(), robot=scenario.model.robot,
                                           end_effector=scenario.model.end_effector)
        plots.write_trial_plots(staging, history, scenario.name, model)
        if html:
            from drake_sdre.results.animation import TrialAnimator

            TrialAnimator(scenario.model.source(), robot=scenario.model.robot,
                          end_effector=scenario.model.end_effector).write_html(
                staging / "animation.html", history)
        if extra_files is not None:
            extra_files(staging)
        compressed.result()
        (staging / "history.npz").write_bytes(buffer.getvalue())
        (staging / "summary.json").write_text(
            json.dumps(summary(scenario, history), indent=2, allow_nan=False) + "\n")
        _publish(staging, directory)
    finally:
        compressed.cancel()
        compressor.shutdown(wait=True)  # a running save ends before the clean-up
        shutil.rmtree(staging, ignore_errors=True)
    return directory


def _publish(staging: Path, directory: Path) -> None:
    """Moves the staged files into ``directory`` (renames within one file system), the
    earlier run's summary.json removed first and the new one moved last; the signals wait
    until it is done, so no interruption leaves the two runs mixed."""
    held = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)
    try:
        (directory / "failed.json").unlink(missing_ok=True)
        (directory / "summary.json").unlink(missing_ok=True)
        for path in sorted(staging.iterdir(), key=lambda path: path.name == "summary.json"):
            os.replace(path, directory / path.name)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
