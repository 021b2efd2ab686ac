"""A fault fuzzer for the doors a user's own files and a robot's messages come in by:
``run FILE.yaml`` with hostile YAML, URDFs that Drake reads but that are odd, meshes damaged
in each format, and the wire's messages fuzzed (random bytes, the right size with the wrong
content, a status from the past or the future).

Each ends in one line (or none, on success), never a traceback or a hang, and loses
nothing: bad input exits 2 before anything is written, a damaged mesh leaves the results
and the page whole, a bad message ends the trial under way in one WireError. The seeds
are fixed (``derandomize``), so CI runs the same examples every time.
"""

from __future__ import annotations

import contextlib
import io
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydrake.lcm import DrakeLcm

from drake_sdre.apps.cli import main
from drake_sdre.core.errors import WireError
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.wire_side import build_wire_experiment
from drake_sdre.model.model_loading import ModelSource, load_model
from drake_sdre.wire.controller_node import ControllerNode
from drake_sdre.wire.messages import (
    RobotMode,
    RobotStatus,
    decode_command,
    decode_status,
    encode_command,
    encode_status,
)

COMMAND = [sys.executable, "-m", "drake_sdre.apps.cli"]
SHORT = ["--trials", "1", "--set", "t_final=0.125", "--quiet"]
BOX_STL = trimesh.exchange.stl.export_stl(trimesh.creation.box())  # 12 triangles


def _run(*arguments: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """The command as a user runs it; a hang fails the test (the timeout)."""
    return subprocess.run([*COMMAND, *arguments], capture_output=True, text=True,
                          timeout=timeout)


def _ours(stderr: str) -> list[str]:
    """Every line of stderr, each ours (``drake-sdre: ...``), no traceback."""
    lines = stderr.strip().splitlines()
    assert all(line.startswith("drake-sdre: ") for line in lines), stderr
    assert "Traceback" not in stderr, stderr
    return lines


# --- hostile YAML ----------------------------------------------------------------------

def _laughs(levels: int, where: str) -> str:
    """An alias "bomb": ``levels`` lists of ten, each of the one before, 10^levels values."""
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, levels)]
    anchors = "\n".join("_" + line for line in lines)  # root "_" keys: anchors, dropped
    return f"base: vp_pendulum\n{anchors}\n{where}: *a{levels - 1}\n"


HOSTILE_FILES = {
    "an alias bomb": (_laughs(9, "trials"), "more than 1,000,000 values once its aliases"),
    "an alias bomb in a group": (_laughs(8, "controller"),
                                 "more than 1,000,000 values once its aliases"),
    "a cyclic alias": ("base: vp_pendulum\n_x: &x [*x]\ncontroller: {Q: *x}\n",
                       "more than 1,000,000 values once its aliases"),
    "lists nested 5000 deep": ("base: vp_pendulum\ncontroller: " + "[" * 5000 + "]" * 5000,
                               "is nested too deep to read"),
    "mappings nested 3000 deep": (
        "base: vp_pendulum\n" + "".join("  " * k + f"k{k}:\n" for k in range(3000))
        + "  " * 3000 + "v: 1\n", "is nested too deep to read"),
    "a key given twice": ("base: vp_pendulum\ntrials: 1\ntrials: 2\n",
                          "the key 'trials' is given twice, line 3, column 1"),
    "a number as a key": ("base: vp_pendulum\n1: 2\n", "a key must be a name, got '1'"),
    "a bool as a key": ("base: vp_pendulum\ntrue: 2\n", "a key must be a name, got 'true'"),
    "a list as a key": ("base: vp_pendulum\n? [a, b]\n: 1\n", "a key must be a name, got a list"),
    "a Python tag": ("base: vp_pendulum\ntrials: !!python/object/apply:os.system [echo]\n",
                     "could not determine a constructor for the tag"),
    "a tab": ("base: vp_pendulum\n\ttrials: 1\n", "found character '\\t' that cannot start"),
    "not UTF-8": (b"base: vp_pendulum\ndescription: \xff\xfe\n",
                  "is not UTF-8 text (byte 0xff at offset 31)"),
    "binary noise": (bytes(range(256)), "is not UTF-8 text (byte 0x80 at offset 128)"),
    "a list": ("- 1\n- 2\n", "must hold a mapping"),
    "a scalar": ("42\n", "must hold a mapping"),
    "nothing": ("", "must hold a mapping"),
    "a base that is a list": ("base: [vp_pendulum]\n", "base must name a scenario"),
    "a base that is itself": ("base: itself.yaml\n", "'base' chain too deep"),
    "a group given a number": ("base: vp_pendulum\ncontroller: 5\n", "controller"),
    "trials past a float's range": ("base: vp_pendulum\ntrials: 1e400\n", "trials"),
    "a huge number of trials": ("base: vp_pendulum\ntrials: 99999999999999999999999\n",
                                "more than half of this machine's"),
    "a trial of 1e308 s": ("base: vp_pendulum\nt_final: 1e308\n", "steps per"),
    "a series of no variants": ("series: vp_pendulum\nvariants: []\n",
                                "variants must be a list of at least one variant"),
    "a series whose variant is a number": ("series: vp_pendulum\nvariants: [5]\n",
                                           "variant 1 must be a mapping"),
    "a series whose variant has no label": ("series: vp_pendulum\nvariants: [{set: {}}]\n",
                                            "variant 1 needs a label"),
    "two variants in one folder": (
        "series: vp_pendulum\nvariants: [{label: 'a b'}, {label: 'a_b'}]\n",
        "variants 'a b' and 'a_b' would share the folder 'a_b'"),
    "a series of both kinds": ("series: vp_pendulum\nvariants: [{label: a}]\nparameter: rho1\n"
                               "values: [1]\n", "give either variants, or parameter and values"),
    "a series with values repeated": ("series: vp_pendulum\nparameter: rho1\nvalues: [1, 1]\n",
                                      "values repeat a value"),
    "a series with an unknown key": ("series: vp_pendulum\nvariant: []\n",
                                     "unknown key 'variant'"),
    "a file over 16 MiB": ("base: vp_pendulum\ndescription: " + "x" * (16 * 2**20) + "\n",
                           "is longer than 16 MiB"),
}


@pytest.mark.parametrize("case", HOSTILE_FILES)
def test_a_hostile_scenario_file_is_refused_in_one_line_writing_nothing(tmp_path, case):
    content, words = HOSTILE_FILES[case]
    path = tmp_path / "itself.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = tmp_path / "out"
    result = _run("run", str(path), "--quiet", "--out", str(out), timeout=120)
    assert result.returncode == 2, result.stderr
    lines = _ours(result.stderr)
    assert len(lines) == 1 and words in lines[0], result.stderr
    assert not out.exists()


def _cli(argv: list[str]) -> tuple[int, str]:
    """The command line in this process: (exit code, stdout + stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exit_:
            code = exit_.code
    return code, out.getvalue() + err.getvalue()


SCALARS = st.sampled_from(["0", "-1", "1", "0.5", "1e300", "-1e300", ".nan", ".inf", "null",
                           "~", "true", "''", "x", "'[1'", "!!binary aGk=", "!!str 1",
                           "2026-12-25", "0x1F", "1_000", "*a", "&a 1", "!Gaussian {mean: 1}",
                           "regulation", "vp_pendulum", "sddre", "[]", "{}"])
KEYS = st.sampled_from(["controller", "learning", "motion", "model", "wire", "divergence",
                        "simulator", "trials", "t_final", "grid_step", "description",
                        "kind", "rule", "Q", "R0", "F", "rho1", "rho2_bar", "file", "weld",
                        "packages", "base", "series", "variants", "label", "set", "_x",
                        "1", "true", "null", "<<", "? [a]", "x y"])
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4).map(lambda items: "[" + ", ".join(items) + "]"),
    st.lists(st.tuples(KEYS, inner), max_size=4).map(
        lambda pairs: "{" + ", ".join(f"{key}: {value}" for key, value in pairs) + "}")),
    max_leaves=12)


@settings(max_examples=150, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(pairs=st.lists(st.tuples(KEYS, VALUES), max_size=5), based=st.booleans())
def test_run_of_any_yaml_file_ends_in_a_result_or_one_line(pairs, based):
    """Random documents of the schema's keys and junk ones, flow and block style, tags,
    anchors and aliases: exit 0, 1 or 2, never a traceback, and exit 2 writes nothing."""
    text = ("base: vp_pendulum\n" if based else "") + "".join(
        f"{key}: {value}\n" for key, value in pairs)
    with tempfile.TemporaryDirectory() as folder:
        path, out = Path(folder) / "mine.yaml", Path(folder) / "out"
        path.write_text(text)
        code, output = _cli(["run", str(path), *SHORT, "--out", str(out)])
        assert code in (0, 1, 2), (code, text, output)
        assert "Traceback" not in output, (text, output)
        if code == 2:
            assert len(output.strip().splitlines()) == 1, (text, output)
            assert not out.exists(), text


# --- odd URDFs -------------------------------------------------------------------------

def _arm(joint: str = 'type="revolute"', limit: str = 'effort="10" lower="-3" upper="3" '
         'velocity="5"', inertial: str = '<mass value="1"/><inertia ixx="0.1" iyy="0.1" '
         'izz="0.1" ixy="0" ixz="0" iyz="0"/>', extra: str = "", axis: str = "0 0 1",
         name: str = "upper", visuals: str = "") -> str:
    """A one-joint arm, each part as given."""
    return f"""<robot name="arm">
  <link name="base"/>
  <link name="{name}"><inertial>{inertial}</inertial>{visuals}</link>
  <joint name="shoulder" {joint}><parent link="base"/><child link="{name}"/>
    <axis xyz="{axis}"/><limit {limit}/></joint>
  {extra}
</robot>"""


ODD_URDFS = {
    "a continuous joint": _arm(joint='type="continuous"', limit='effort="10" velocity="5"'),
    "a prismatic joint": _arm(joint='type="prismatic"', limit='effort="10" lower="-0.5" '
                              'upper="0.5" velocity="1"'),
    "no effort limit": _arm(limit='lower="-3" upper="3" velocity="5"'),
    "an effort limit of 0": _arm(limit='effort="0" lower="-3" upper="3" velocity="5"'),
    "a negative effort limit": _arm(limit='effort="-5" lower="-3" upper="3" velocity="5"'),
    "limits the wrong way round": _arm(limit='effort="10" lower="3" upper="-3" velocity="5"'),
    "a link of no mass": _arm(inertial='<mass value="0"/><inertia ixx="0" iyy="0" izz="0" '
                              'ixy="0" ixz="0" iyz="0"/>'),
    "a link without an inertial": _arm(inertial=""),
    "a mass of 1e30": _arm(inertial='<mass value="1e30"/><inertia ixx="1e29" iyy="1e29" '
                           'izz="1e29" ixy="0" ixz="0" iyz="0"/>'),
    "a mass of 1e-30": _arm(inertial='<mass value="1e-30"/><inertia ixx="1e-31" '
                            'iyy="1e-31" izz="1e-31" ixy="0" ixz="0" iyz="0"/>'),
    "an axis of no length": _arm(axis="0 0 0"),
    "an axis of 1e300": _arm(axis="1e300 0 0"),
    "a floating joint": _arm(joint='type="floating"', limit='effort="10"'),
    "a planar joint": _arm(joint='type="planar"', limit='effort="10"'),
    "a fixed joint alone": _arm(joint='type="fixed"'),
    "a name in another script": _arm(name="ÜberArm_手"),
    "a mimic of a joint not there": _arm(extra='<link name="tip"><inertial><mass value="1"/>'
                                         '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" '
                                         'ixz="0" iyz="0"/></inertial></link><joint '
                                         'name="wrist" type="revolute"><parent link="upper"/>'
                                         '<child link="tip"/><axis xyz="0 0 1"/><limit '
                                         'effort="1" lower="-1" upper="1" velocity="1"/>'
                                         '<mimic joint="elbow"/></joint>'),
    "a tag Drake does not know": _arm(extra='<gazebo><plugin name="x"/></gazebo>'),
    "a transmission of a joint not there": _arm(
        extra='<transmission name="t"><type>transmission_interface/SimpleTransmission'
              '</type><joint name="nowhere"><hardwareInterface>EffortJointInterface'
              '</hardwareInterface></joint><actuator name="m"/></transmission>'),
}


@pytest.mark.parametrize("case", ODD_URDFS)
def test_an_odd_urdf_ends_in_a_result_or_one_line(tmp_path, case):
    """``model`` and a short ``run`` of robot_regulation on it: exit 0 (a result), 1 (a
    trial that failed, named) or 2 (refused, named, nothing written); never a traceback."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ODD_URDFS[case], encoding="utf-8")
    summary = _run("model", str(urdf), "--weld", "base", "--actuate", "all", timeout=120)
    assert summary.returncode in (0, 2), summary.stderr
    _ours(summary.stderr)  # what the loader did, a line each, and any refusal last
    out = tmp_path / "out"
    result = _run("run", "robot_regulation", "--set", f"model.file={urdf}", "--set",
                  "model.weld=base", "--set", "model.actuate=all", *SHORT, "--out",
                  str(out))
    assert result.returncode in (0, 1, 2), result.stderr
    lines = _ours(result.stderr)
    if result.returncode == 2:
        assert not out.exists(), result.stderr
    else:
        assert (out / "summary.json").is_file(), result.stderr
    if summary.returncode == 2:  # what cannot be summed up cannot be run either
        assert result.returncode == 2 and lines[-1] == summary.stderr.strip().splitlines()[-1]


# --- damaged meshes --------------------------------------------------------------------

DAMAGED_MESHES = {
    "cut.stl": (BOX_STL[:-30], "a binary STL of 12 triangles is 684 bytes, this one is 654"),
    "lying.stl": (BOX_STL[:80] + struct.pack("<I", 10**9) + BOX_STL[84:],
                  "a binary STL of 1000000000 triangles is 50000000084 bytes"),
    "words.stl": (b"solid x\n facet normal 0 0 1\n outer loop\n", "it holds no triangles"),
    "junk.obj": (b"v 0 0\nf 1 2 9\n", "line 1: a vertex that is not three finite numbers"),
    "nan.obj": (b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
                "line 1: a vertex that is not three finite numbers"),
    "faces.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
                  "line 4: a face refers to vertex 9, of 3 given before it"),
    "empty.obj": (b"", "it holds no faces"),
    "bytes.obj": (bytes(range(256)), "it is not text (OBJ is a text format)"),
    "cut.dae": (b"<?xml version='1.0'?><COLLADA><library_geometries><geometry",
                "it is not well-formed XML"),
    "other.dae": (b"<?xml version='1.0'?><html/>", "its root element is <html>, not <COLLADA>"),
    "cut.gltf": (b'{"asset": {"version": "2.0"}, "meshes": [', "it is not JSON"),
    "bufferless.gltf": (b'{"asset": {"version": "2.0"}, "buffers": [{"uri": "gone.bin", '
                        b'"byteLength": 10}]}', "its buffer gone.bin is not there"),
    "cut.glb": (b"glTF" + struct.pack("<II", 2, 1000) + bytes(20),
                "trimesh cannot read it as GLB"),
    "junk.ply": (b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n",
                 "trimesh cannot read it as PLY"),
    "gone.obj": (None, "it cannot be read (No such file or directory)"),
}


def _arm_with_visuals(folder: Path, names: list[str]) -> Path:
    """The one-joint arm whose link carries a box primitive and a visual of each file."""
    urdf = folder / "arm.urdf"
    urdf.write_text(_arm(visuals='<visual><geometry><box size="0.1 0.1 0.1"/></geometry>'
                         '</visual>' + "".join(f'<visual><geometry><mesh filename="{name}"/>'
                                               '</geometry></visual>' for name in names)))
    return urdf


@pytest.fixture()
def own_cache(tmp_path, monkeypatch):
    """Conversions into a cache of the test's own (the user's untouched)."""
    from drake_sdre.core import user_cache

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(user_cache, "_CHOSEN", {})


@pytest.mark.parametrize("name", DAMAGED_MESHES)
def test_a_damaged_visual_in_any_format_is_left_out_by_name(tmp_path, own_cache, name):
    from pydrake.geometry import Role
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    content, problem = DAMAGED_MESHES[name]
    if content is not None:
        (tmp_path / name).write_bytes(content)
    urdf = _arm_with_visuals(tmp_path, [name])
    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), time_step=0.0)
    report = load_model(ModelSource(urdf, weld="base"), plant)
    plant.Finalize()
    assert list(report.visuals_left_out) == [str(tmp_path / name)]
    assert report.visuals_left_out[str(tmp_path / name)].startswith(problem)
    assert scene_graph.model_inspector().NumGeometriesWithRole(Role.kIllustration) == 1


def test_a_run_with_a_damaged_mesh_of_every_format_keeps_its_results_and_page(tmp_path):
    """One arm carrying every damaged visual at once, ``run --html``: exit 0, the results
    and the page written, each mesh named once in a line of its own."""
    names = [name for name, (content, _) in DAMAGED_MESHES.items() if content is not None]
    for name in names:
        (tmp_path / name).write_bytes(DAMAGED_MESHES[name][0])
    urdf = _arm_with_visuals(tmp_path, names)
    out = tmp_path / "out"
    result = _run("run", "robot_regulation", "--set", f"model.file={urdf}", "--set",
                  "model.weld=base", *SHORT, "--html", "--out", str(out))
    assert result.returncode == 0, result.stderr
    lines = _ours(result.stderr)
    assert (out / "summary.json").is_file() and (out / "animation.html").is_file()
    for name in names:
        named = [line for line in lines if f"left out the visual {tmp_path / name}:" in line]
        assert len(named) == 1 and DAMAGED_MESHES[name][1] in named[0], (name, lines)


# --- the wire's messages ---------------------------------------------------------------

def _status(robot_utime: int = 2_000_000, joints: int = 3, **changes) -> RobotStatus:
    values = dict(utime=robot_utime, robot_utime=robot_utime, position=np.full(joints, 0.1),
                  velocity=np.zeros(joints), applied_torque=np.zeros(joints),
                  commanded_torque=np.zeros(joints), mode=RobotMode.MOVE,
                  command_success_rate=1.0)
    values.update(changes)
    return RobotStatus(**values)


GOOD_STATUS, GOOD_COMMAND = encode_status(_status()), encode_command(5, np.ones(3))


def _decodes_or_refuses_in_one_line(data: bytes) -> None:
    for decode in (decode_status, decode_command):
        try:
            decode(data, 3)
        except WireError as error:
            assert len(str(error).splitlines()) == 1, error


@settings(max_examples=3000, derandomize=True, deadline=None, database=None)
@given(data=st.binary(max_size=400))
def test_random_bytes_on_the_wire_decode_or_are_refused_in_one_line(data):
    _decodes_or_refuses_in_one_line(data)


@settings(max_examples=3000, derandomize=True, deadline=None, database=None)
@given(which=st.sampled_from([GOOD_STATUS, GOOD_COMMAND]), cut=st.integers(0, 400),
       changes=st.lists(st.tuples(st.integers(0, 399), st.integers(0, 255)), min_size=1,
                        max_size=4))
def test_a_message_of_the_right_size_with_the_wrong_content_decodes_or_is_refused(
        which, cut, changes):
    """A good message with bytes changed (an array's length among them, which LCM's
    decoder meets as a struct.error) and perhaps cut short."""
    data = bytearray(which)
    for place, value in changes:
        data[place % len(data)] = value
    _decodes_or_refuses_in_one_line(bytes(data[:max(cut, len(data) // 2)]))


def test_a_decoded_status_holds_what_the_controller_can_use():
    """What the decoder lets through is finite and a rate in [0, 1]: NaN, inf and rates
    outside it are refused by name."""
    for rate in (float("nan"), -0.1, 1.5, float("inf")):
        with pytest.raises(WireError, match=r"command success rate .*, outside \[0, 1\]"):
            decode_status(encode_status(_status(command_success_rate=rate)), 3)
    for edge in (0.0, 1.0):
        assert decode_status(encode_status(_status(command_success_rate=edge)),
                             3).command_success_rate == edge


SCENARIO = {"controller.sample_period": 0.002, "t_final": 0.2, "trials": 1}
PERIOD_US = 2000


def _trial_with(bad: bytes | None, at: int = 20):
    """A trial of the 3-DoF arm's node against a memq robot answering each command with its
    next status, and with ``bad`` instead at the ``at``-th: (the record) or the WireError."""
    scenario = load_scenario("regulation", SCENARIO)
    setup = build_wire_experiment(scenario)
    lcm = DrakeLcm("memq://")
    node = ControllerNode(setup, lcm, say=lambda line: None)
    utime, sent, answered = [1_000_000], node.publish, [0]

    def publish_and_answer(message, torque):
        published = sent(message, torque)
        answered[0] += 1
        utime[0] += PERIOD_US
        data = bad if answered[0] == at and bad is not None else encode_status(
            _status(utime[0]))
        lcm.Publish(scenario.wire.status_channel, data)
        return published

    node.publish = publish_and_answer
    lcm.Publish(scenario.wire.status_channel, encode_status(_status(utime[0])))
    try:
        return node.run_trial(np.zeros((3, setup.grid.size)), 1)[0]
    except WireError as error:
        return error


BASE_UTIME = 1_000_000 + 20 * PERIOD_US  # the robot time the 20th answer would carry
BAD_STATUSES = {
    "from the past": (encode_status(_status(BASE_UTIME - 10 * PERIOD_US)),
                      "does not advance the trial's clock past 0.038000 s"),
    "the same instant again": (encode_status(_status(BASE_UTIME - PERIOD_US)),
                               "does not advance the trial's clock past 0.038000 s"),
    "a negative robot time": (encode_status(_status(-5)), "does not advance"),
    "from the far future": (encode_status(_status(BASE_UTIME + 10**12)),
                            "puts its sample at 1e+06 s, past the trial's end at 0.2 s"),
    "random bytes": (bytes(k % 256 for k in range(7, 307)),
                     "a status message that does not decode (300"),
    "four joints": (encode_status(_status(BASE_UTIME, joints=4)),
                    "a status with 4 joints; the controller's model has 3"),
    "a NaN success rate": (encode_status(_status(BASE_UTIME, command_success_rate=np.nan)),
                           "command success rate nan, outside [0, 1]"),
    "a command in the status channel": (encode_command(BASE_UTIME, np.zeros(3)),
                                        "a status message that does not decode"),
}


@pytest.mark.parametrize("case", BAD_STATUSES)
def test_a_bad_status_mid_trial_ends_it_in_one_wire_error(case):
    data, words = BAD_STATUSES[case]
    error = _trial_with(data)
    assert isinstance(error, WireError), error
    assert words in str(error) and len(str(error).splitlines()) == 1, error


def test_a_reading_past_the_bounds_ends_the_trial_before_it_is_commanded():
    """A velocity of 1e300 rad/s in a status: the trial is recorded as diverged at that
    sample, as the in-process monitor would stop it, and the controller never computes
    on it (the Riccati solve of such a state fails inside LAPACK)."""
    record = _trial_with(encode_status(_status(BASE_UTIME, velocity=np.array([1e300, 0, 0]))))
    assert record.status == "diverged at t = 0.0400 s: |v| exceeded 100", record.status
    assert record.timing["statuses"] == 20  # the 21st, the bad one, not answered
    assert _trial_with(None).status == "ok"


@pytest.mark.parametrize(("skipped", "ends"), [(1, "ok"), (2, "a status whose robot time")])
def test_a_status_one_period_past_the_end_is_the_last_sample_and_two_are_a_jump(skipped,
                                                                                 ends):
    """In place of the trial's last but one status (t = 0.198 s), one ``skipped`` periods
    past the end: one (t = 0.202 s, the robot's cycles at 0.2 s skipped) is still the
    trial's last sample; two (0.204 s) are a clock that jumped."""
    late = encode_status(_status(1_000_000 + (100 + skipped) * PERIOD_US))
    outcome = _trial_with(late, at=99)
    if ends == "ok":
        assert outcome.status == "ok" and outcome.timing["statuses"] == 100, outcome
    else:
        assert isinstance(outcome, WireError) and str(outcome).startswith(ends), outcome
        assert "puts its sample at 0.204 s, past the trial's end at 0.2 s" in str(outcome)
