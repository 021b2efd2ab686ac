"""Meshes in the formats Drake's consumers read, converted once into a cache.

Drake's Meshcat draws OBJ, glTF and DAE meshes only (an STL or a GLB visual is not drawn),
and its proximity geometry reads OBJ, VTK and glTF only. Robot descriptions ship STL and
DAE; the well-kept ``trimesh`` library converts the others to OBJ, kept in
``$XDG_CACHE_HOME/drake-sdre/meshes`` (``~/.cache`` by default) under the hash of the
source file's bytes, so a mesh is converted once per machine and a changed file is
converted again. A file Meshcat would draw as it is, is checked first
(``visual_problem``): the browser draws a damaged one as nothing, and says nothing.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import struct
import tempfile
from pathlib import Path
from xml.etree import ElementTree

from drake_sdre.core.errors import MeshError
from drake_sdre.core.user_cache import user_cache_folder

__all__ = [
    "MESHCAT_SUFFIXES",
    "PROXIMITY_SUFFIXES",
    "as_obj",
    "cache_folder",
    "visual_problem",
]

MESHCAT_SUFFIXES = (".obj", ".gltf", ".dae")  # what Drake 1.51's Meshcat draws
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
        raise MeshError(path, _unreadable(error)) from None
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


def _unreadable(error: OSError) -> str:
    """A mesh file the system would not read, in the words of the problems above."""
    return f"it cannot be read ({error.strerror or error})"


def visual_problem(path: Path) -> str | None:
    """What is wrong with a mesh Meshcat draws as it is (OBJ, glTF, DAE), None if nothing
    is found: an OBJ must be text with a face and its vertices finite numbers that its faces
    refer to, a DAE well-formed COLLADA XML, a glTF JSON whose buffers and images are
    there. Checked once per file version (its size and time)."""
    try:
        stat = path.stat()
    except OSError as error:
        return _unreadable(error)
    return _visual_problem(path, stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=1024)
def _visual_problem(path: Path, size: int, mtime_ns: int) -> str | None:
    try:
        data = path.read_bytes()
    except OSError as error:
        return _unreadable(error)
    kind = path.suffix.lower()
    if kind == ".obj":
        return _obj_problem(data)
    if kind == ".dae":
        try:
            root = ElementTree.fromstring(data)
        except ElementTree.ParseError as error:
            return f"it is not well-formed XML ({error})"
        return None if root.tag.rpartition("}")[2] == "COLLADA" else (
            f"its root element is <{root.tag.rpartition('}')[2]}>, not <COLLADA>")
    if kind == ".gltf":
        return _gltf_problem(path, data)
    return None


def _obj_problem(data: bytes) -> str | None:
    """What is wrong with an OBJ file's bytes (None: nothing found)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return "it is not text (OBJ is a text format)"
    vertices, faces = 0, 0
    for number, line in enumerate(text.splitlines(), 1):
        words = line.split()
        if not words:
            continue
        if words[0] == "v":
            try:
                values = [float(word) for word in words[1:4]]
            except ValueError:
                values = []
            if len(values) < 3 or not all(map(math.isfinite, values)):
                return f"line {number}: a vertex that is not three finite numbers"
            vertices += 1
        elif words[0] == "f":
            try:
                indices = [int(word.split("/")[0]) for word in words[1:]]
            except ValueError:
                indices = []
            if len(indices) < 3:
                return f"line {number}: a face that is not three or more vertex numbers"
            for index in indices:
                if not (1 <= index <= vertices or -vertices <= index <= -1):
                    return (f"line {number}: a face refers to vertex {index}, of "
                            f"{vertices} given before it")
            faces += 1
    return None if faces else "it holds no faces"


def _gltf_problem(path: Path, data: bytes) -> str | None:
    """What is wrong with a glTF file (None: nothing found): JSON, and the files its
    buffers and images name are there."""
    try:
        document = json.loads(data)
    except (UnicodeDecodeError, ValueError) as error:
        return f"it is not JSON ({str(error).splitlines()[0]})"
    if not isinstance(document, dict):
        return "it is not a glTF document (a JSON object)"
    for group in ("buffers", "images"):
        items = document.get(group, [])
        for item in items if isinstance(items, list) else []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and not uri.startswith("data:") and not (
                    path.parent / uri).is_file():
                return f"its {group[:-1]} {uri} is not there"
    return None
