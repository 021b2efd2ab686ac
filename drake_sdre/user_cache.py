"""The per-user cache of drake-sdre: ``$XDG_CACHE_HOME/drake-sdre`` (``~/.cache`` by
default), one subfolder per kind of cached file (converted meshes, compiled kernels)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["user_cache_folder"]


def user_cache_folder(kind: str) -> Path:
    """The folder that holds cached files of ``kind`` (not created here)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "drake-sdre" / kind
