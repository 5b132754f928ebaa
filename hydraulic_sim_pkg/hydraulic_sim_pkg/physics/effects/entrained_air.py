"""entrained_air: undissolved air in the oil softens it at low pressure (Merritt eq. 2-27).

``1/Be_eff = 1/Be_oil + x(p)/p``, air fraction ``x0`` at ``p0`` compressed isothermally
(``physics.fluid.bulk_modulus_with_air``); acts on the cylinder chambers.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...units import P_ATM
from ..fluid import bulk_modulus_with_air
from ..params import ParamSet, param, positive
from .base import Effect


@dataclass(frozen=True)
class AirParams(ParamSet):
    air_fraction: float = param(0.01, "1", "air volume fraction at p0", lo=0.0, hi=0.2)
    reference_pressure: float = positive(P_ATM, "Pa", "p0 (absolute)")


class EntrainedAir(Effect):
    name = "entrained_air"
    target = "cylinder"
    explanation = "air bubbles in the oil: a much softer fluid until the pressure is high"
    signature = "slow, rounded pressure build-up; delay before motion; lower frequency ringing"
    Params = AirParams

    def bulk_modulus(self, p: float, be: float) -> float:
        return bulk_modulus_with_air(p, be, self.params.air_fraction,
                                     self.params.reference_pressure)


EFFECT = EntrainedAir
