"""The drake-sdre command line, run as a user would run it (a subprocess)."""

from __future__ import annotations

import subprocess
import sys

from drake_sdre import __version__


def run_cli(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "drake_sdre.cli", *arguments],
                          capture_output=True, text=True, timeout=120)


def test_version_and_list():
    assert run_cli("--version").stdout.strip() == f"drake-sdre {__version__}"
    listing = run_cli("list")
    assert listing.returncode == 0
    assert "regulation" in listing.stdout and "vp_pendulum" in listing.stdout


def test_model_summary_prints_masses_and_mass_matrix():
    result = run_cli("model", "spherical_3dof.urdf")
    assert result.returncode == 0, result.stderr
    assert "payload      0.2500" in result.stdout
    assert "1.377083" in result.stdout  # M11 at the home pose, the URDF's inertias
    literal = run_cli("model", "spherical_3dof.urdf", "--literal-inertias")
    assert "1.36875" in literal.stdout  # M11 with the source's table
    assert "non-physical" in literal.stderr


def test_bad_model_exits_2_with_one_line(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    for target in (str(broken), "no_such_model.urdf"):
        result = run_cli("model", target)
        assert result.returncode == 2
        assert "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert result.stderr.startswith("drake-sdre: URDF")


def test_bench_prints_its_table():
    result = run_cli("bench", "--repeats", "5")
    assert result.returncode == 0, result.stderr
    for row in ("mass_matrix", "coriolis_matrix", "care", "sddre_gain", "pd_type_gains",
                "F < K_ss"):
        assert row in result.stdout
