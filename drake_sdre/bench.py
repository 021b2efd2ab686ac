"""``drake-sdre bench``: per-call timings of the numerics and the accuracy of sddre_gain.

Run it with BLAS limited to one thread (the CLI sets the thread variables before numpy
loads): the matrices are 2N x 2N and threading only adds overhead (DRAKE_NOTES.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from drake_sdre.dynamics import ManipulatorModel, literal_spherical_arm_inertias
from drake_sdre.gains import pd_type_gains, riccati_input_weight
from drake_sdre.model_files import model_path
from drake_sdre.riccati import care, integrate_riccati_ode, sddre_gain

_ARM_STATE = (np.array([0.3, 0.8, -1.2]), np.array([0.5, -1.0, 2.0]))
_Q = 10.0 * np.diag([1, 1, 1, 2, 2, 2])
_R0 = np.eye(3)
_R0_SCALE = 1.1 * np.linalg.norm(_R0, 2)


def median_microseconds(call: Callable[[], object], repeats: int = 2000) -> float:
    """Returns the median wall time of ``call()`` in microseconds over ``repeats`` calls."""
    call()
    samples = np.empty(repeats)
    for index in range(repeats):
        start = time.perf_counter_ns()
        call()
        samples[index] = time.perf_counter_ns() - start
    return float(np.median(samples)) / 1e3


def timing_table(repeats: int = 2000) -> list[tuple[str, float]]:
    """Returns (name, median µs) for the numerics of one gain evaluation on the 3-DoF arm."""
    arm = ManipulatorModel.from_urdf(model_path("spherical_3dof.urdf"),
                                     inertia_overrides=literal_spherical_arm_inertias())
    q, v = _ARM_STATE
    A, B = arm.sdc(q, v)
    R = riccati_input_weight(_R0, _R0_SCALE, _R0_SCALE)
    K = sddre_gain(A, B, _Q, R, 5 * _Q, 1.0)
    M = arm.mass_matrix(q)
    calls = {
        "mass_matrix": lambda: arm.mass_matrix(q),
        "coriolis_matrix": lambda: arm.coriolis_matrix(q, v),
        "sdc": lambda: arm.sdc(q, v),
        "care": lambda: care(A, B, _Q, R),
        "sddre_gain": lambda: sddre_gain(A, B, _Q, R, 5 * _Q, 1.0),
        "pd_type_gains": lambda: pd_type_gains(K, M, _R0 / _R0_SCALE),
    }
    return [(name, median_microseconds(call, repeats)) for name, call in calls.items()]


def accuracy_table() -> list[tuple[str, float]]:
    """Returns (final-weight case, max relative error of sddre_gain vs integration).

    The maximum runs over the arm's SDC at three states and tau in {0, 1e-3, 0.3, 2, 25}.
    """
    arm = ManipulatorModel.from_urdf(model_path("spherical_3dof.urdf"))
    R = riccati_input_weight(_R0, _R0_SCALE, _R0_SCALE)
    states = [(np.zeros(3), np.zeros(3)), _ARM_STATE,
              (np.array([-1.5, 0.1, 2.5]), np.array([-2.0, 0.3, -0.7]))]
    finals = {
        "F > K_ss": lambda K_ss: K_ss + np.eye(6),
        "F = K_ss": lambda K_ss: K_ss,
        "F = 0": lambda K_ss: np.zeros((6, 6)),
        "F < K_ss": lambda K_ss: 0.5 * K_ss,
        "F = 5 Q": lambda K_ss: 5 * _Q,
    }
    rows = []
    for label, make_final in finals.items():
        worst = 0.0
        for q, v in states:
            A, B = arm.sdc(q, v)
            F = make_final(care(A, B, _Q, R))
            for tau in (0.0, 1e-3, 0.3, 2.0, 25.0):
                reference = integrate_riccati_ode(A, B, _Q, R, F, tau)
                scale = np.linalg.norm(reference)
                error = np.linalg.norm(sddre_gain(A, B, _Q, R, F, tau) - reference)
                worst = max(worst, error / (scale if scale > 0 else 1.0))
        rows.append((label, worst))
    return rows


def report(repeats: int = 2000) -> str:
    """Returns the benchmark's printed table."""
    lines = ["per-call time, 3-DoF arm (median, one thread)", f"{'call':<18}{'µs':>10}"]
    lines += [f"{name:<18}{micros:>10.1f}" for name, micros in timing_table(repeats)]
    lines += ["", "sddre_gain vs DOP853 integration of [E5] (rtol 1e-13), arm SDC",
              f"{'case':<18}{'max rel. error':>16}"]
    lines += [f"{label:<18}{error:>16.2e}" for label, error in accuracy_table()]
    return "\n".join(lines)


if __name__ == "__main__":
    print(report())
