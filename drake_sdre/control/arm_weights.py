"""Weights sized to the arm: Q, R0 and F from its mass matrix, damping and a bandwidth.

Pure numerics (docs/method.md §16). With the effective inertia N = M̄ + c D_f / ω
(M̄ the mass matrix along the motion, c = 1 / (4 ζ): K_SD adds half the arm's damping),
R0 = N / ‖N‖₂, r0 and κ = r0 ‖N‖₂:

    Q11 = κ ω⁴ N,   Q22 = κ ((h² - 2ω²) M̄ + (h² c / ω + 2h) D_f),   h = 2 ζ ω,
    F   = [[κ (ω² D_f + h ω² N), κ ω² M̄], [κ ω² M̄, κ h M̄]],

F being the stabilising solution of the algebraic Riccati equation [E4] of the SDC pair
[E7] at M = M̄, C = 0. There G = K12 M⁻¹ = κ ω² I and K22 M⁻¹ = κ h I are multiples of
the identity, so the PD-type gains [E15] are exactly K_SP = ω² N and K_SD = h N at r = r0,
and the loop M̄ ë + (D_f + h N) ė + ω² N e = 0 has every undamped joint at ω with the
damping ratio ζ, whatever its inertia.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_sdre.core import _validation

__all__ = [
    "DAMPING_FACTOR",
    "EFFORT_SHARE",
    "FEEDBACK_DAMPING_SHARE",
    "ArmWeights",
    "arm_weights",
    "effort_bandwidth",
    "fastest_mode",
    "mass_along_path",
    "speed_bound",
]

# The ratio of the loop's fastest allowed mode to 1 / h (a sampled controller) or to the
# G' filter's pole 1 / tau_d (a continuous one), and the bandwidth's share of that bound.
SPEED_BOUND_FACTOR = 0.2
BANDWIDTH_SHARE = 0.5
# The share of each joint's effort left after gravity that the first command may use.
EFFORT_SHARE = 0.5
# K_SD's damping part 2 ζ c D_f is this share of the arm's own damping (c = share / 2ζ):
# a sampled loop stays stable on a joint whose damping dominates its inertia over one
# period only while K_SD < D_f there, and its fast mode is then DAMPING_FACTOR d / m.
FEEDBACK_DAMPING_SHARE = 0.5
DAMPING_FACTOR = 1.0 + FEEDBACK_DAMPING_SHARE


@dataclasses.dataclass(frozen=True)
class ArmWeights:
    """The weights of docs/method.md §16 and what they were sized from.

    Attributes:
        Q: 2N x 2N state weight.
        R0: N x N nominal inverse input weight (‖R0‖₂ = 1).
        F: 2N x 2N final weight (the nominal loop's K_ss).
        r0: r(0).
        omega: ω, the undamped joints' natural frequency (rad/s).
        damping_ratio: ζ.
        effective_inertia: N = M̄ + c D_f / ω, c = 1 / (4 ζ).
        limited_by: why ω is below the asked bandwidth ("effort" or "speed"), or None.
    """

    Q: np.ndarray
    R0: np.ndarray
    F: np.ndarray
    r0: float
    omega: float
    damping_ratio: float
    effective_inertia: np.ndarray
    limited_by: str | None = None

    @property
    def position_gain(self) -> np.ndarray:
        """K_SP of the nominal loop at r = r0: ω² N."""
        return self.omega ** 2 * self.effective_inertia

    @property
    def velocity_gain(self) -> np.ndarray:
        """K_SD of the nominal loop at r = r0: 2 ζ ω N."""
        return 2.0 * self.damping_ratio * self.omega * self.effective_inertia


def speed_bound(sample_period: float, derivative_time_constant: float) -> float:
    """The fastest closed-loop mode (1/s) the weights allow: 0.2 / h for a sampled
    controller, 0.2 / tau_d for a continuous one (docs/method.md §16)."""
    step = sample_period if sample_period > 0 else derivative_time_constant
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"the sample period or tau_d must be > 0, got {step}")
    return SPEED_BOUND_FACTOR / step


def mass_along_path(mass_matrix, poses: np.ndarray) -> np.ndarray:
    """M̄: the mean of M(q) over ``poses`` (P x N, P >= 1), symmetrised.

    Args:
        mass_matrix: q -> M(q).
        poses: the motion's poses, one a row.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    if poses.shape[0] < 1:
        raise ValueError("mass_along_path needs at least one pose")
    mean = sum(np.asarray(mass_matrix(q), dtype=float) for q in poses) / poses.shape[0]
    return 0.5 * (mean + mean.T)


def effort_bandwidth(mean_mass: np.ndarray, damping: np.ndarray, step: np.ndarray,
                     headroom: np.ndarray, damping_ratio: float) -> float:
    """The largest ω (rad/s) whose first command K_SP Δq = (ω² M̄ + ω c D_f) Δq asks no joint
    for more than EFFORT_SHARE of its ``headroom`` (inf where no joint bounds it).

    Args:
        mean_mass: M̄.
        damping: D_f.
        step: Δq, the initial error (N,).
        headroom: each joint's effort limit less the gravity torque along the motion (N,).
        damping_ratio: ζ (c = FEEDBACK_DAMPING_SHARE / (2 ζ)).
    """
    share = _damping_share(damping_ratio)
    quadratic = np.abs(mean_mass @ step)
    linear = share * np.abs(damping @ step)
    best = math.inf
    for a, b, room in zip(quadratic, linear, EFFORT_SHARE * np.asarray(headroom, dtype=float),
                          strict=True):
        if not math.isfinite(room) or a + b == 0.0:
            continue
        if room <= 0.0:
            raise ValueError("gravity alone takes a joint's whole effort limit along the motion")
        # the positive root of a w^2 + b w = room
        best = min(best, 2.0 * room / (b + math.sqrt(b * b + 4.0 * a * room)))
    return best


def arm_weights(mean_mass, damping, bandwidth: float, damping_ratio: float = 0.9,
                r0: float = 1.1, max_omega: float = math.inf,
                effort_omega: float = math.inf) -> ArmWeights:
    """Q, R0 and F sized to the arm (docs/method.md §16).

    Args:
        mean_mass: M̄, the mass matrix along the motion (N x N, symmetric PD).
        damping: D_f (N x N, symmetric PSD).
        bandwidth: the asked natural frequency (Hz), > 0.
        damping_ratio: ζ >= 1/√2 (Q22 >= 0 needs it).
        r0: r(0) > 1 = ‖R0‖₂.
        max_omega: the speed bound's cap on ω (rad/s).
        effort_omega: the effort limits' cap on ω (rad/s, ``effort_bandwidth``).

    Returns:
        ArmWeights with ω = min(2π bandwidth, max_omega, effort_omega).
    """
    size = _validation.square_size("mean_mass", mean_mass)
    mean_mass = _validation.positive_definite(
        "mean_mass", _validation.as_matrix("mean_mass", mean_mass, size))
    damping = _validation.positive_semidefinite(
        "damping", _validation.as_matrix("damping", damping, size))
    if not (math.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth must be finite and > 0 Hz, got {bandwidth}")
    if not (math.isfinite(damping_ratio) and damping_ratio >= 1.0 / math.sqrt(2.0)):
        raise ValueError(f"damping_ratio must be >= 1/sqrt(2) (Q >= 0), got {damping_ratio}")
    if not (math.isfinite(r0) and r0 > 1.0):
        raise ValueError(f"r0 must be > 1 (||R0||_2 = 1), got {r0}")
    asked = 2.0 * math.pi * bandwidth
    omega = min(asked, max_omega, effort_omega)
    limited_by = None
    if omega < asked:
        limited_by = "effort" if effort_omega <= max_omega else "speed"
    share = _damping_share(damping_ratio)
    velocity_factor = 2.0 * damping_ratio * omega
    inertia = mean_mass + share * damping / omega
    scale = float(np.linalg.norm(inertia, 2))
    kappa = r0 * scale
    zero = np.zeros((size, size))
    Q = kappa * np.block([
        [omega ** 4 * inertia, zero],
        [zero, (velocity_factor ** 2 - 2 * omega ** 2) * mean_mass
         + (velocity_factor ** 2 * share / omega + 2 * velocity_factor) * damping]])
    F = kappa * np.block([
        [omega ** 2 * damping + velocity_factor * omega ** 2 * inertia, omega ** 2 * mean_mass],
        [omega ** 2 * mean_mass, velocity_factor * mean_mass]])
    Q, F = 0.5 * (Q + Q.T), 0.5 * (F + F.T)
    return ArmWeights(Q, inertia / scale, F, float(r0), omega, float(damping_ratio), inertia,
                      limited_by)


def _damping_share(damping_ratio: float) -> float:
    """c of N = M̄ + c D_f / ω: K_SD = 2 ζ ω N adds FEEDBACK_DAMPING_SHARE D_f."""
    return FEEDBACK_DAMPING_SHARE / (2.0 * damping_ratio)


def fastest_mode(mass: np.ndarray, coriolis: np.ndarray, damping: np.ndarray,
                 position_gain: np.ndarray, velocity_gain: np.ndarray | None = None) -> float:
    """The largest |λ| (1/s) of the frozen loop [[0, I], [-M⁻¹ K_SP, -M⁻¹ (C + D_f + K_SD)]]
    (the SDC pair [E7] under u_S of [E15]); with no gains (zeros) the open loop's.

    Args:
        mass, coriolis, damping: M(q), C(q, v), D_f.
        position_gain, velocity_gain: K_SP, K_SD.
    """
    size = mass.shape[0]
    if velocity_gain is None:
        velocity_gain = np.zeros((size, size))
    mass_inverse = np.linalg.inv(mass)
    loop = np.zeros((2 * size, 2 * size))
    loop[:size, size:] = np.eye(size)
    loop[size:, :size] = -mass_inverse @ position_gain
    loop[size:, size:] = -mass_inverse @ (coriolis + damping + velocity_gain)
    return float(np.max(np.abs(np.linalg.eigvals(loop))))
