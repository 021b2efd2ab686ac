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
import struct
import tempfile
from pathlib import Path

from drake_sdre.errors import MeshError
from drake_sdre.user_cache import user_cache_folder

__all__ = [
    "MESHCAT_SUFFIXES",
    "PROXIMITY_SUFFIXES",
    "as_obj",
    "cache_folder",
]

MESHCAT_SUFFIXES = (".obj", ".gltf", ".glb", ".dae")  # what Drake's Meshcat draws
PROXIMITY_SUFFIXES = (".obj", ".vtk", ".gltf")  # what Drake's collision geometry reads
_STL_HEADER, _STL_TRIANGLE = 84, 50  # a binary STL: 80 bytes, a count, 50 bytes a triangle


def cache_folder() -> Path:
    """The folder converted meshes are kept in."""
    return user_cache_folder("meshes")


def as_obj(path: Path) -> Path:
    """The mesh at ``path`` as an OBJ file in the cache (converted on first use).

    Raises:
        MeshError: the file cannot be read as a triangle mesh (its ``problem`` says what
            is wrong with it).
    """
    import trimesh

    try:
        data = path.read_bytes()
    except OSError as error:
        raise MeshError(path, f"it cannot be read ({error.strerror or error})") from None
    digest = hashlib.sha256(data).hexdigest()[:20]
    target = cache_folder() / f"{path.stem}-{digest}.obj"
    if target.is_file():
        return target
    problem = _stl_problem(data) if path.suffix.lower() == ".stl" else None
    if problem is None:
        try:
            mesh = trimesh.load(path, force="mesh")
            if len(mesh.faces) == 0:
                problem = "it holds no triangles"
            else:
                text = trimesh.exchange.obj.export_obj(mesh, include_texture=False)
        except Exception as error:  # trimesh raises many types for files it cannot read
            problem = _reader_problem(path, error)
    if problem is not None:
        raise MeshError(path, problem)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=target.parent, suffix=".tmp",
                                     delete=False) as handle:
        handle.write(text)
    os.replace(handle.name, target)  # atomic: a concurrent reader sees all or nothing
    return target


def _stl_problem(data: bytes) -> str | None:
    """What is wrong with an STL file's bytes as a binary STL (None: nothing found; an
    ASCII STL is left to the reader)."""
    if data[:5].lower() == b"solid" and b"facet" in data[:1024]:
        return None  # ASCII
    if len(data) < _STL_HEADER:
        return (f"it is {len(data)} bytes, shorter than a binary STL's {_STL_HEADER}-byte "
                "header")
    (count,) = struct.unpack("<I", data[80:_STL_HEADER])
    expected = _STL_HEADER + _STL_TRIANGLE * count
    if len(data) != expected:
        return (f"a binary STL of {count} triangles is {expected} bytes, this one is "
                f"{len(data)} (truncated or damaged)")
    if count == 0:
        return "it holds no triangles"
    return None


def _reader_problem(path: Path, error: Exception) -> str:
    """trimesh's failure in words about the file: a reader trimesh lacks is named as such,
    the text decoder it reaches for bytes that parse as nothing means the bytes are not the
    format's."""
    kind = path.suffix.lower().lstrip(".").upper()
    text = str(error).splitlines()[0] if str(error) else type(error).__name__
    if isinstance(error, ImportError):
        if error.name == "charset_normalizer":
            return f"its bytes are neither a binary {kind} mesh nor text"
        return f"trimesh cannot read {kind} files here ({text})"
    return f"trimesh cannot read it as {kind} ({text})"
