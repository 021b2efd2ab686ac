"""The ``drake-sdre`` command line (docs/method.md §12).

Exit codes: 0 when everything ran and every trial (every point) finished "ok"; 1 when
something ran and failed (a failed or diverged trial, a failed sweep point, results that
could not be written), with one line naming it and where its record is; 2 for bad input,
refused before anything runs; 128 + the signal for an interrupt (130 Ctrl-C, 143 SIGTERM,
129 SIGHUP), which keeps the finished work and leaves nothing unfinished.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

from drake_sdre import __version__
from drake_sdre.core._threads import limit_blas_threads

__all__ = [
    "main",
]


class _ArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str):
        sys.stderr.write(f"drake-sdre: {message}\n")
        raise SystemExit(2)


_LOGS = ("all", "first_last", "none")  # drake_sdre.experiments.trials.KeptLogs


def _build_parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(prog="drake-sdre", description=__doc__)
    parser.add_argument("--version", action="version", version=f"drake-sdre {__version__}")
    commands = parser.add_subparsers(dest="command", required=True,
                                     parser_class=_ArgumentParser)
    commands.add_parser("list", help="list the scenarios")
    run = commands.add_parser("run", help="run a scenario (or a series of them)")
    run.add_argument("scenario", help="a shipped scenario's name, or a scenario file "
                                      "(NAME.yaml; its base: may name a shipped scenario)")
    run.add_argument("--trials", type=int, help="override the number of trials")
    run.add_argument("--out", type=Path, help="output folder (default results/SCENARIO)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a setting (YAML value); repeatable")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--html", action="store_true",
                     help="also write animation.html (Meshcat, plays offline)")
    run.add_argument("--logs", choices=_LOGS, default="all",
                     help="whose logs history.npz keeps: every trial's (default), the first "
                          "and the last trial's, or none (the records alone)")
    run.add_argument("--resume", action="store_true",
                     help="carry on an unfinished run in --out from its last finished trial")
    sweep = commands.add_parser("sweep", help="run the cartesian product of settings")
    sweep.add_argument("scenario")
    sweep.add_argument("--param", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="a swept setting and its values (YAML); repeatable")
    sweep.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="a fixed override for every point; repeatable")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1,
                       help="worker processes of a local Dask cluster (1: in this process)")
    where.add_argument("--scheduler", help="the address of an existing Dask scheduler")
    sweep.add_argument("--out", type=Path, required=True, help="the results store")
    sweep.add_argument("--quiet", action="store_true", help="no progress lines")
    sweep.add_argument("--logs", choices=_LOGS, default="all",
                       help="whose logs each point's history.npz keeps (as for run)")
    serve = commands.add_parser(
        "serve", help="run a scenario's trials with the robot on LCM (the Panda driver's "
                      "status and torque commands) or on a Franka robot (libfranka)")
    serve.add_argument("scenario", help="a shipped scenario's name, or a scenario file")
    link = serve.add_mutually_exclusive_group()
    link.add_argument("--lcm", metavar="URL",
                      help="the LCM URL (default LCM's, udpm://239.255.76.67:7667?ttl=0)")
    link.add_argument("--robot", metavar="franka://HOST",
                      help="a Franka robot at HOST through libfranka (pip install "
                           "'drake-sdre[franka]'); ?realtime=ignore without PREEMPT_RT")
    serve.add_argument("--trials", type=int, help="override the number of trials")
    serve.add_argument("--out", type=Path, help="output folder (default results/SCENARIO)")
    serve.add_argument("--resume", action="store_true",
                       help="carry on an unfinished serve run in --out")
    serve.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a setting (YAML value); repeatable")
    serve.add_argument("--quiet", action="store_true", help="no progress lines")
    serve.add_argument("--html", action="store_true", help="also write animation.html")
    serve.add_argument("--logs", choices=_LOGS, default="all",
                       help="whose logs history.npz keeps (as for run)")
    robot = commands.add_parser(
        "sim-robot", help="the scenario's simulated robot on LCM, paced to real time")
    robot.add_argument("scenario", help="a shipped scenario's name, or a scenario file")
    robot.add_argument("--lcm", metavar="URL", help="the LCM URL (as for serve)")
    robot.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a setting (YAML value); repeatable")
    robot.add_argument("--duration", type=float,
                       help="stop after this much of the robot's time (s; default: run "
                            "until interrupted)")
    model = commands.add_parser("model", help="print a model summary (bodies, masses, M(q))")
    model.add_argument("model_file", nargs="?", default="spherical_3dof.urdf",
                       help="a model file (URDF, SDFormat, MJCF), a package:// URL, or the "
                            "name of a shipped model")
    model.add_argument("--robot", help="the robot's model instance, for a file that holds "
                                       "several models (a world)")
    model.add_argument("--literal-inertias", action="store_true",
                       help="apply the source's literal inertia table (the 3-DoF arm)")
    model.add_argument("--package", action="append", default=[], metavar="NAME=FOLDER",
                       help="map a ROS package the file names (model.packages); repeatable")
    model.add_argument("--weld", metavar="LINK", help="weld this link to the world")
    model.add_argument("--actuate", choices=("transmissions", "all"), default=None,
                       help="which joints get actuators (model.actuate)")
    model.add_argument("--lock", action="append", default=[], metavar="JOINT=POSITION",
                       help="hold a joint fixed (model.locked_joints); repeatable")
    model.add_argument("--strict", action="store_true", help="Drake's strict parsing")
    model.add_argument("--end-effector", metavar="BODY", help="the end-effector body")
    bench = commands.add_parser("bench", help="print the performance table")
    bench.add_argument("--repeats", type=int, default=2000, help="calls per timing")
    bench.add_argument("--trial-repeats", type=int, default=3,
                       help="regulation trials per model (the median is reported)")
    bench.add_argument("--batch", type=int, default=0,
                       help="also run N trials on one diagram and report the RSS growth")
    bench.add_argument("--json", action="store_true", help="print the data as JSON")
    bench.add_argument("--against", type=Path, metavar="CHECKOUT",
                       help="instead, time the default trials alternating this code and the "
                            "drake-sdre checkout at CHECKOUT (its root folder)")
    bench.add_argument("--rounds", type=int, default=4, help="alternations for --against")
    kernels = commands.add_parser(
        "kernels", help="compile the controller's kernels now (numba; cached on disk)")
    kernels.add_argument("--status", action="store_true",
                         help="only say whether they are compiled and which path runs")
    return parser


def _pairs(texts: list[str], option: str, convert) -> dict:
    from drake_sdre.core.errors import ScenarioError

    pairs = {}
    for text in texts:
        key, separator, value = text.partition("=")
        if not separator or not key:
            raise ScenarioError(f"{option} takes NAME=VALUE, got {text!r}")
        try:
            pairs[key] = convert(value)
        except ValueError:
            raise ScenarioError(f"{option} {key}: bad value {value!r}") from None
    return pairs


def _print_model(arguments) -> None:
    from drake_sdre.model.dynamics import ManipulatorModel, literal_spherical_arm_inertias
    from drake_sdre.model.model_loading import ModelSource

    overrides = literal_spherical_arm_inertias() if arguments.literal_inertias else None
    source = ModelSource(arguments.model_file, packages=_pairs(arguments.package, "--package",
                                                               str),
                         strict=arguments.strict, weld=arguments.weld,
                         actuate=arguments.actuate or "transmissions",
                         locked_joints=_pairs(arguments.lock, "--lock", float))
    print(ManipulatorModel.from_file(source, inertia_overrides=overrides, robot=arguments.robot,
                                     end_effector=arguments.end_effector).summary())


def _list() -> None:
    from drake_sdre.experiments.scenario_loading import load_scenario, scenario_names
    from drake_sdre.experiments.series import load_series

    for name in scenario_names():
        series = load_series(name)
        if series is None:
            description = load_scenario(name).description
        else:
            description = f"series of {len(series[1])} runs"
        print(f"{name:<26} {description}")


class _Signalled(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like Ctrl-C so that every clean-up of an interrupt runs."""

    def __init__(self, number: int):
        super().__init__(signal.Signals(number).name)
        self.number = number


def _raise_signalled(number: int, frame) -> None:
    raise _Signalled(number)


_swallowed: list[int] = []  # the signal a finalizer swallowed, to raise again


def _raise_swallowed(number: int, frame) -> None:
    """SIGALRM's handler while a command runs: raises the swallowed signal again."""
    if _swallowed:
        again = _swallowed.pop()
        raise KeyboardInterrupt() if again == signal.SIGINT else _Signalled(again)


def _redeliver_swallowed_interrupt(unraisable) -> None:
    """A ``sys.unraisablehook``: where a signal's exception was raised inside a finalizer
    (a weakref callback, a ``__del__``), Python swallows it and prints "Exception ignored";
    it is raised again instead, 10 ms later (now, it would be raised inside the finalizer
    still), by SIGALRM's handler from a timer of the kernel's (a thread's timer can be
    starved of the interpreter lock while the plots are drawn, and the run went on), so
    that it interrupts the command where it can; swallowed again, it comes back here.
    Outside the main thread (no handlers there) a thread sends the signal again. Anything
    else goes to Python's own hook."""
    error = unraisable.exc_value
    if not isinstance(error, KeyboardInterrupt):
        sys.__unraisablehook__(unraisable)
        return
    number = getattr(error, "number", signal.SIGINT)
    if signal.getsignal(signal.SIGALRM) is _raise_swallowed:
        _swallowed[:] = [number]
        signal.setitimer(signal.ITIMER_REAL, 0.01)
    else:
        resend = threading.Timer(0.01, os.kill, args=(os.getpid(), number))
        resend.daemon = True
        resend.start()


def _interrupted(interrupt: KeyboardInterrupt, kept: str) -> SystemExit:
    """The one line and the exit code (128 + the signal) of an interrupted command."""
    number = getattr(interrupt, "number", signal.SIGINT)
    print(f"drake-sdre: interrupted ({signal.Signals(number).name}); {kept}", file=sys.stderr)
    return SystemExit(128 + number)


def _write_failed(error: OSError, out: Path, command: str | None = None) -> SystemExit:
    """The one line (the folder, the cause and what ``command``, "run" or "serve", kept of
    its trials) and exit code 1 of a write that failed."""
    from drake_sdre.core.errors import error_detail
    from drake_sdre.results.store import leftover_staging

    where = error.filename2 or error.filename or out  # a move: the destination refused
    left = leftover_staging(out)
    kept = (f"the folder refused the removal of the empty {', '.join(left)} (remove it "
            "by hand)" if left else "nothing half-written is left")
    if command is not None and _stored_trials(out, command):
        kept += f"; {_kept_trials(out, command)}"
    print(f"drake-sdre: cannot write the results to {out} ({where}: "
          f"{error_detail(error)}); {kept}", file=sys.stderr)
    return SystemExit(1)


def _report_failures(out: Path) -> int:
    """0, or 1 with one line naming the first failure stored under ``out`` and its record."""
    from drake_sdre.results.store import stored_failures

    failures = stored_failures(out)
    if not failures:
        return 0
    more = f" (and {len(failures) - 1} more, in the table)" if len(failures) > 1 else ""
    print(f"drake-sdre: {failures[0]}{more}", file=sys.stderr)
    return 1


def _overrides(arguments) -> dict:
    """The settings ``--set`` and ``--trials`` override."""
    from drake_sdre.core.errors import ScenarioError
    from drake_sdre.experiments.scenario_loading import parse_override

    overrides = dict(parse_override(text) for text in arguments.set)
    if arguments.trials is not None:
        if arguments.trials < 1:
            raise ScenarioError(f"--trials must be >= 1, got {arguments.trials}")
        overrides["trials"] = arguments.trials
    return overrides


def _run(arguments) -> int:
    from drake_sdre.apps import study
    from drake_sdre.experiments.scenario_loading import scenario_label

    overrides = _overrides(arguments)
    out = arguments.out or Path("results") / scenario_label(arguments.scenario)
    try:
        table = study.run_named(arguments.scenario, overrides, out, quiet=arguments.quiet,
                                html=arguments.html, kept=arguments.logs,
                                resume=arguments.resume)
    except KeyboardInterrupt as interrupt:
        raise _interrupted(interrupt, _kept_trials(out, "run")) from None
    except OSError as error:
        raise _write_failed(error, out, "run") from None
    if table is not None:
        print(table)
    print(f"results written to {out.resolve()}")
    return _report_failures(out)


def _serve(arguments) -> int:
    from drake_sdre.apps.progress import ProgressBar
    from drake_sdre.core.errors import RobotUnreachableError, WireError
    from drake_sdre.experiments.scenario_loading import load_scenario, scenario_label
    from drake_sdre.wire.serve import serve

    scenario = load_scenario(arguments.scenario, _overrides(arguments))
    out = arguments.out or Path("results") / scenario_label(arguments.scenario)
    progress = None if arguments.quiet else ProgressBar(f"serve {scenario.name}")
    try:
        serve(scenario, out, lcm_url=arguments.lcm, robot_url=arguments.robot,
              resume=arguments.resume, progress=progress, html=arguments.html,
              kept=arguments.logs)
    except KeyboardInterrupt as interrupt:
        raise _interrupted(interrupt, _kept_trials(out, "serve")) from None
    except RobotUnreachableError as error:
        print(f"drake-sdre: {error}", file=sys.stderr)
        return 2
    except WireError as error:
        print(f"drake-sdre: {error}; {_kept_trials(out, 'serve')}", file=sys.stderr)
        return 1
    except OSError as error:
        raise _write_failed(error, out, "serve") from None
    print(f"results written to {out.resolve()}")
    return _report_failures(out)


def _stored_trials(out: Path, command: str) -> int:
    """How many finished trials an unfinished ``command`` ("run" or "serve") stored in
    ``out`` (a series: in its variants' folders)."""
    from drake_sdre.results.trial_store import TrialStore

    try:
        folders = [out, *sorted(path for path in out.iterdir() if path.is_dir())]
    except OSError:  # no folder, or one that cannot be listed
        folders = [out]
    return sum(len(TrialStore(folder, command).trial_files()) for folder in folders)


def _kept_trials(out: Path, command: str) -> str:
    """What a stopped ``command`` kept in ``out``, in a few words."""
    count = _stored_trials(out, command)
    if count == 0:
        return f"no trial finished; {out} is as it was"
    return (f"{out} keeps the {count} finished trial{'s' if count > 1 else ''}; "
            "--resume carries on")


def _sim_robot(arguments) -> int:
    from drake_sdre.core.errors import ScenarioError
    from drake_sdre.experiments.scenario_loading import load_scenario, parse_override
    from drake_sdre.wire.serve import run_robot

    if arguments.duration is not None and not arguments.duration > 0:
        raise ScenarioError(f"--duration must be > 0, got {arguments.duration}")
    scenario = load_scenario(arguments.scenario,
                             dict(parse_override(text) for text in arguments.set))
    try:
        report = run_robot(scenario, lcm_url=arguments.lcm, duration=arguments.duration)
    except KeyboardInterrupt as interrupt:
        report = getattr(interrupt, "report", None)
        if report is not None:
            print(report.line(), file=sys.stderr)
        raise _interrupted(interrupt, "the robot stopped") from None
    print(report.line(), file=sys.stderr)
    return 0


def _sweep(arguments) -> int:
    from drake_sdre.apps import sweep
    from drake_sdre.experiments.scenario_loading import parse_override

    params = [sweep.parse_param(text) for text in arguments.param]
    base = dict(parse_override(text) for text in arguments.set)
    try:
        table = sweep.run_sweep(arguments.scenario, params, base, arguments.out,
                                workers=arguments.workers, scheduler=arguments.scheduler,
                                quiet=arguments.quiet, kept=arguments.logs)
    except KeyboardInterrupt as interrupt:
        raise _interrupted(interrupt, "finished points are kept, rerun to resume") from None
    except OSError as error:
        raise _write_failed(error, arguments.out) from None
    print(table)
    print(f"results written to {arguments.out.resolve()}")
    return _report_failures(arguments.out)


def _bench(arguments) -> None:
    import json

    from drake_sdre.apps import bench
    from drake_sdre.core.errors import ScenarioError

    if arguments.repeats < 1 or arguments.trial_repeats < 1 or arguments.batch < 0:
        raise ScenarioError("--repeats and --trial-repeats must be >= 1, --batch >= 0")
    if arguments.against is not None:
        if arguments.rounds < 1:
            raise ScenarioError("--rounds must be >= 1")
        if not (arguments.against / "drake_sdre" / "__init__.py").is_file():
            raise ScenarioError(f"--against {arguments.against}: no drake_sdre package there "
                                "(give a checkout's root folder)")
        data = bench.alternating_comparison(arguments.against, arguments.rounds,
                                            trial_repeats=arguments.trial_repeats)
        print(json.dumps(data, indent=2) if arguments.json else bench.format_comparison(data))
        return
    data = bench.run(arguments.repeats, arguments.trial_repeats, arguments.batch)
    print(json.dumps(data, indent=2) if arguments.json else bench.format_report(data))


def _kernels(arguments) -> None:
    from drake_sdre.control import kernels

    if arguments.status:
        state = "compiled" if kernels.kernels_ready() else "not compiled"
        print(f"kernels: {state} on this machine (markers in {kernels.marker_folder()}); "
              f"this process runs the {kernels.kernel_path()} path")
        return
    print(f"kernels compiled and cached in {kernels.compile_kernels():.1f} s")


def _log_to_stderr() -> None:
    """Warnings (the library's and Drake's) as one line each on stderr, ``drake-sdre: ...``
    (without a handler of its own, pydrake installs Python's default format on its first
    warning)."""
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("drake-sdre: %(message)s"))
        root.addHandler(handler)
        root.setLevel(logging.WARNING)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning as one line, ``drake-sdre: warning: ...`` (no source line)."""
    text = str(message).splitlines()[0] if str(message) else category.__name__
    print(f"drake-sdre: warning: {text}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Runs the command line; returns the exit code (see the module's docstring)."""
    arguments = _build_parser().parse_args(argv)
    _log_to_stderr()
    limit_blas_threads()
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = {number: signal.signal(number, _raise_signalled)
                for number in (signal.SIGTERM, signal.SIGHUP) if in_main_thread}
    if in_main_thread:
        previous[signal.SIGALRM] = signal.signal(signal.SIGALRM, _raise_swallowed)
    shown, warnings.showwarning = warnings.showwarning, _show_warning
    unraisable, sys.unraisablehook = sys.unraisablehook, _redeliver_swallowed_interrupt
    try:
        return _command(arguments)
    finally:  # as they were (main also runs inside other programs: tests, notebooks)
        warnings.showwarning = shown
        sys.unraisablehook = unraisable
        if in_main_thread:
            signal.setitimer(signal.ITIMER_REAL, 0)
            _swallowed.clear()
        for number, handler in previous.items():
            signal.signal(number, handler)


def _command(arguments) -> int:
    """Runs the parsed command; returns the exit code."""
    from drake_sdre.core.errors import ScenarioError, StoreError
    from drake_sdre.model.dynamics import ModelError

    code = 0
    try:
        if arguments.command == "list":
            _list()
        elif arguments.command == "run":
            code = _run(arguments)
        elif arguments.command == "sweep":
            code = _sweep(arguments)
        elif arguments.command == "serve":
            code = _serve(arguments)
        elif arguments.command == "sim-robot":
            code = _sim_robot(arguments)
        elif arguments.command == "bench":
            _bench(arguments)
        elif arguments.command == "kernels":
            _kernels(arguments)
        else:
            _print_model(arguments)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler below
    except (ScenarioError, ModelError, StoreError) as error:
        print(f"drake-sdre: {error}".splitlines()[0], file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader left (| head): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    return code


if __name__ == "__main__":
    sys.exit(main())
