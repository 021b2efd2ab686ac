"""The per-user cache of drake-sdre: ``$XDG_CACHE_HOME/drake-sdre`` (``~/.cache`` by
default), one subfolder per kind of cached file (converted meshes, compiled kernels).

A cache never fails a run: where that folder cannot be written (a read-only home, a
container), a folder of this user's in the temporary directory stands in for the rest of
the process, said once.
"""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

__all__ = ["user_cache_folder"]

_LOGGER = logging.getLogger(__name__)
_CHOSEN: dict[Path, Path] = {}  # the wanted folder -> the folder that was written


def user_cache_folder(kind: str) -> Path:
    """The folder that holds cached files of ``kind``, created and writable.

    Raises:
        OSError: neither the user's cache nor the temporary directory can be written.
    """
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    wanted = Path(base) / "drake-sdre" / kind
    if wanted in _CHOSEN:
        return _CHOSEN[wanted]
    try:
        _check_writable(wanted)
        chosen = wanted
    except OSError as error:
        chosen = _temporary_folder(kind)
        _LOGGER.warning("the cache folder %s cannot be written (%s); this run caches in %s",
                        wanted, error.strerror or error, chosen)
    _CHOSEN[wanted] = chosen
    return chosen


def _check_writable(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=folder):
        pass


def _temporary_folder(kind: str) -> Path:
    """``drake-sdre-UID/KIND`` in the temporary directory (a new one where another user
    holds that name)."""
    mine = Path(tempfile.gettempdir()) / f"drake-sdre-{os.getuid()}"
    mine.mkdir(mode=0o700, exist_ok=True)
    if mine.stat().st_uid != os.getuid():
        mine = Path(tempfile.mkdtemp(prefix="drake-sdre-"))
    folder = mine / kind
    _check_writable(folder)
    return folder
