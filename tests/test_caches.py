"""Caches never fail a run, and a damaged mesh is named with what is wrong with it
(drake_sdre.core.user_cache, drake_sdre.model.mesh_cache, the loader's visuals)."""

from __future__ import annotations

import hashlib
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pydrake.geometry import Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_sdre.core import user_cache
from drake_sdre.core.errors import MeshError
from drake_sdre.model.mesh_cache import as_obj
from drake_sdre.model.model_loading import ModelSource, load_model

BOX_STL = trimesh.exchange.stl.export_stl(trimesh.creation.box())  # 12 triangles, 684 bytes


@pytest.fixture(autouse=True)
def fresh_choice(tmp_path, monkeypatch):
    """A cache of the test's own (nothing converted before, the user's cache untouched), no
    cache folder chosen yet in this process."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(user_cache, "_CHOSEN", {})


def test_the_users_cache_folder_is_made_and_used_where_it_can_be_written(tmp_path, caplog):
    with caplog.at_level(logging.WARNING):
        folder = user_cache.user_cache_folder("meshes")
    assert folder == tmp_path / "cache" / "drake-sdre" / "meshes" and folder.is_dir()
    assert caplog.records == []


def test_an_unwritable_cache_folder_gives_way_to_a_temporary_one_said_once(
        tmp_path, monkeypatch, caplog):
    blocked = tmp_path / "a-file"  # a folder cannot be made under a file, even by root
    blocked.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(user_cache.tempfile, "tempdir", None)  # TMPDIR read again
    with caplog.at_level(logging.WARNING):
        first = user_cache.user_cache_folder("meshes")
        second = user_cache.user_cache_folder("meshes")
    assert first == second == tmp_path / "tmp" / f"drake-sdre-{os.getuid()}" / "meshes"
    assert first.is_dir() and first.parent.stat().st_mode & 0o777 == 0o700  # the user's alone
    assert [record.getMessage() for record in caplog.records] == [
        f"the cache folder {blocked}/drake-sdre/meshes cannot be written (Not a directory); "
        f"this run caches in {first}"]


def test_a_temporary_folder_of_another_user_is_not_taken(tmp_path, monkeypatch):
    monkeypatch.setattr(user_cache.tempfile, "tempdir", str(tmp_path))
    theirs = tmp_path / f"drake-sdre-{os.getuid()}"
    theirs.mkdir()
    monkeypatch.setattr(user_cache.os, "getuid", lambda: os.stat(theirs).st_uid + 1)
    folder = user_cache._temporary_folder("meshes")
    assert folder.parent != theirs and folder.parent.parent == tmp_path
    assert folder.name == "meshes" and folder.is_dir()


@pytest.mark.parametrize(("name", "content", "problem"), [
    ("cut.stl", BOX_STL[:-30],
     "a binary STL of 12 triangles is 684 bytes, this one is 654 (truncated or damaged)"),
    ("header.stl", BOX_STL[:40], "it is 40 bytes, shorter than a binary STL's 84-byte header"),
    ("none.stl", BOX_STL[:80] + bytes(4), "it holds no triangles"),
    ("words.stl", b"solid x\n facet normal 0 0 1\n outer loop\n", "it holds no triangles"),
    ("noise.obj", b"v 0 0\nf 1 2 3\n", "trimesh cannot read it as OBJ ("),
])
def test_a_damaged_mesh_is_named_with_what_is_wrong_with_it(tmp_path, name, content, problem):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(MeshError) as raised:
        as_obj(path)
    assert raised.value.problem.startswith(problem)  # the reader's own words after "("
    assert problem.endswith("(") or raised.value.problem == problem
    assert str(raised.value) == f"mesh {path} cannot be converted to OBJ: " \
        f"{raised.value.problem}"


def test_a_whole_stl_is_converted_once_to_the_same_triangles_named_by_its_hash(tmp_path):
    path = tmp_path / "box.stl"
    path.write_bytes(BOX_STL)
    converted = as_obj(path)
    digest = hashlib.sha256(BOX_STL).hexdigest()[:20]
    assert converted == tmp_path / "cache" / "drake-sdre" / "meshes" / f"box-{digest}.obj"
    mesh, original = trimesh.load(converted, force="mesh"), trimesh.load(path, force="mesh")
    assert np.allclose(np.sort(mesh.vertices, axis=0), np.sort(original.vertices, axis=0))
    assert len(mesh.faces) == 12
    stamp = converted.stat().st_mtime_ns
    assert as_obj(path) == converted and converted.stat().st_mtime_ns == stamp  # kept


def _two_link_arm(folder: Path, visual: str, collision: str) -> Path:
    urdf = folder / "arm.urdf"
    urdf.write_text(f"""<robot name="arm">
  <link name="base"/>
  <link name="upper">
    <inertial><mass value="1"/>
      <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="{visual}"/></geometry></visual>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>
    <collision><geometry><mesh filename="{collision}"/></geometry></collision>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit effort="10" lower="-3" upper="3" velocity="5"/></joint>
</robot>""")
    return urdf


def _with_geometry(source: ModelSource):
    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), time_step=0.0)
    report = load_model(source, plant)
    plant.Finalize()
    return report, scene_graph.model_inspector()


def test_a_damaged_visual_is_left_out_and_said_and_the_model_loads(tmp_path):
    (tmp_path / "cut.stl").write_bytes(BOX_STL[:-30])
    (tmp_path / "box.stl").write_bytes(BOX_STL)
    urdf = _two_link_arm(tmp_path, "cut.stl", "box.stl")
    report, inspector = _with_geometry(ModelSource(urdf, weld="base"))
    problem = "a binary STL of 12 triangles is 684 bytes, this one is 654 (truncated or damaged)"
    assert report.visuals_left_out == {str(tmp_path / "cut.stl"): problem}
    assert (f"left out the visual {tmp_path / 'cut.stl'}: {problem}; the picture goes without "
            "it") in report.actions()
    assert inspector.NumGeometriesWithRole(Role.kIllustration) == 1  # the box primitive


def test_a_damaged_collision_mesh_for_contact_refuses_the_model_naming_it(tmp_path):
    (tmp_path / "cut.stl").write_bytes(BOX_STL[:-30])
    (tmp_path / "box.stl").write_bytes(BOX_STL)
    urdf = _two_link_arm(tmp_path, "box.stl", "cut.stl")
    with pytest.raises(MeshError, match=r"cut\.stl cannot be converted to OBJ: a binary STL "
                                         r"of 12 triangles"):
        _with_geometry(ModelSource(urdf, weld="base", contact=True))


def test_a_run_with_its_page_goes_on_through_an_unwritable_cache_and_a_damaged_mesh(tmp_path):
    """drake-sdre run --html on an arm whose one visual is truncated, with the user's cache
    folder unwritable: exit 0, the results and the page written, and each of the two said
    in one line."""
    (tmp_path / "cut.stl").write_bytes(BOX_STL[:-30])
    (tmp_path / "box.stl").write_bytes(BOX_STL)
    urdf = _two_link_arm(tmp_path, "cut.stl", "box.stl")
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "drake_sdre.apps.cli", "run", "robot_regulation", "--trials", "1",
         "--set", f"model.file={urdf}", "--set", "model.weld=base", "--set", "t_final=0.5",
         "--out", str(out), "--html", "--quiet"],
        capture_output=True, text=True, timeout=600,
        env={**os.environ, "XDG_CACHE_HOME": str(blocked), "TMPDIR": str(tmp_path)})
    assert result.returncode == 0, result.stderr
    assert (out / "summary.json").is_file() and (out / "animation.html").is_file()
    lines = result.stderr.splitlines()
    assert sum(f"the cache folder {blocked}/drake-sdre/meshes cannot be written" in line
               for line in lines) == 1, result.stderr
    assert sum("left out the visual" in line and "cut.stl" in line for line in lines) >= 1


@pytest.mark.parametrize(("name", "content", "problem"), [
    ("edge.obj", b"# a comment\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0 # the third\nvn 0 0 1\n"
                 b"f 1/1/1 2//1 3\nf -1 -2 -3\n", None),
    ("last.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
     "line 5: a face refers to vertex 4, of 3 given before it"),
    ("zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
     "line 4: a face refers to vertex 0, of 3 given before it"),
    ("behind.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n",
     "line 4: a face refers to vertex -4, of 3 given before it"),
    ("two.obj", b"v 0 0 0\nv 1 0 0\nf 1 2\n",
     "line 3: a face that is not three or more vertex numbers"),
    ("words.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf a b c\n",
     "line 4: a face that is not three or more vertex numbers"),
    ("inf.obj", b"v inf 0 0\n", "line 1: a vertex that is not three finite numbers"),
    ("short.obj", b"v 0 0\n", "line 1: a vertex that is not three finite numbers"),
    ("faceless.obj", b"v 0 0 0\n", "it holds no faces"),
    ("spaced.dae", b"<?xml version='1.0'?><COLLADA xmlns='http://www.collada.org/2005/11/"
                   b"COLLADASchema' version='1.4.1'/>", None),
    ("inline.gltf", b'{"asset": {"version": "2.0"}, "buffers": [{"uri": "data:application/'
                    b'octet-stream;base64,AAAA", "byteLength": 3}]}', None),
    ("beside.gltf", b'{"buffers": [{"uri": "beside.bin"}], "images": [{"uri": "t.png"}]}',
     "its image t.png is not there"),
    ("list.gltf", b"[1, 2]", "it is not a glTF document (a JSON object)"),
])
def test_a_visual_meshcat_draws_as_it_is_is_checked_to_its_edges(tmp_path, name, content,
                                                                  problem):
    from drake_sdre.model.mesh_cache import visual_problem

    (tmp_path / "beside.bin").write_bytes(b"\0\0\0")
    path = tmp_path / name
    path.write_bytes(content)
    assert visual_problem(path) == problem


def test_a_visual_is_checked_again_once_it_changes(tmp_path):
    from drake_sdre.model.mesh_cache import visual_problem

    path = tmp_path / "arm.obj"
    path.write_bytes(b"v 0 0 0\n")
    assert visual_problem(path) == "it holds no faces"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert visual_problem(path) is None
