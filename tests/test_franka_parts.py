"""The Franka transport's parts that need no robot: the robot URL, a trial's logs on its
grid, the real-time scheduling of a trial (docs/method.md §14 f)."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.experiments.wire_side import build_wire_experiment
from drake_sdre.wire import franka_node
from drake_sdre.wire.franka_node import FrankaNode, FrankaURL
from drake_sdre.wire.trial_logs import TrialLogs


@pytest.mark.parametrize("url, host, enforce", [
    ("franka://robot.local", "robot.local", True),
    ("franka://127.0.0.1?realtime=ignore", "127.0.0.1", False),
    ("franka://127.0.0.1/?realtime=enforce", "127.0.0.1", True),
])
def test_a_robot_url_gives_the_host_and_the_realtime_config(url, host, enforce):
    parsed = FrankaURL(url)
    assert (parsed.host, parsed.enforce_realtime) == (host, enforce)


@pytest.mark.parametrize("url, words", [
    ("lcm://127.0.0.1", "give franka://HOST"),
    ("franka://", "give franka://HOST"),
    ("franka://host/path", "give franka://HOST"),
    ("franka://host?realtime=sometimes", "the only option is realtime=enforce|ignore"),
    ("franka://host?rate=2000", "the only option is realtime=enforce|ignore"),
    ("franka://host?realtime=ignore&realtime=enforce",
     "the only option is realtime=enforce|ignore"),
])
def test_a_bad_robot_url_is_refused_by_name(url, words):
    with pytest.raises(ScenarioError, match=words):
        FrankaURL(url)


def test_a_scenario_at_another_rate_is_refused_before_connecting():
    setup = build_wire_experiment(load_scenario("franka_regulation",
                                                {"controller.sample_period": 0.002}))
    with pytest.raises(ScenarioError, match=r"1 kHz: set controller.sample_period: 0.001 "
                                            r"\(the scenario has 0.002 s\)"):
        FrankaNode(setup, "franka://127.0.0.1?realtime=ignore")


def test_a_scenario_with_another_joint_count_is_refused_before_connecting():
    setup = build_wire_experiment(load_scenario("regulation", {"controller.sample_period":
                                                               0.001}))
    with pytest.raises(ScenarioError, match="has 7 joints; the scenario's model has 3"):
        FrankaNode(setup, "franka://127.0.0.1?realtime=ignore")


def test_the_logs_grow_past_their_capacity_and_land_on_the_grid():
    """Samples at 0, 1, 3 ms (2 ms's never came) on a 1 ms grid to 4 ms: the state is
    interpolated between samples (NaN past the last), the torque held from each sample
    on; the arrays grow past the 2 samples allocated."""
    logs = TrialLogs({"state": 2, "torque": 1}, capacity=2)
    for t, state, torque in [(0.0, [0.0, 1.0], 5.0), (0.001, [1.0, 1.0], 6.0),
                             (0.003, [3.0, 0.0], 7.0)]:
        column = logs.add(t)
        logs.values["state"][:, column] = state
        logs.values["torque"][:, column] = torque
    assert logs.count == 3 and logs.times.size == 4  # doubled once
    grid = np.arange(5) * 1e-3
    data = logs.data(grid, 1, 1e-3, scheduled=False)
    np.testing.assert_allclose(data.position[0], [0.0, 1.0, 2.0, 3.0, np.nan])
    np.testing.assert_allclose(data.velocity[0], [1.0, 1.0, 0.5, 0.0, np.nan])
    np.testing.assert_allclose(data.torque[0], [5.0, 6.0, 6.0, 7.0, 7.0])
    empty = TrialLogs({"state": 2}, capacity=4).data(grid, 1, 1e-3, scheduled=False)
    assert np.isnan(empty.position).all()


def test_on_the_bench_clock_the_logs_keep_their_instants_and_pad_the_rest():
    """Irregular instants 0, 27 and 56 ms of a trial of 5 samples at h = 28 ms that
    stopped after 3: the grid is the instants, then h apart from the last; the values
    there NaN."""
    logs = TrialLogs({"state": 2, "torque": 1}, capacity=8)
    for t, state, torque in [(0.0, [0.0, 1.0], 5.0), (0.027, [1.0, 1.0], 6.0),
                             (0.056, [3.0, 0.0], 7.0)]:
        column = logs.add(t)
        logs.values["state"][:, column] = state
        logs.values["torque"][:, column] = torque
    data = logs.data(np.arange(5.0), 1, 0.028, scheduled=True)
    np.testing.assert_allclose(data.times, [0.0, 0.027, 0.056, 0.084, 0.112])
    np.testing.assert_allclose(data.position[0], [0.0, 1.0, 3.0, np.nan, np.nan])
    np.testing.assert_allclose(data.torque[0], [5.0, 6.0, 7.0, np.nan, np.nan])
    assert data.torque.shape == (1, 5) and data.position.shape == (1, 5)


def _wake_up_latency_us() -> int:
    with open(franka_node.PM_QOS_DEVICE, "rb") as device:
        return struct.unpack("i", device.read(4))[0]


@pytest.mark.skipif(os.geteuid() != 0 or not os.path.exists(franka_node.PM_QOS_DEVICE),
                    reason="SCHED_FIFO and /dev/cpu_dma_latency need root")
def test_a_trial_runs_under_sched_fifo_with_the_cpus_kept_awake_and_both_are_undone_after():
    before = os.sched_getscheduler(0), os.sched_getparam(0).sched_priority
    said = []
    with franka_node.realtime_priority(said.append) as realtime:
        assert realtime
        assert os.sched_getscheduler(0) == os.SCHED_FIFO
        assert os.sched_getparam(0).sched_priority == franka_node.FIFO_PRIORITY == 80
        assert _wake_up_latency_us() == 0
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before
    assert _wake_up_latency_us() > 0
    assert said == []


def test_without_the_rights_a_trial_runs_as_it_is_and_each_reason_is_said_once(monkeypatch):
    def refused(*_):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(franka_node, "PM_QOS_DEVICE", "/nonexistent/cpu_dma_latency")
    monkeypatch.setattr(franka_node, "_SAID", set())
    monkeypatch.setattr(os, "sched_setscheduler", refused)
    said = []
    for _ in range(2):
        with franka_node.realtime_priority(said.append) as realtime:
            assert not realtime
    assert said == [
        "drake-sdre: the CPUs may idle during the trials (/nonexistent/cpu_dma_latency: No "
        "such file or directory); a real-time loop wants write access to it",
        "drake-sdre: the trials run without SCHED_FIFO ([Errno 1] Operation not permitted); "
        "grant it with CAP_SYS_NICE or an rtprio limit"]
