"""entrained_air: undissolved air in the oil softens it at low pressure (Merritt eq. 2-27).

``1/Be_eff = 1/Be_oil + x(p)/p``, ``x(p) = x0 (p0/p) / (1 - x0 + x0 p0/p)``: air fraction
``x0`` at ``p0`` compressed isothermally (``physics.kernels.bulk_modulus``); acts on the
cylinder chambers.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...units import P_ATM
from .. import kernels as K
from ..params import ParamSet, param, positive
from .base import CHAMBERED, Effect


@dataclass(frozen=True)
class AirParams(ParamSet):
    air_fraction: float = param(0.01, "1", "air volume fraction at p0", lo=0.0, hi=0.2)
    reference_pressure: float = positive(P_ATM, "Pa", "p0 (absolute)")


class EntrainedAir(Effect):
    name = "entrained_air"
    target = "cylinder"
    hosts = CHAMBERED
    explanation = "air bubbles in the oil: a much softer fluid until the pressure is high"
    signature = "slow, rounded pressure build-up; delay before motion; lower frequency ringing"
    fit_params = ("air_fraction",)
    Params = AirParams

    def kernel_terms(self, t, component) -> bool:
        t[K.T_AIR_X0] = self.params.air_fraction
        t[K.T_AIR_P0] = self.params.reference_pressure
        return True


EFFECT = EntrainedAir
