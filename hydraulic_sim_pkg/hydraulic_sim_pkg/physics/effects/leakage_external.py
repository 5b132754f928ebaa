"""external_leakage: laminar flow past the rod seal to the outside (drain), from chamber B,
and from chamber A past the head seal:

    q_a = K_a * (p_a - p_atm),  q_b = K_b * (p_b - p_atm)     (each >= 0 out of the chamber)
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import kernels as K
from ..params import ParamSet, nonneg
from .base import CHAMBERED, Effect


@dataclass(frozen=True)
class ExternalLeakageParams(ParamSet):
    coefficient_a: float = nonneg(2.0e-12, "m^3/(s Pa)", "conductance from chamber A")
    coefficient_b: float = nonneg(0.0, "m^3/(s Pa)", "conductance from chamber B")


class ExternalLeakage(Effect):
    name = "external_leakage"
    target = "cylinder"
    hosts = CHAMBERED
    explanation = "oil lost past the seals to the outside: less oil does work"
    signature = "speed lower than expected in proportion to chamber pressure; oil lost for good"
    Params = ExternalLeakageParams
    fit_params = ("coefficient_a",)

    def kernel_terms(self, t, component) -> bool:
        t[K.T_LEAK_A] += self.params.coefficient_a
        t[K.T_LEAK_B] += self.params.coefficient_b
        return True


EFFECT = ExternalLeakage
