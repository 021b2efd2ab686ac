"""Paths of the URDF models shipped with drake-sdre (the repository's models/ folder)."""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "MODELS_DIRECTORY",
    "model_path",
]

MODELS_DIRECTORY = Path(__file__).resolve().parent.parent / "models"


def model_path(name: str) -> Path:
    """Returns the path of a shipped model, e.g. ``model_path("spherical_3dof.urdf")``.

    Args:
        name: a file name in models/.

    Raises:
        FileNotFoundError: no such model; the message lists the shipped ones.
    """
    path = MODELS_DIRECTORY / name
    if not path.is_file():
        shipped = sorted(p.name for p in MODELS_DIRECTORY.glob("*.urdf"))
        raise FileNotFoundError(f"no model {name!r} in {MODELS_DIRECTORY}; shipped: {shipped}")
    return path
