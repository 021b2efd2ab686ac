"""The drake-sdre command line, run as a user would run it (a subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from child_signals import assert_keeps_the_finished_trials, with_ctrl_c

from drake_sdre import __version__
from drake_sdre.apps.bench import (
    COMPILED_FLOOR,
    FILTER_OPTIONS,
    NUMPY_TRIAL,
    PLANT_FLOOR,
    TRIAL_VARIANTS,
    format_report,
)


def run_cli(*arguments: str, cwd=None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "drake_sdre.apps.cli", *arguments],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def test_version_and_list():
    assert run_cli("--version").stdout.strip() == f"drake-sdre {__version__}"
    listing = run_cli("list")
    assert listing.returncode == 0
    names = [line.split()[0] for line in listing.stdout.splitlines()]
    for name in ("regulation", "regulation_pd", "regulation_pd_only", "regulation_sddre_only",
                 "rho2_sweep", "final_time_series", "r_law_study"):
        assert name in names


def test_run_writes_the_results_folder(tmp_path):
    out = tmp_path / "regulation"
    result = run_cli("run", "regulation", "--trials", "2", "--set", "t_final=1.0",
                     "--set", "Q=[10,10,10,20,20,20]", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert f"results written to {out.resolve()}" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["t_final"] == 1.0 and len(summary["trials"]) == 2
    assert "trial 2/2" in result.stderr  # the progress bar
    for name in ("history.npz", "final_error.png", "scaling.png", "lyapunov.png",
                 "torques.png"):
        assert (out / name).is_file()


@pytest.mark.parametrize(("arguments", "message"), [
    (["run", "no_such_scenario"], "unknown scenario 'no_such_scenario'"),
    (["run", "regulation", "--set", "gain=3"], "unknown setting 'gain'"),
    (["run", "regulation", "--set", "rho1"], "--set takes KEY=VALUE"),
    (["run", "regulation", "--set", "Q=abc"], "Q must be a number, a list"),
    (["run", "regulation", "--set", "Q=[1,2]"], "Q must be 6x6"),
    (["run", "regulation", "--set", "trials=0"], "trials must be >= 1"),
    (["run", "regulation", "--trials", "0"], "--trials must be >= 1"),
    (["run", "regulation", "--trials", "many"], "invalid int value"),
    (["run", "regulation", "--set", "t_final=-1"], "t_final must be > 0"),
    (["run", "regulation", "--set", "r0=0.5"], "r0 must be > ||R0||_2"),
    (["run", "regulation", "--set", "rho1=-1"], "rho1 must be finite and >= 0"),
    (["run", "regulation", "--set", "F=[1,1,1,-1,1,1]"], "F must be positive semidefinite"),
    (["run", "regulation", "--set", "R0=[[1,2],[0,1]]"], "R0 must be 3x3"),
    (["run", "regulation", "--set", "r_law=clamp"],
     "r_law.law must be one of literal, saturation"),
    (["run", "regulation", "--set", "controller.rho1=-1"], "rho1 must be finite and >= 0"),
    (["run", "regulation", "--set", "controller.gain=3"], "unknown setting 'controller.gain'"),
    (["run", "regulation", "--set", "controller=lqr"], "controller.kind must be one of sddre, pd"),
    (["run", "regulation", "--set", "elbow=sideways"], "motion.elbow must be one of"),
    (["run", "regulation", "--set", "simulator.integration_scheme=rk9"],
     "simulator.integration_scheme must be one of"),
    (["run", "regulation", "--set", "beta_R=1.5"], "beta_R must lie in (0, 1)"),
    (["run", "regulation", "--set", "target=[2,0,0.6]"], "out of reach"),
    (["run", "regulation", "--set", "file=absent.urdf"], "model file not found"),
    (["run", "regulation", "--set", "rho1=[1]"], "controller.rho1 must be a number, got [1]"),
    (["frobnicate"], "invalid choice"),
    (["run", "regulation", "--set", "Q=[1,2"], "--set Q=[1,2 is not valid YAML"),
    (["run", "regulation", "--set", "R0=[1,-1,1]"], "R0 must be positive definite"),
    (["run", "regulation", "--set",
      "Q=[[10,1,0,0,0,0],[0,10,0,0,0,0],[0,0,10,0,0,0],[0,0,0,20,0,0],[0,0,0,0,20,0],"
      "[0,0,0,0,0,20]]"], "Q must be symmetric"),
    (["run", "vp_pendulum", "--set", "initial_position=[.nan]"], "initial_position must be finite"),
    (["run", "regulation", "--set", "accuracy=0"], "accuracy must be > 0"),
    (["sweep", "regulation", "--param", "rho2_bar=", "--out", "x"], "empty value list"),
    (["sweep", "regulation", "--out", "x"], "needs at least one --param"),
    (["sweep", "regulation", "--param", "rho1=1", "--workers", "0", "--out", "x"],
     "--workers must be >= 1"),
    (["sweep", "regulation", "--param", "rho1=-1,1", "--out", "x"],
     "rho1 must be finite and >= 0"),
    # issue 15: memory, step counts, processes, clusters, non-finite settings, model paths
    (["run", "vp_pendulum", "--set", "grid_step=1e-9"],
     "the trials' logs would need 7.37e+03 GiB (10 trials x 6591796876 grid points)"),
    (["run", "regulation", "--set", "trials=100000000"], "raise grid_step, shorten t_final"),
    (["run", "vp_pendulum", "--set", "sample_period=1e-9"],
     "controller.sample_period = 1e-09 s gives 6.59e+09 steps per 6.5918 s trial"),
    (["run", "regulation", "--set", "max_step_size=1e-12"], "simulator.max_step_size"),
    (["run", "regulation", "--set", "accuracy=1e-20"], "simulator.accuracy must be >= 1e-12"),
    (["run", "regulation", "--set", "simulator.target_realtime_rate=1e-9"],
     "simulator.target_realtime_rate must be 0 (as fast as it can) or >= 0.001, got 1e-09 "
     "(a trial of 4 s would take 4e+09 s)"),
    (["run", "regulation", "--set", "simulator.target_realtime_rate=-1"],
     "simulator.target_realtime_rate must be 0 (as fast as it can) or >= 0.001, got -1"),
    (["run", "regulation", "--set", "divergence.max_scaling=.inf"],
     "divergence.max_scaling must be finite"),
    (["run", "regulation", "--set", "file=/"], "model file / is a folder"),
    (["sweep", "regulation", "--param", "rho1=1,2", "--workers", "100000", "--out", "x"],
     "--workers 100000 is more than this machine can run"),
    (["sweep", "vp_pendulum", "--param", "rho1=1,2", "--scheduler", "tcp://127.0.0.1:9",
      "--set", "trials=1", "--out", "x"], "cannot reach the Dask scheduler at tcp://127.0.0.1:9 "
     "within 10 s"),
])



def test_bad_input_exits_2_with_one_line(arguments, message, tmp_path):
    result = run_cli(*arguments, cwd=tmp_path)  # nothing may land in the repository
    assert not any(tmp_path.iterdir())
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if "non-physical" not in line]
    assert len(lines) == 1 and lines[0].startswith("drake-sdre: ")
    assert message in lines[0]


def test_model_summary_prints_masses_and_mass_matrix():
    result = run_cli("model", "spherical_3dof.urdf")
    assert result.returncode == 0, result.stderr
    assert "payload      0.2500" in result.stdout
    assert "1.377083" in result.stdout  # M11 at the home pose, the URDF's inertias
    literal = run_cli("model", "spherical_3dof.urdf", "--literal-inertias")
    assert "1.36875" in literal.stdout  # M11 with the source's table
    assert "non-physical" in literal.stderr


def test_model_summary_of_a_robot_in_a_world():
    result = run_cli("model", "package://drake_sdre/arm_on_table.dmd.yaml", "--robot",
                     "spherical_3dof")
    assert result.returncode == 0, result.stderr
    assert "robot 'spherical_3dof'" in result.stdout
    assert "1.377083" in result.stdout and "box" not in result.stdout
    alone = run_cli("model", "arm_on_table.dmd.yaml")
    assert alone.returncode == 2 and "floating base" in alone.stderr


def test_bad_model_exits_2_with_one_line(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    for target in (str(broken), "no_such_model.urdf"):
        result = run_cli("model", target)
        assert result.returncode == 2
        assert "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert result.stderr.startswith("drake-sdre: model file")


def test_bench_prints_its_table():
    """One run through the CLI (--json); its table is what the CLI prints without --json."""
    result = run_cli("bench", "--repeats", "2", "--trial-repeats", "1", "--json", timeout=600)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["kernel_path"] in ("numba", "numpy")
    assert [model["coordinates"] for model in data["models"]] == [1, 3, 7]
    for model in data["models"]:
        assert set(model["trials"]) == {"eigenvector", "robust", NUMPY_TRIAL, *TRIAL_VARIANTS}
        assert all(trial["evaluations"] > 0 for trial in model["trials"].values())
        assert model["trials"]["discrete 1 ms"]["evaluations"] == 4000
        for trial in model["trials"].values():
            assert 0 < trial["step_median_us"] <= trial["step_p99_us"] <= trial["step_worst_us"]
        # Timings are the bench's to print, not a test's to compare (a loaded machine
        # reorders them): each floor and its parts measured, nothing more.
        calls = model["calls_us"]
        floors = [PLANT_FLOOR, "floor: eig of the 2N Hamiltonian (dgeev)",
                  "floor: M (CalcMassMatrix)", "floor: C by 2N bias terms"]
        if data["kernel_path"] == "numba":
            floors += [COMPILED_FLOOR, "floor: M and C by the compiled tree kernels"]
        assert all(calls[name] > 0 for name in floors)
        # Drake's FHLQR integrates the same differential Riccati equation at its own accuracy
        assert model["fhlqr_agreement"] < 1e-3
    assert set(data["models"][1]["filter_options"]) == set(FILTER_OPTIONS)
    for errors in data["sddre_gain_accuracy"].values():
        assert set(errors) == {"eigenvector", "robust"} and max(errors.values()) < 1e-8
    table = format_report(data)
    for row in ("mass_matrix", "coriolis_matrix", "pd_type_gains", "peak RSS",
                "pendulum 1-DoF", "arm 3-DoF", "arm 7-DoF", "F < K_ss",
                PLANT_FLOOR, COMPILED_FLOOR, "fhlqr (Drake, same pair and horizon)",
                "fhlqr vs sddre_gain", "the Ġ filter's options, arm 3-DoF",
                *FILTER_OPTIONS):
        assert row in table
    for timed in ("care", "sddre_gain", "controller evaluation"):
        for form in ("eigenvector", "robust"):
            assert f"{timed} [{form}]" in table
    for timed in ("evaluations / trial", "wall time / trial (s)", "real-time factor",
                  "controller step 99th percentile (µs)", "controller step worst (µs)"):
        for variant in ("eigenvector", "robust", NUMPY_TRIAL, *TRIAL_VARIANTS):
            assert f"{timed} [{variant}]" in table
    for ratio in ("care robust / eigenvector", "sddre_gain robust / eigenvector",
                  "controller evaluation robust / eigenvector", "trial robust / eigenvector",
                  "controller evaluation / plant floor [eigenvector]",
                  "controller evaluation / compiled floor [eigenvector]",
                  f"controller evaluation / plant floor [{NUMPY_TRIAL}]"):
        assert ratio in table


def test_bench_against_a_checkout_refuses_a_folder_without_the_package(tmp_path):
    result = run_cli("bench", "--against", str(tmp_path))
    assert result.returncode == 2
    assert "no drake_sdre package" in result.stderr


def test_kernels_status_says_which_path_runs():
    result = run_cli("kernels", "--status")
    assert result.returncode == 0, result.stderr
    assert "kernels:" in result.stdout and "path" in result.stdout


@pytest.mark.parametrize(("edit", "message"), [
    (lambda text: text[:text.index('<joint name="world_to_base"')]
     + '<link name="loose"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" '
       'ixy="0" ixz="0" iyz="0"/></inertial></link>'
     + text[text.index("</joint>", text.index('<joint name="world_to_base"')) + 8:],
     "floating base"),  # two floating roots: neither is welded
    (lambda text: text[:text.index('<transmission name="joint2_transmission">')]
     + text[text.index("</transmission>", text.index('<transmission name="joint2_'
                                                     'transmission">')) + 15:],
     "have no actuator"),
    (lambda text: text.replace("</robot>", ""), "does not parse"),
])
def test_bad_urdfs_exit_2_with_one_line(tmp_path, edit, message):
    from drake_sdre.model.model_files import model_path

    urdf = tmp_path / "edited.urdf"
    urdf.write_text(edit(model_path("spherical_3dof.urdf").read_text()))
    result = run_cli("run", "regulation", "--trials", "1", "--set", f"file={urdf}",
                     "--out", str(tmp_path / "out"))
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if "non-physical" not in line]
    assert "Traceback" not in result.stderr and len(lines) == 1
    assert message in lines[0]


def test_a_one_parameter_series_runs_as_a_resumable_sweep(tmp_path):
    out = tmp_path / "series"
    result = run_cli("run", "final_time_series", "--set", "trials=1", "--out", str(out),
                     "--quiet")
    assert result.returncode == 0, result.stderr
    plan = json.loads((out / "sweep.json").read_text())
    assert [point["overrides"]["t_final"] for point in plan["points"]] == [2, 3, 4, 5, 6]
    for point in plan["points"]:
        summary = json.loads((out / point["point_id"] / "summary.json").read_text())
        assert summary["config"]["t_final"] == point["overrides"]["t_final"]
    assert (out / "sweep.png").stat().st_size > 0
    assert "| t_final |" in (out / "table.md").read_text()


def test_a_reader_that_leaves_early_gets_no_traceback():
    """``drake-sdre list | head -1`` where head has gone before the first line: the pipe
    is closed under the command, which stops with 141 (128 + SIGPIPE) and says nothing."""
    process = subprocess.Popen([sys.executable, "-m", "drake_sdre.apps.cli", "list"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()
    stderr = process.stderr.read().decode()
    assert process.wait(timeout=60) == 141
    assert stderr == "", stderr


def test_ctrl_c_during_run_keeps_the_finished_trials_and_says_so(tmp_path):
    import signal
    import time

    out = tmp_path / "run"
    process = subprocess.Popen(
        [sys.executable, "-m", "drake_sdre.apps.cli", "run", "regulation", "--trials", "30",
         "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=with_ctrl_c)
    deadline = time.monotonic() + 120
    while not (out / ".run" / "trial-0001.npz").is_file():  # trial 1 of 30 stored
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    assert_keeps_the_finished_trials(out, stderr, at_least=1)



def test_an_interrupted_rewrite_leaves_the_run_before_untouched(tmp_path, monkeypatch):
    from drake_sdre.experiments.build import build_experiment
    from drake_sdre.experiments.scenario_loading import load_scenario
    from drake_sdre.results import plots
    from drake_sdre.results.store import is_finished, write_results

    experiment = build_experiment(load_scenario("vp_pendulum", {"trials": 1}))
    history = experiment.run()
    out = write_results(tmp_path / "run", experiment.scenario, history)
    assert is_finished(out)
    (out / "notes.txt").write_text("the user's own file")

    def interrupted(directory, *arguments):
        (directory / "final_error.png").write_bytes(b"half a plot")
        raise KeyboardInterrupt

    before = {path.name: path.read_bytes() for path in out.iterdir()}
    monkeypatch.setattr(plots, "write_trial_plots", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_results(out, experiment.scenario, history)
    # the run before is left finished and untouched, the user's file too, nothing added
    assert is_finished(out)
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before


def test_an_output_folder_that_is_a_file_or_cannot_be_made_is_refused_first(tmp_path):
    existing = tmp_path / "a_file"
    existing.write_text("")
    for target, message in ((existing, "it is an existing file"),
                            (existing / "below", "cannot create the output folder")):
        result = run_cli("run", "vp_pendulum", "--trials", "1", "--out", str(target))
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr
        sweep = run_cli("sweep", "vp_pendulum", "--param", "rho1=1,2", "--set", "trials=1",
                        "--out", str(target))
        assert sweep.returncode == 2 and message in sweep.stderr


def test_model_summary_of_a_real_arm_with_the_loaders_options():
    from example_arms import example_arm_source

    source = example_arm_source("panda")
    result = run_cli("model", str(source.file), "--package",
                     f"example-robot-data={source.packages['example-robot-data']}",
                     "--actuate", "all", "--lock", "panda_finger_joint1=0.02")
    assert result.returncode == 0, result.stderr
    assert "panda_joint4 revolute  [-3.072, -0.0698] 87" in result.stdout
    assert "loader: welded link 'panda_link0' to the world" in result.stdout
    assert "loader: locked joints {'panda_finger_joint1': 0.02, 'panda_finger_joint2': 0.02}" \
        in result.stdout
    assert "parser: panda.urdf: Drake ignored: The tag 'safety_controller'" in result.stdout
    bad = run_cli("model", str(source.file), "--lock", "panda_finger_joint1")
    assert bad.returncode == 2 and bad.stderr.strip() == \
        "drake-sdre: --lock takes NAME=VALUE, got 'panda_finger_joint1'"


def test_an_underactuated_model_is_one_line_naming_its_joint():
    result = run_cli("model", "package://drake/examples/acrobot/Acrobot.urdf")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "drake-sdre: model file package://drake/examples/acrobot/Acrobot.urdf: joint(s) "
        "['shoulder'] have no actuator; every joint must be actuated: set model.actuate: all, "
        "or hold them with model.locked_joints"]
