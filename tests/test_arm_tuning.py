"""Every arm of example-robot-data tuned to itself (docs/method.md §16): robot_regulation's
sized weights on each, one 4-s trial on the 1 ms discrete plant with the controller sampled
at 1 kHz, judged by the loop's fastest mode along the trial, the settling at t_f and the
time at the effort limits; then learning over 5 trials; and tracking a circle."""

from __future__ import annotations

import numpy as np
import pytest
from example_arms import EXAMPLE_ARMS, arm_settings

from drake_sdre.control.arm_weights import DAMPING_FACTOR, fastest_mode, speed_bound
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario


def fastest_modes(experiment, data) -> tuple[np.ndarray, np.ndarray]:
    """The frozen loop's fastest |lambda| with the logged K_SP, K_SD, and the open loop's,
    at every 20th grid point and at each of the last 10 ms."""
    model = experiment.controlled.controller_model
    damping = model.damping()
    size = data.times.size
    points = sorted(set(range(0, size, 20)) | set(range(size - 11, size)))
    closed, open_loop = [], []
    for k in points:
        q, v = data.position[:, k], data.velocity[:, k]
        mass, coriolis = model.mass_matrix(q), model.coriolis_matrix(q, v)
        closed.append(fastest_mode(mass, coriolis, damping, data.position_gain[k],
                                   data.velocity_gain[k]))
        open_loop.append(fastest_mode(mass, coriolis, damping, np.zeros_like(mass)))
    return np.array(closed), np.array(open_loop)


@pytest.mark.parametrize("name", list(EXAMPLE_ARMS))
def test_every_arm_settles_within_its_bounds_and_learns_below_10_um_in_5_trials(name):
    """Trial 1: the fastest closed-loop mode stays below the 1 ms period's bound (0.2 / h)
    plus the arm's own damping mode times DAMPING_FACTOR (the feedback adds at most half
    of the damping the description gives: the xArm7's wrist alone is at 1.5e4 1/s), the
    last 10 ms included; every joint is slower than 1e-3 rad/s at t_f; no joint sits at
    its effort limit for 1 % of the trial. Over 5 trials of the default rule ([E31]) the
    final error falls every trial and ends below 0.01 mm."""
    experiment = build_experiment(load_scenario("robot_regulation",
                                                arm_settings(name, trials=5)))
    history = experiment.run()
    record, data = history.records[0], history.data[0]
    assert [item.status for item in history.records] == ["ok"] * 5
    closed, open_loop = fastest_modes(experiment, data)
    bound = speed_bound(1e-3, 5e-3)
    assert np.all(closed <= bound + DAMPING_FACTOR * open_loop), (closed.max(), open_loop.max())
    assert np.abs(data.velocity[:, -1]).max() <= 1e-3
    assert max(record.effort_limit_time_s) <= 0.01 * experiment.scenario.t_final
    errors = history.final_errors()
    assert np.all(np.diff(errors) < 0), errors
    assert errors[-1] < 1e-5, errors


@pytest.mark.parametrize("name", list(EXAMPLE_ARMS))
def test_every_arm_tracks_its_circle_below_50_um_by_the_fifth_trial(name):
    """robot_tracking: the 5 cm circle by inverse kinematics, norm-optimal ILC on the
    frozen-gain linearisation of each measured trial; the largest end-effector error over
    trial 5 is below 0.05 mm, and no update costs more than the trial it follows."""
    experiment = build_experiment(load_scenario("robot_tracking", arm_settings(name, trials=5)))
    history = experiment.run()
    assert [item.status for item in history.records] == ["ok"] * 5
    assert history.records[-1].max_ee_error_m < 5e-5, [
        item.max_ee_error_m for item in history.records]
    for record in history.records[:-1]:
        assert record.update_time_s <= record.wall_time_s, (record.update_time_s,
                                                            record.wall_time_s)
