"""The SDDRE controller's tunables (docs/method.md §6): held in a Context, checked once."""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from drake_sdre.control.riccati import RiccatiForm
from drake_sdre.control.scaling_law import RiccatiWeight, RLawOptions, riccati_weight_inverse
from drake_sdre.core import _validation

__all__ = ["FactorRate", "GainMode", "SDDREParameters"]


class GainMode(enum.StrEnum):
    """Which Riccati gain the controller uses (docs/method.md §3)."""

    SDRE = "sdre"  # K = K_ss, the algebraic solution [E4]
    SDDRE = "sddre"  # K(t_f - t) of the differential equation [E5] (the default)


class FactorRate(enum.StrEnum):
    """How the continuous controller estimates G' for the r law (docs/method.md §11 c)."""

    FILTER = "filter"  # the dirty derivative z' = (G - z) / tau_d (the default)
    DIRECTIONAL = "directional"  # a difference of G along the SDC model's predicted motion
    STEPWISE = "stepwise"  # the filter advanced exactly over each integrator step, G held


@dataclasses.dataclass(frozen=True, eq=False)
class SDDREParameters:
    """Every tunable of the SDDRE controller; held in the Context (docs/method.md §6).

    Attributes:
        Q: 2N x 2N state weight, symmetric PSD.
        F: 2N x 2N final-time weight, symmetric PSD.
        R0: N x N nominal inverse input weight, symmetric PD (R^-1 = R0 / r).
        r0: r(0), > ||R0||_2 [E16].
        rho1: the gain of the first term of [E16], >= 0.
        rho2_bar: the gain of [E34], >= 0.
        t_final: t_f (s), > 0.
        gain_mode: SDRE or SDDRE.
        riccati_weight: the input weight of the Riccati solve (docs/method.md §11 a).
        r_law: the r law's candidate and norm options (docs/method.md §11 b, f).
        derivative_time_constant: tau_d of the G' estimator (s), > 0.
        riccati_form: how the frozen Riccati solution is computed (docs/method.md §3).
    """

    Q: np.ndarray
    F: np.ndarray
    R0: np.ndarray
    r0: float
    rho1: float = 1.5
    rho2_bar: float = 0.0
    t_final: float = 4.0
    gain_mode: GainMode = GainMode.SDDRE
    riccati_weight: RiccatiWeight = RiccatiWeight.CURRENT
    r_law: RLawOptions = dataclasses.field(default_factory=RLawOptions)
    derivative_time_constant: float = 5e-3
    riccati_form: RiccatiForm = RiccatiForm.EIGENVECTOR

    def __post_init__(self):
        size = _validation.square_size("R0", self.R0)
        R0 = _validation.positive_definite("R0", _validation.as_matrix("R0", self.R0, size))
        Q = _validation.positive_semidefinite("Q", _validation.as_matrix("Q", self.Q, 2 * size))
        F = _validation.positive_semidefinite("F", _validation.as_matrix("F", self.F, 2 * size))
        for name, value in (("Q", Q), ("F", F), ("R0", R0)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        norm_R0 = float(np.linalg.norm(R0, 2))
        if not (math.isfinite(self.r0) and self.r0 > norm_R0):
            raise ValueError(f"r0 must be > ||R0||_2 = {norm_R0:.6g}, got {self.r0}")
        for name in ("rho1", "rho2_bar"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        for name in ("t_final", "derivative_time_constant"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        object.__setattr__(self, "gain_mode",
                           _validation.choice("gain_mode", GainMode, self.gain_mode))
        object.__setattr__(self, "riccati_weight", _validation.choice(
            "riccati_weight", RiccatiWeight, self.riccati_weight))
        object.__setattr__(self, "riccati_form", _validation.choice(
            "riccati_form", RiccatiForm, self.riccati_form))

    def __copy__(self) -> SDDREParameters:
        return self  # immutable: its arrays are read-only

    def __deepcopy__(self, memo: dict) -> SDDREParameters:
        # A Context clones its parameters; a copy would drop the arrays' read-only flag
        # (and the compiled kernels are typed for read-only weights).
        return self

    @property
    def size(self) -> int:
        """N, the number of generalized coordinates."""
        return self.R0.shape[0]

    def riccati_weight_inverse(self, r: float) -> np.ndarray:
        """R^-1 of the Riccati solve at scaling r: R0 / r, or R0 / r0 under the nominal
        weight (docs/method.md §11 a). R itself is its inverse (the robust form computes it
        only when it is used)."""
        return riccati_weight_inverse(self.R0, r, self.r0, self.riccati_weight)

    def replace(self, **changes) -> SDDREParameters:
        """Returns a copy with ``changes`` applied (and checked)."""
        return dataclasses.replace(self, **changes)
