"""The checks of a loaded scenario: each setting's kind, the values that need the others
(the path, the wire, the step counts, the bench), each refusal a ScenarioError that names
the setting.
"""

import dataclasses
import math

from pydrake.systems.analysis import GetIntegrationSchemes

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.settings import (
    ControllerKind,
    ControllerSettings,
    MotionSettings,
    Scenario,
    WireSettings,
)
from drake_sdre.model.cartesian_path import PathKind

__all__ = [
    "MAX_STEPS_PER_TRIAL",
    "MIN_ACCURACY",
    "MIN_REALTIME_RATE",
]


_SCALAR_WORDS = {int: "a whole number", float: "a number", bool: "true or false",
                 str: "text"}


def _is_scalar(value, kind: type) -> bool:
    """Whether ``value`` (as YAML gave it) is a ``kind`` setting's value: a bool is no
    number, a whole number is a number, and a number may come as text that reads as one
    (YAML 1.1 reads ``1e-9`` as text; Drake's typed loader reads it as the number)."""
    if kind is bool or isinstance(value, bool):
        return kind is bool and isinstance(value, bool)
    if kind is str:
        return isinstance(value, str)
    if isinstance(value, str):
        try:
            kind(value)
        except ValueError:
            return False
        return True
    return isinstance(value, int) if kind is int else isinstance(value, int | float)


def _shown(value) -> str:
    """A value as the user gave it, at most 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _non_finite(value) -> bool:
    if isinstance(value, list):
        return any(_non_finite(item) for item in value)
    return isinstance(value, float) and not math.isfinite(value)


def _check(scenario: Scenario) -> None:
    for key, value in scenario.settings().items():
        if _non_finite(value):  # summary.json, like any JSON, cannot hold them either
            raise ScenarioError(f"{key} must be finite, got {value}")
    if scenario.trials < 1:
        raise ScenarioError(f"trials must be >= 1, got {scenario.trials}")
    positive = {"t_final": scenario.t_final, "grid_step": scenario.grid_step,
                "simulator.accuracy": scenario.simulator.accuracy,
                "simulator.max_step_size": scenario.simulator.max_step_size,
                **{f"divergence.{key}": value
                   for key, value in dataclasses.asdict(scenario.divergence).items()}}
    for key, value in positive.items():
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{key} must be > 0, got {value}")
    if scenario.simulator.integration_scheme not in GetIntegrationSchemes():
        raise ScenarioError(f"simulator.integration_scheme must be one of "
                            f"{', '.join(GetIntegrationSchemes())}; got "
                            f"{scenario.simulator.integration_scheme!r}")
    scenario.model.source()
    scenario.model.controller_source()
    if scenario.grid_step > scenario.t_final:
        raise ScenarioError("grid_step must not exceed t_final")
    for key, value in (("controller.sample_period", scenario.controller.sample_period),
                       ("model.plant_time_step", scenario.model.plant_time_step),
                       ("motion.trajectory_duration", scenario.motion.trajectory_duration)):
        if not (math.isfinite(value) and value >= 0):
            raise ScenarioError(f"{key} must be >= 0, got {value}")
    if scenario.motion.trajectory_duration > scenario.t_final:
        raise ScenarioError("motion.trajectory_duration must not exceed t_final")
    _check_path(scenario.motion)
    _check_bench(scenario)
    _check_warm_start(scenario.controller)
    _check_step_counts(scenario)
    _check_wire(scenario.wire)


def _check_path(motion: MotionSettings) -> None:
    if not motion.path:
        return
    kinds = [kind.value for kind in PathKind]
    if motion.path not in kinds:
        raise ScenarioError(f"motion.path must be one of {', '.join(kinds)} (or empty), got "
                            f"{motion.path!r}")
    if motion.trajectory_duration <= 0:
        raise ScenarioError("motion.path needs motion.trajectory_duration > 0 (the time to "
                            "run it)")
    if not (math.isfinite(motion.path_knot_step) and motion.path_knot_step > 0):
        raise ScenarioError(f"motion.path_knot_step must be > 0, got {motion.path_knot_step}")
    if motion.path == PathKind.LINE and len(motion.target) != 3:
        raise ScenarioError("motion.path line needs motion.target (x, y, z)")
    if motion.path == PathKind.WAYPOINTS and not motion.waypoints:
        raise ScenarioError("motion.path waypoints needs motion.waypoints (points x, y, z)")


def _check_wire(wire: WireSettings) -> None:
    positive = ("status_period", "return_duration", "return_bandwidth",
                "rest_position_tolerance", "rest_velocity_tolerance", "return_timeout",
                "status_timeout", "watchdog_time")
    for key in positive:
        value = getattr(wire, key)
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"wire.{key} must be > 0, got {value}")
    for key in ("rest_time", "latency", "latency_jitter", "return_inertia_floor"):
        value = getattr(wire, key)
        if not (math.isfinite(value) and value >= 0):
            raise ScenarioError(f"wire.{key} must be >= 0, got {value}")
    for key in ("status_channel", "command_channel"):
        if not getattr(wire, key).strip():
            raise ScenarioError(f"wire.{key} must name a channel")
    if wire.status_channel == wire.command_channel:
        raise ScenarioError("wire.status_channel and wire.command_channel must differ")


# The most steps a trial may take at a fixed period or step bound: beyond it a trial runs
# for hours (a mistyped period), which a batch cannot tell from a hang.
MAX_STEPS_PER_TRIAL = 10**7
MIN_ACCURACY = 1e-12  # below it the integrator's steps shrink to rounding
MIN_REALTIME_RATE = 1e-3  # a paced trial slower than this takes hours to days


def _check_step_counts(scenario: Scenario) -> None:
    periods = {"controller.sample_period": scenario.controller.sample_period,
               "model.plant_time_step": scenario.model.plant_time_step,
               "simulator.max_step_size": scenario.simulator.max_step_size}
    if scenario.bench.irregular_sampling:
        periods["bench.sample_tick"] = scenario.bench.sample_tick
    for key, period in periods.items():
        if period > 0 and scenario.t_final / period > MAX_STEPS_PER_TRIAL:
            raise ScenarioError(
                f"{key} = {period:g} s gives {scenario.t_final / period:.3g} steps per "
                f"{scenario.t_final:g} s trial, more than {MAX_STEPS_PER_TRIAL:.0e}; "
                "raise it or shorten t_final")
    if scenario.simulator.accuracy < MIN_ACCURACY:
        raise ScenarioError(f"simulator.accuracy must be >= {MIN_ACCURACY:g}, got "
                            f"{scenario.simulator.accuracy:g}")
    rate = scenario.simulator.target_realtime_rate
    if rate != 0 and not rate >= MIN_REALTIME_RATE:
        raise ScenarioError(f"simulator.target_realtime_rate must be 0 (as fast as it can) "
                            f"or >= {MIN_REALTIME_RATE:g}, got {rate:g} (a trial of "
                            f"{scenario.t_final:g} s would take {scenario.t_final / rate:.3g} s)"
                            if rate > 0 else
                            f"simulator.target_realtime_rate must be 0 (as fast as it can) or "
                            f">= {MIN_REALTIME_RATE:g}, got {rate:g}")


def _check_warm_start(controller: ControllerSettings) -> None:
    if controller.warm_start and controller.kind is not ControllerKind.SDDRE:
        raise ScenarioError(f"controller.warm_start is the SDDRE controller's Riccati solve; "
                            f"controller.kind is {str(controller.kind)!r}")


def _check_bench(scenario: Scenario) -> None:
    bench, controller = scenario.bench, scenario.controller
    try:
        bench.effects()
        timing = bench.timing()
    except ValueError as error:
        raise ScenarioError(f"bench: {error}") from None
    if (bench.encoder_counts or timing is not None) and controller.sample_period == 0:
        raise ScenarioError("bench.encoder_counts and bench.irregular_sampling need a sampled "
                            "controller (controller.sample_period > 0)")
    if timing is None:
        return
    if controller.kind is not ControllerKind.SDDRE:
        raise ScenarioError("bench.irregular_sampling needs the SDDRE controller")
    nominal = timing.samples * controller.sample_period
    if abs(nominal - scenario.t_final) > 1e-9 * scenario.t_final:
        raise ScenarioError(f"under bench.irregular_sampling t_final must be samples x "
                            f"controller.sample_period = {nominal:g} s (the controller's "
                            f"nominal clock), got {scenario.t_final:g}")
    ticks = controller.sample_period / timing.tick
    if abs(ticks - round(ticks)) > 1e-9 * ticks:
        raise ScenarioError(f"controller.sample_period {controller.sample_period} is not a "
                            f"whole number of bench.sample_tick {timing.tick}")
