"""numba for the compiled kernels, imported only when they are used.

``@compiled`` marks a kernel and leaves it plain Python; ``compile_marked`` replaces the
marked functions of a module by numba dispatchers (nopython mode, cached on disk: beside the
module, or under NUMBA_CACHE_DIR where the package's folder is not writable), which compile
on their first call. drake_sdre.control.kernels decides whether they run at all, so a process on the
NumPy path never imports numba.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from importlib import metadata

__all__ = ["available", "call", "compile_function", "compile_marked", "compiled",
           "raise_signalled", "version"]

_MARK = "__drake_sdre_kernel__"


def available() -> bool:
    """True where numba is installed."""
    return importlib.util.find_spec("numba") is not None


def version() -> str:
    """numba's version."""
    return metadata.version("numba")


def compiled(function: Callable) -> Callable:
    """Marks ``function`` as a kernel (it stays plain Python until ``compile_marked``)."""
    setattr(function, _MARK, True)
    return function


def compile_marked(namespace: dict) -> None:
    """Replaces every marked function in ``namespace`` (a module's globals) by its numba
    dispatcher; kernels call each other through these globals."""
    for name, value in list(namespace.items()):
        if getattr(value, _MARK, False):
            namespace[name] = compile_function(value)


def compile_function(function: Callable) -> Callable:
    """``function``'s numba dispatcher (nopython mode, cached on disk)."""
    import numba

    return numba.njit(cache=True)(function)


def call(kernel: Callable, *arguments):
    """``kernel(*arguments)``, a signal's exception raised as itself: numba reports a
    KeyboardInterrupt (Ctrl-C, or SIGTERM/SIGHUP raised like it) that a signal handler
    raised while it boxed a kernel's results as a SystemError chained to it."""
    try:
        return kernel(*arguments)
    except SystemError as error:
        raise_signalled(error)
        raise


def raise_signalled(error: SystemError) -> None:
    """Raises the KeyboardInterrupt (or SystemExit) in ``error``'s chain of causes, if any."""
    cause = error.__cause__ or error.__context__
    while cause is not None:
        if not isinstance(cause, Exception):
            raise cause.with_traceback(None) from None
        cause = cause.__cause__ or cause.__context__
