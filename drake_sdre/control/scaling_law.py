"""The scaling-factor law: r of [E16] with the rho2 term of [E34], and its options.

Notation (docs/method.md §§3-5): G = K12 M^-1, beta = G R0 G^T, gamma = ||G||_2, and the
options of docs/method.md §11 a (RiccatiWeight), b (NormOption) and f (RLaw). Pure
numerics: nothing here builds a Drake system.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from drake_sdre.control.gains import spectral_norm, top_singular_triple
from drake_sdre.core import _lapack, _validation

__all__ = [
    "NormOption",
    "RLaw",
    "RLawOptions",
    "RiccatiWeight",
    "ScalingTerms",
    "effective_scaling",
    "r_law_time_to_go",
    "rho1_rate",
    "rho2_rate",
    "riccati_input_weight",
    "riccati_weight_inverse",
    "saturated_rate",
    "scaling_rate",
    "scaling_rate_terms",
    "scaling_terms",
]


class NormOption(enum.StrEnum):
    """Which norm's derivative enters gamma'/gamma in [E16] (docs/method.md §11 b)."""

    SPECTRAL = "spectral"  # gamma = ||G||_2, gamma' = u1^T G' v1 (exact, the default)
    FROBENIUS = "frobenius"  # gamma = ||G||_F, gamma' = tr(G^T G') / ||G||_F (the source's)


class RLaw(enum.StrEnum):
    """The candidates of docs/method.md §11 f for keeping r bounded."""

    LITERAL = "literal"  # [E16] as written
    SATURATION = "saturation"  # [E16], with r' = 0 once r >= r_max and r' > 0 (default)
    EIGENVALUE_FLOOR = "eigenvalue_floor"  # lambda_min(beta) floored at eps * ||beta||_2
    TIME_TO_GO_FLOOR = "time_to_go_floor"  # the r law evaluated at max(tau, tau_min)
    CONSTANT = "constant"  # r = r0 (rho1 = 0 and no rho2): the plain PD-type SDDRE


class RiccatiWeight(enum.StrEnum):
    """Which input weight the Riccati solve uses (docs/method.md §11 a)."""

    CURRENT = "current"  # R = (R0 / r)^-1 at the current r (the default)
    NOMINAL = "nominal"  # R_nom = (R0 / r0)^-1; r enters only through R^-1 = R0 / r [E15]


def riccati_weight_inverse(R0: np.ndarray, r: float, r0: float,
                           mode: RiccatiWeight | str = RiccatiWeight.CURRENT) -> np.ndarray:
    """Returns R^-1 of the Riccati solve: R0 / r0 (nominal) or R0 / r (current)."""
    scale = r0 if RiccatiWeight(mode) is RiccatiWeight.NOMINAL else r
    if not scale > 0:
        raise ValueError(f"the scaling factor must be > 0, got {scale}")
    return R0 / scale


def riccati_input_weight(R0: np.ndarray, r: float, r0: float,
                         mode: RiccatiWeight | str = RiccatiWeight.CURRENT) -> np.ndarray:
    """Returns the input weight R for the Riccati solve: (R0 / r0)^-1 or (R0 / r)^-1."""
    return np.linalg.inv(riccati_weight_inverse(R0, r, r0, mode))


@dataclass(frozen=True)
class RLawOptions:
    """The settings of the scaling-factor law (docs/method.md §11 b, f).

    Attributes:
        law: the §11 f candidate.
        norm: the norm whose derivative enters gamma'/gamma.
        r_max_over_r0: r_max / r0 of the SATURATION law (> 1).
        eigenvalue_floor: eps of the EIGENVALUE_FLOOR law (relative to ||beta||_2).
        time_to_go_floor: tau_min of the TIME_TO_GO_FLOOR law (s).
    """

    law: RLaw = RLaw.SATURATION
    norm: NormOption = NormOption.SPECTRAL
    r_max_over_r0: float = 2.0
    eigenvalue_floor: float = 1e-2
    time_to_go_floor: float = 0.2

    def __post_init__(self):
        object.__setattr__(self, "law", _validation.choice("r_law", RLaw, self.law))
        object.__setattr__(self, "norm", _validation.choice("norm", NormOption, self.norm))
        for name in ("eigenvalue_floor", "time_to_go_floor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.r_max_over_r0) and self.r_max_over_r0 > 1.0):
            raise ValueError(f"r_max_over_r0 must be finite and > 1, got {self.r_max_over_r0}")

    @property
    def active_eigenvalue_floor(self) -> float:
        """eps of the EIGENVALUE_FLOOR law, 0 (the literal lambda_min) under the others."""
        return self.eigenvalue_floor if self.law is RLaw.EIGENVALUE_FLOOR else 0.0


@dataclass(frozen=True)
class ScalingTerms:
    """beta, beta', gamma, gamma' of docs/method.md §5 at one instant.

    Attributes:
        beta: G R0 G^T (N x N, symmetric PSD).
        beta_dot: alpha + alpha^T with alpha = G' R0 G^T.
        spectral_norm: ||G||_2 (the gamma of [E15] and [E34]).
        gamma: the norm of G selected by NormOption (used in gamma'/gamma of [E16]).
        gamma_dot: the time derivative of ``gamma``.
    """

    beta: np.ndarray
    beta_dot: np.ndarray
    spectral_norm: float
    gamma: float
    gamma_dot: float


def scaling_terms(G, G_dot, R0, norm: NormOption | str = NormOption.SPECTRAL, *,
                  validate: bool = True,
                  top_singular: tuple[float, np.ndarray, np.ndarray] | None = None,
                  ) -> ScalingTerms:
    """Returns beta, beta', gamma, gamma' for G = K12 M^-1 and its time derivative G'.

    Args:
        G: N x N.
        G_dot: N x N, dG/dt along the motion. Under the default Riccati weight (R at
            the current r, docs/method.md §11 a) G depends on r and G' includes r's own
            change; under the nominal weight r is held fixed (docs/method.md §5).
        R0: N x N nominal inverse input weight.
        norm: which norm gamma is (docs/method.md §11 b).
        validate: check shapes and finiteness (skip only for arrays already checked).
        top_singular: (sigma_1, u_1, v_1) of G if the caller has them already.

    Returns:
        The ScalingTerms.
    """
    if validate:
        size = _validation.square_size("G", G)
        G = _validation.as_matrix("G", G, size)
        G_dot = _validation.as_matrix("G_dot", G_dot, size)
        R0 = _validation.as_matrix("R0", R0, size)
    beta = G @ R0 @ G.T
    alpha = G_dot @ R0 @ G.T
    largest, left, right = top_singular_triple(G) if top_singular is None else top_singular
    if NormOption(norm) is NormOption.SPECTRAL:
        gamma = largest
        gamma_dot = float(left @ G_dot @ right) if gamma > 0 else 0.0
    else:
        gamma = float(np.linalg.norm(G, "fro"))
        gamma_dot = float(np.sum(G * G_dot)) / gamma if gamma > 0 else 0.0
    return ScalingTerms(0.5 * (beta + beta.T), alpha + alpha.T, largest, gamma, gamma_dot)


def rho1_rate(r: float, rho1: float, terms: ScalingTerms, eigenvalue_floor: float = 0.0) -> float:
    """Returns the first term of [E16]: rho1 r ||beta' - (gamma'/gamma) beta||_2 / lambda_min(beta).

    Args:
        r: the current scaling factor.
        rho1: the gain rho1 >= 0.
        terms: the ScalingTerms.
        eigenvalue_floor: eps >= 0; lambda_min(beta) is replaced by
            max(lambda_min(beta), eps ||beta||_2) (0 keeps the literal law).

    Returns:
        The rate (1/s); 0 where the numerator vanishes (G = 0 included), ``inf`` where
        lambda_min(beta) = 0 and the numerator does not.
    """
    if rho1 == 0.0:
        return 0.0
    ratio = terms.gamma_dot / terms.gamma if terms.gamma > 0 else 0.0
    numerator = spectral_norm(terms.beta_dot - ratio * terms.beta)
    if numerator == 0.0:
        return 0.0
    eigenvalues = _lapack.symmetric_eigenvalues(terms.beta)
    smallest = max(float(eigenvalues[0]), eigenvalue_floor * float(np.max(np.abs(eigenvalues))))
    if smallest <= 0.0:
        return math.inf
    return rho1 * r * numerator / smallest


def rho2_rate(r: float, r0: float, rho2_bar: float, terms: ScalingTerms, e, e_dot,
              damping_min: float, *, validate: bool = True) -> float:
    """Returns [E34]: -rho2_bar 2 gamma / (1 + e^T beta e) lambda_min(D_f) ||e'||^2 (r - r0) / r.

    gamma here is ||G||_2 whatever NormOption is selected.

    Args:
        r: the current scaling factor (> 0).
        r0: its initial value.
        rho2_bar: the gain >= 0 (0 removes the term).
        terms: the ScalingTerms.
        e: position error q - q_d.
        e_dot: velocity error q' - q'_d.
        damping_min: lambda_min(D_f).
        validate: check e, e' (skip only for vectors already checked).
    """
    if rho2_bar == 0.0:
        return 0.0
    if validate:
        size = terms.beta.shape[0]
        e = _validation.as_vector("e", e, size)
        e_dot = _validation.as_vector("e_dot", e_dot, size)
    return (-rho2_bar * 2.0 * terms.spectral_norm / (1.0 + float(e @ terms.beta @ e))
            * damping_min * float(e_dot @ e_dot) * (r - r0) / r)


def effective_scaling(r: float, r0: float, options: RLawOptions) -> float:
    """Returns the r that acts: min(r, r_max) under SATURATION (exact even where the
    integrator's last step overshoots r_max), r otherwise."""
    if options.law is RLaw.SATURATION:
        return min(r, options.r_max_over_r0 * r0)
    return r


def r_law_time_to_go(time_to_go: float, options: RLawOptions) -> float:
    """Returns the time-to-go at which the r law's gains are evaluated (§11 f)."""
    if options.law is RLaw.TIME_TO_GO_FLOOR:
        return max(time_to_go, options.time_to_go_floor)
    return time_to_go


def scaling_rate_terms(r: float, r0: float, rho1: float, rho2_bar: float,
                       terms: ScalingTerms, e, e_dot, damping_min: float,
                       options: RLawOptions, *, validate: bool = True) -> tuple[float, float]:
    """Returns the two terms of r' = (rho1 term of [E16]) + (rho2 of [E34]) under the law.

    Both are 0 under CONSTANT; the EIGENVALUE_FLOOR law floors lambda_min(beta) in the
    first. (The SATURATION law acts on their sum, in ``scaling_rate``.)
    """
    if options.law is RLaw.CONSTANT:
        return 0.0, 0.0
    return (rho1_rate(r, rho1, terms, options.active_eigenvalue_floor),
            rho2_rate(r, r0, rho2_bar, terms, e, e_dot, damping_min, validate=validate))


def scaling_rate(r: float, r0: float, rho1: float, rho2_bar: float, terms: ScalingTerms,
                 e, e_dot, damping_min: float, options: RLawOptions) -> float:
    """Returns r' of [E16] with the rho2 term of [E34], under the chosen §11 f candidate.

    For TIME_TO_GO_FLOOR the caller builds ``terms`` from the gains at
    ``r_law_time_to_go(tau, options)``; the rate formula itself is the literal one.
    """
    return saturated_rate(r, r0, sum(scaling_rate_terms(
        r, r0, rho1, rho2_bar, terms, e, e_dot, damping_min, options)), options)


def saturated_rate(r: float, r0: float, rate: float, options: RLawOptions) -> float:
    """r' = 0 under SATURATION once r >= r_max and the rate is positive; ``rate`` otherwise."""
    if options.law is RLaw.SATURATION and r >= options.r_max_over_r0 * r0 and rate > 0.0:
        return 0.0
    return rate
