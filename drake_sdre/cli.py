"""The ``drake-sdre`` command line."""

from __future__ import annotations

import argparse
import sys

from drake_sdre import __version__

# The scenarios of SPEC.md §10; `run` arrives with the diagram and trial loop.
PLANNED_SCENARIOS = (
    "regulation", "regulation_pd", "regulation_sddre_only", "rho2_sweep",
    "payload_mismatch", "payload_bound", "tracking", "final_time_series", "vp_pendulum",
)


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="drake-sdre", description=__doc__)
    parser.add_argument("--version", action="version", version=f"drake-sdre {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("list", help="list the scenarios")
    model = commands.add_parser("model", help="print a model summary (bodies, masses, M(q))")
    model.add_argument("urdf", nargs="?", default="spherical_3dof.urdf",
                       help="a URDF path, or the name of a model in models/")
    model.add_argument("--literal-inertias", action="store_true",
                       help="apply the source's literal inertia table (the 3-DoF arm)")
    bench = commands.add_parser("bench", help="print the performance table")
    bench.add_argument("--repeats", type=int, default=2000, help="calls per timing")
    return parser


def _limit_blas_threads() -> None:
    """One BLAS thread: set before numpy loads (the matrices are tiny, DRAKE_NOTES.md)."""
    import os

    for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(variable, "1")


def _print_model(urdf: str, literal_inertias: bool) -> None:
    from pathlib import Path

    from drake_sdre.dynamics import ManipulatorModel, literal_spherical_arm_inertias
    from drake_sdre.model_files import MODELS_DIRECTORY

    path = Path(urdf) if Path(urdf).exists() else MODELS_DIRECTORY / urdf
    overrides = literal_spherical_arm_inertias() if literal_inertias else None
    print(ManipulatorModel.from_urdf(path, inertia_overrides=overrides).summary())


def main(argv: list[str] | None = None) -> int:
    """Runs the command line; returns the exit code (2 for bad input)."""
    arguments = _build_parser().parse_args(argv)
    if arguments.command == "list":
        print("scenarios (SPEC.md §10; `drake-sdre run` arrives with the trial loop):")
        for name in PLANNED_SCENARIOS:
            print(f"  {name}")
        return 0
    if arguments.command == "bench":
        if arguments.repeats < 1:
            print("drake-sdre: --repeats must be >= 1", file=sys.stderr)
            return 2
        _limit_blas_threads()
        from drake_sdre.bench import report

        print(report(arguments.repeats))
        return 0
    try:
        _print_model(arguments.urdf, arguments.literal_inertias)
    except ValueError as error:
        print(f"drake-sdre: {error}".splitlines()[0], file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
