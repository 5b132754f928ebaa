"""viscous_friction: shear of the oil film in the seals and guides, ``F = -b * v``."""

from __future__ import annotations

from dataclasses import dataclass

from .. import kernels as K
from ..params import ParamSet, nonneg
from .base import Effect


@dataclass(frozen=True)
class ViscousParams(ParamSet):
    coefficient: float = nonneg(2000.0, "N s/m", "viscous friction coefficient b")


class ViscousFriction(Effect):
    name = "viscous_friction"
    target = "cylinder"
    explanation = "oil-film shear in seals and guides: a force growing in proportion to speed"
    signature = "pressure offset proportional to velocity, zero at rest"
    Params = ViscousParams

    def kernel_terms(self, t, component) -> bool:
        t[K.T_B] += self.params.coefficient
        return True


EFFECT = ViscousFriction
