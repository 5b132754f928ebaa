"""seal_pressure_friction: seal friction that grows with the pressure it seals.

Packing/lip seals press on the rod and bore harder as the pressure rises (Durfee-Xia, seed
003, eq. 15-18; "packing drag friction", seed 001):

    F = -sign(v) * (F_0 + k_p * (max(p_a - p_atm, 0) + max(p_b - p_atm, 0)))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .. import kernels as K
from ..params import ParamSet, nonneg
from .base import Effect


@dataclass(frozen=True)
class SealParams(ParamSet):
    base_force: float = nonneg(100.0, "N", "friction at zero pressure F_0")
    pressure_coefficient: float = nonneg(2.0e-4, "N/Pa", "k_p: friction per Pa sealed")


class SealPressureFriction(Effect):
    name = "seal_pressure_friction"
    target = "cylinder"
    explanation = "seal friction rising with the pressure behind the seal (packing drag)"
    signature = "friction offset that grows with the chamber pressures; slows loaded motion"
    Params = SealParams
    nests: ClassVar[dict[str, str]] = {
        "coulomb_friction": "pressure_coefficient = 0 (base_force is F_c)"}
    nest_values: ClassVar[dict[str, dict[str, str | float]]] = {
        "coulomb_friction": {"base_force": "coulomb_force", "pressure_coefficient": 0.0}}

    def kernel_terms(self, t, component) -> bool:
        t[K.T_SEAL_F0] += self.params.base_force
        t[K.T_SEAL_KP] += self.params.pressure_coefficient
        return True


EFFECT = SealPressureFriction
