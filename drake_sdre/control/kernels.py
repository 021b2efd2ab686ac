"""Which path computes a controller evaluation: numba's compiled kernels or NumPy.

The kernels (drake_sdre.control.riccati_kernels, drake_sdre.model.tree_kernels) take
some twenty seconds to compile; numba keeps the result on disk, so a machine compiles them once.
``DRAKE_SDRE_KERNELS`` chooses:

- ``auto`` (or unset): the kernels where this machine has compiled them already, NumPy
  otherwise, while a background process compiles them for the next run (a first run is
  not kept waiting);
- ``numba``: the kernels, compiled here and now if they are not yet;
- ``numpy``: NumPy only (the reference the kernels are tested against, to 1e-12).

The choice is made once per process, at its first evaluation, and written back to the
variable, so the worker processes of a sweep compute on the same path as their parent
and a run's numbers never depend on when a compilation finished. ``drake-sdre kernels``
compiles them in the foreground (installation scripts call it).

Usage:
    python -m drake_sdre.control.kernels   # compile now, print the time it took
"""

from __future__ import annotations

import contextlib
import enum
import hashlib
import logging
import os
import platform
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from drake_sdre.core import _numba
from drake_sdre.core.user_cache import user_cache_folder

__all__ = [
    "KERNELS_VARIABLE",
    "KernelPath",
    "compile_kernels",
    "kernel_path",
    "kernels_ready",
    "marker_folder",
    "path_override",
]

KERNELS_VARIABLE = "DRAKE_SDRE_KERNELS"
_LOGGER = logging.getLogger(__name__)
_LOCK_LIFETIME_S = 600.0  # a warm-up older than this is taken for dead


class KernelPath(enum.StrEnum):
    """The path of a controller evaluation."""

    NUMBA = "numba"
    NUMPY = "numpy"


_decided: KernelPath | None = None


def marker_folder() -> Path:
    """Where the markers of compiled kernels are kept."""
    return user_cache_folder("kernels")


def _processor() -> str:
    """The CPU's model name (numba's machine code is compiled for it)."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line
    return platform.processor()


def _build_key() -> str:
    """What numba's own cache is keyed by: the kernels' source files (path, time, size),
    numba's and Python's versions and the CPU."""
    from drake_sdre.control import riccati_kernels
    from drake_sdre.model import tree_kernels

    parts = [_numba.version(), sys.version, platform.machine(), _processor()]
    for module in (riccati_kernels, tree_kernels):
        source = Path(module.__file__).resolve()
        stat = source.stat()
        parts += [str(source), str(stat.st_mtime_ns), str(stat.st_size)]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def _marker(suffix: str) -> Path:
    return marker_folder() / f"{_build_key()}.{suffix}"


def kernels_ready() -> bool:
    """True where numba is installed and this machine has compiled the current kernels."""
    return _numba.available() and _marker("ready").exists()


def _warm_up_in_background() -> None:
    """Starts ``python -m drake_sdre.control.kernels`` detached, unless one is running or failed."""
    if _marker("failed").exists():
        _LOGGER.warning("the compiled kernels failed to build on this machine (%s); "
                        "the NumPy path runs. drake-sdre kernels retries and says why",
                        _marker("failed"))
        return
    lock = _marker("lock")
    with contextlib.suppress(FileNotFoundError):
        if time.time() - lock.stat().st_mtime < _LOCK_LIFETIME_S:
            return  # another process is compiling them
        lock.unlink()
    lock.parent.mkdir(parents=True, exist_ok=True)
    try:
        lock.touch(exist_ok=False)
    except FileExistsError:
        return
    environment = {**os.environ, KERNELS_VARIABLE: str(KernelPath.NUMBA)}
    subprocess.Popen([sys.executable, "-m", "drake_sdre.control.kernels", "--lock", str(lock)],
                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, env=environment, start_new_session=True)


def _decide() -> KernelPath:
    choice = os.environ.get(KERNELS_VARIABLE, "auto").strip().lower() or "auto"
    if choice not in ("auto", *KernelPath):
        raise ValueError(f"{KERNELS_VARIABLE} must be auto, numba or numpy, got {choice!r}")
    if choice == KernelPath.NUMPY:
        return KernelPath.NUMPY
    if not _numba.available():
        if choice == KernelPath.NUMBA:
            _LOGGER.warning("%s=numba but numba is not installed; the NumPy path runs",
                            KERNELS_VARIABLE)
        return KernelPath.NUMPY
    if choice == KernelPath.NUMBA or kernels_ready():
        return KernelPath.NUMBA if _loadable() else KernelPath.NUMPY
    _warm_up_in_background()
    return KernelPath.NUMPY


def _loadable() -> bool:
    """Whether this numba can hold the kernels (they use its binding of LAPACK's dgeev)."""
    from drake_sdre.control import riccati_kernels
    from drake_sdre.model import tree_kernels

    try:
        riccati_kernels.load()
        tree_kernels.load()
    except (ImportError, AttributeError) as error:
        _LOGGER.warning("the compiled kernels do not load with numba %s (%s); the NumPy "
                        "path runs", _numba.version(), error)
        return False
    return True


def kernel_path() -> KernelPath:
    """The path of this process's evaluations (decided at the first call, see above)."""
    global _decided
    if _decided is None:
        _decided = _decide()
        os.environ[KERNELS_VARIABLE] = str(_decided)
    return _decided


@contextlib.contextmanager
def path_override(path: KernelPath | str) -> Iterator[None]:
    """Runs the evaluations inside the ``with`` block on ``path`` (for tests and the bench).

    Raises:
        ValueError: an unknown path, or numba where it is not installed.
    """
    global _decided
    path = KernelPath(path)
    if path is KernelPath.NUMBA and not _numba.available():
        raise ValueError("the numba path needs numba, which is not installed")
    previous, _decided = _decided, path
    try:
        yield
    finally:
        _decided = previous


def compile_kernels() -> float:
    """Compiles the kernels (or loads them from numba's cache) and marks them ready; returns
    the seconds it took. ``compiled_gains`` gives the kernels the same types whatever its
    caller passes, so this one call compiles everything an evaluation runs.

    Raises:
        RuntimeError: numba is not installed.
    """
    if not _numba.available():
        raise RuntimeError("numba is not installed: the NumPy path runs")
    import numpy as np

    from drake_sdre.control import riccati_kernels
    from drake_sdre.model.dynamics import ManipulatorModel

    start = time.perf_counter()
    # The tree kernels compile in the model's check against its plant.
    if ManipulatorModel.from_file("vp_pendulum.urdf").compiled_tree() is None:
        raise RuntimeError("the tree kernels' M and C disagree with the plant's")
    weight = np.diag([1.0, 1.0, 2.0, 2.0])
    weight.setflags(write=False)  # as SDDREParameters holds Q and F
    arguments = (2.0 * np.eye(2), np.zeros((2, 2)), 0.1 * np.eye(2), np.eye(2), weight,
                 weight, np.eye(2), 0.5, 0.5)
    gains, *_ = riccati_kernels.compiled_gains(*arguments)
    _, modes = riccati_kernels.warm_gains(*arguments, gains[-1])  # the warm start's first
    riccati_kernels.warm_gains(*arguments, gains[-1], modes)  # and its next samples
    top = (1.0, np.ones(2), np.ones(2))
    riccati_kernels.scaling_rate_terms(np.eye(2), np.eye(2), np.eye(2), top, np.ones(2),
                                       np.ones(2), 1.2, 1.1, 1.5, 0.1, 0.1, 0.0, True)
    riccati_kernels.filtered_dynamics(np.eye(2), np.ones(5), 5e-3, np.eye(2), top, np.ones(4),
                                      1.2, 1.1, 1.5, 0.1, 0.1, 0.0, True, 2.2)
    elapsed = time.perf_counter() - start
    marker = _marker("ready")
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(f"compiled in {elapsed:.1f} s\n")
    with contextlib.suppress(FileNotFoundError):
        _marker("failed").unlink()
    return elapsed


def _main(arguments: list[str]) -> int:
    lock = Path(arguments[arguments.index("--lock") + 1]) if "--lock" in arguments else None
    try:
        elapsed = compile_kernels()
    except Exception as error:  # recorded for the next process to report
        if _numba.available():
            _marker("failed").write_text(f"{type(error).__name__}: {error}\n")
        print(f"drake-sdre: the kernels did not compile: {error}", file=sys.stderr)
        return 1
    finally:
        if lock is not None:
            with contextlib.suppress(FileNotFoundError):
                lock.unlink()
    print(f"drake-sdre: kernels compiled and cached in {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
