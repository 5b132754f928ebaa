"""hose_compliance: elastic hose walls lower the effective bulk modulus of the line
(thin-walled tube, Merritt eq. 2-31):

    1/Be_eff = 1/Be_oil + D / (E_wall * s)

which lowers the wave speed and raises the line's capacitance (more volume to compress).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, positive
from .base import Effect


@dataclass(frozen=True)
class HoseParams(ParamSet):
    wall_modulus: float = positive(2.0e8, "Pa", "effective wall modulus (rubber hose, braided)")
    wall_thickness: float = positive(4.0e-3, "m", "wall thickness s")


class HoseCompliance(Effect):
    name = "hose_compliance"
    target = "hose"
    explanation = "flexible hoses swell under pressure: the lines store more oil"
    signature = "delayed, slower pressure build-up; lower frequency of the line ringing"
    Params = HoseParams
    fit_params = ("wall_modulus",)

    def apply_hose_bulk_modulus(self, bulk_modulus: float, bore: float) -> float:
        p = self.params
        return 1.0 / (1.0 / bulk_modulus + bore / (p.wall_modulus * p.wall_thickness))


EFFECT = HoseCompliance
