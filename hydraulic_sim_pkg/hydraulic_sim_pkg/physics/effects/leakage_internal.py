"""internal_leakage: laminar flow across the piston seal, chamber A to chamber B.

    q = K_i * (p_a - p_b) * mu_ref / mu        (Hagen-Poiseuille gap flow, Merritt eq. 6-39)

K_i at the reference viscosity; a thinner (hotter) oil leaks more.
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import kernels as K
from ..params import ParamSet, nonneg, positive
from .base import CHAMBERED, Effect


@dataclass(frozen=True)
class InternalLeakageParams(ParamSet):
    coefficient: float = nonneg(2.0e-12, "m^3/(s Pa)", "leakage conductance K_i")
    reference_viscosity: float = positive(6.83e-5, "m^2/s", "viscosity at which K_i holds")


class InternalLeakage(Effect):
    name = "internal_leakage"
    target = "cylinder"
    hosts = CHAMBERED
    explanation = "worn piston seal: oil flows from the high- to the low-pressure chamber"
    signature = "speed lower than pump flow over area, in proportion to the load pressure; "\
        "drift at rest"
    Params = InternalLeakageParams
    fit_params = ("coefficient",)

    def kernel_terms(self, t, component) -> bool:
        p = self.params
        nu = self.fluid.kinematic_viscosity if self.fluid else p.reference_viscosity
        t[K.T_LEAK_I] += p.coefficient * p.reference_viscosity / nu
        return True


EFFECT = InternalLeakage
