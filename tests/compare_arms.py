"""The robot_comparison series on every arm of example-robot-data: the SDDRE and Drake's
InverseDynamicsController, regulation and tracking, five trials each (README, "Your own
robot").

    .venv/bin/python tests/compare_arms.py OUT [ARM ...]

Runs ``drake-sdre run robot_comparison`` with each arm's file, package and gripper into
OUT/ARM and prints one table of every arm's rows (errors in mm).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from example_arms import EXAMPLE_ARMS, arm_settings

from drake_sdre.apps.study import run_named
from drake_sdre.results.tables import millimetres


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("arms", nargs="*", default=list(EXAMPLE_ARMS))
    arguments = parser.parse_args()
    print("| arm | variant | error | trial 1 (mm) | trial 5 (mm) | peak abs(u) (N m) "
          "| ∫uᵀu dt (N² m² s) | s / update | s / trial |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in arguments.arms:
        folder = arguments.out / name
        run_named("robot_comparison", arm_settings(name), folder, quiet=True)
        for row in json.loads((folder / "series.json").read_text())["rows"]:
            measure = "max" if row["learning_measure"] == "max_ee_error_m" else "final"
            update = row["update_time_s"]
            print(f"| {name} | {row['label']} | {measure} "
                  f"| {millimetres(row['learning_errors_m']['1'])} "
                  f"| {millimetres(row['last_learning_error_m'])} "
                  f"| {row['last_peak_torque']:.4g} | {row['last_effort_integral']:.4g} "
                  f"| {'—' if update is None else f'{update:.2f}'} "
                  f"| {row['wall_time_per_trial_s']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
