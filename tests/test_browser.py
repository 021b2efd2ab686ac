"""The page written by ``run --html``, opened in headless Chromium from a file URL.

The test takes a screenshot of it and of an empty Meshcat page seen from the same camera
(the page's framing camera, recomputed from the stored history), and requires the arm and
its paths to cover a stated share of the view. The screenshots are kept in
test-artifacts/ (git-ignored). Chromium comes from Debian's package (``.ci/run`` installs
it); without it the test skips, except under CI, where it fails.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"
WIDTH, HEIGHT = 800, 600
SHARE = 0.012  # measured 1.77 % on this page; the fixed camera gave 0.52 %


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("Chromium is not installed (.ci/run installs Debian's chromium)")
        pytest.skip("Chromium is not installed")
    return path


def screenshot(browser: str, page: Path, image: Path, wait_ms: int = 6000) -> np.ndarray:
    """A screenshot of ``page`` taken ``wait_ms`` of real time after it starts loading.

    Chromium's ``--timeout`` stops the page's loading and takes the shot then; its
    ``--virtual-time-budget`` (waiting for virtual time to pass) hung now and then, for
    good, with the page drawn (2 of 3 start-ups with both cores busy, on this machine). A
    start-up that hangs all the same is killed with its whole process group and tried again.
    """
    from matplotlib.image import imread

    for attempt in (1, 2, 3):
        with tempfile.TemporaryDirectory() as profile:
            command = [browser, "--headless", "--no-sandbox", "--disable-gpu",
                       "--disable-quic", "--no-first-run", "--disable-background-networking",
                       "--disable-component-update", "--disable-sync",
                       f"--user-data-dir={profile}", "--enable-unsafe-swiftshader",
                       "--use-angle=swiftshader", f"--window-size={WIDTH},{HEIGHT}",
                       f"--timeout={wait_ms}", f"--screenshot={image}", page.resolve().as_uri()]
            with open(Path(profile) / "stderr.txt", "wb") as log:
                process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=log,
                                           start_new_session=True)
                try:
                    code = process.wait(timeout=wait_ms / 1000 + 60)
                except subprocess.TimeoutExpired:
                    os.killpg(process.pid, signal.SIGKILL)
                    process.wait()
                    if attempt == 3:
                        raise
                    continue
            if code != 0:
                raise AssertionError(f"chromium exited {code}: "
                                     f"{(Path(profile) / 'stderr.txt').read_text()[-2000:]}")
            break
    return imread(image)[..., :3]


def test_animation_page_draws_the_robot(tmp_path):
    browser = chromium()
    ARTIFACTS.mkdir(exist_ok=True)
    out = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "drake_sdre.apps.cli", "run", "regulation", "--trials", "2",
         "--set", "t_final=1.0", "--out", str(out), "--html", "--quiet"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    page = out / "animation.html"
    assert page.stat().st_size > 100_000

    from pydrake.geometry import Meshcat

    from drake_sdre.experiments.trials import TrialHistory
    from drake_sdre.model.model_files import model_path
    from drake_sdre.results.animation import TrialAnimator, framing_camera

    empty = Meshcat()
    history = TrialHistory.load(out / "history.npz")
    animator = TrialAnimator(model_path("spherical_3dof.urdf"), Meshcat())
    empty.SetCameraPose(*framing_camera(animator.draw_paths(history)))
    empty_page = tmp_path / "empty.html"
    empty_page.write_text(empty.StaticHtml())

    robot = screenshot(browser, page, ARTIFACTS / "animation.png")
    background = screenshot(browser, empty_page, ARTIFACTS / "empty_meshcat.png")
    assert robot.shape == background.shape == (HEIGHT, WIDTH, 3)
    # The camera frames the arm and its paths: they cover a share of the whole view
    # (SHARE: below the 1.77 % measured, above the fixed camera's 0.52 %).
    changed = np.abs(robot - background).max(axis=-1) > 0.15
    assert changed.mean() > SHARE, f"the arm covers {changed.mean():.2%} of the view"
    middle = (slice(HEIGHT // 4, 3 * HEIGHT // 4), slice(WIDTH // 4, 3 * WIDTH // 4))
    # ... and the robot's colors are there: its blue links, beyond the axis triad's blue.
    def blue_pixels(image):
        return int(((image[..., 2] > 0.5) & (image[..., 0] < 0.35))[middle].sum())

    assert blue_pixels(robot) - blue_pixels(background) > 400


ARM_SHARE = 0.04  # the UR5's own meshes beyond its paths and target: measured 8.2 %


def test_a_real_arms_page_shows_its_meshes(tmp_path):
    """The UR5 of example-robot-data (DAE visuals) through robot_regulation --html: against
    a page with the same camera, paths and target but no robot, the arm's meshes cover a
    stated share of the view."""
    from example_arms import example_arm_source
    from pydrake.geometry import Meshcat

    from drake_sdre.experiments.trials import TrialHistory
    from drake_sdre.results.animation import TrialAnimator, framing_camera

    browser = chromium()
    ARTIFACTS.mkdir(exist_ok=True)
    source = example_arm_source("ur5")
    out = tmp_path / "ur5"
    result = subprocess.run(
        [sys.executable, "-m", "drake_sdre.apps.cli", "run", "robot_regulation", "--trials", "2",
         "--set", f"model.file={source.file}", "--set",
         f"model.packages={{example-robot-data: {source.packages['example-robot-data']}}}",
         "--set", "t_final=0.5", "--out", str(out), "--html", "--quiet"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    history = TrialHistory.load(out / "history.npz")
    paths_only = TrialAnimator(source, Meshcat())  # nothing published: no robot drawn
    paths_only.meshcat.SetCameraPose(*framing_camera(paths_only.draw_paths(history)))
    paths_page = tmp_path / "paths_only.html"
    paths_page.write_text(paths_only.meshcat.StaticHtml())
    # This page is 11 MB: it is given 15 s to load and draw, and once more 40 s where it
    # was not drawn by then (with both cores busy its camera and poses came late: 2.4 %)
    paths = screenshot(browser, paths_page, ARTIFACTS / "ur5_paths_only.png", 15000)
    for wait_ms in (15000, 40000):
        arm = screenshot(browser, out / "animation.html", ARTIFACTS / "ur5_animation.png",
                         wait_ms)
        changed = np.abs(arm - paths).max(axis=-1) > 0.15
        if changed.mean() > ARM_SHARE:
            break
    assert changed.mean() > ARM_SHARE, f"the UR5 covers {changed.mean():.2%} of the view"
