"""Meshes in the formats Drake's consumers read, converted once into a cache.

Drake's Meshcat draws OBJ, glTF and DAE meshes only (an STL visual is not drawn), and its
proximity geometry reads OBJ, VTK and glTF only. Robot descriptions ship STL and DAE; the
well-kept ``trimesh`` library converts them to OBJ, kept in
``$XDG_CACHE_HOME/drake-sdre/meshes`` (``~/.cache`` by default) under the hash of the
source file's bytes, so a mesh is converted once per machine and a changed file is
converted again.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from drake_sdre.errors import ModelError
from drake_sdre.user_cache import user_cache_folder

__all__ = [
    "MESHCAT_SUFFIXES",
    "PROXIMITY_SUFFIXES",
    "as_obj",
    "cache_folder",
]

MESHCAT_SUFFIXES = (".obj", ".gltf", ".glb", ".dae")  # what Drake's Meshcat draws
PROXIMITY_SUFFIXES = (".obj", ".vtk", ".gltf")  # what Drake's collision geometry reads


def cache_folder() -> Path:
    """The folder converted meshes are kept in."""
    return user_cache_folder("meshes")


def as_obj(path: Path) -> Path:
    """The mesh at ``path`` as an OBJ file in the cache (converted on first use).

    Raises:
        ModelError: the file cannot be read as a triangle mesh.
    """
    import trimesh

    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:20]
    target = cache_folder() / f"{path.stem}-{digest}.obj"
    if target.is_file():
        return target
    try:
        mesh = trimesh.load(path, force="mesh")
        text = trimesh.exchange.obj.export_obj(mesh, include_texture=False)
    except Exception as error:  # trimesh raises many types for files it cannot read
        raise ModelError(f"mesh {path} cannot be converted to OBJ: "
                         f"{str(error).splitlines()[0] if str(error) else type(error).__name__}"
                         ) from None
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=target.parent, suffix=".tmp",
                                     delete=False) as handle:
        handle.write(text)
    os.replace(handle.name, target)  # atomic: a concurrent reader sees all or nothing
    return target
