"""stribeck_friction: the Stribeck curve of a lubricated seal (Armstrong-Helouvry, 1994).

    F = -sign(v) * (F_c + (F_s - F_c) * exp(-(|v|/v_s)^2)) - b*v
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .. import kernels as K
from ..params import ParamSet, nonneg, positive
from .base import Effect


@dataclass(frozen=True)
class StribeckParams(ParamSet):
    coulomb_force: float = nonneg(300.0, "N", "Coulomb level F_c")
    static_force: float = nonneg(800.0, "N", "static level F_s")
    stribeck_velocity: float = positive(0.01, "m/s", "Stribeck velocity v_s")
    viscous_coefficient: float = nonneg(1000.0, "N s/m", "viscous coefficient b")


class StribeckFriction(Effect):
    name = "stribeck_friction"
    target = "cylinder"
    explanation = "lubricated seal friction: high at breakaway, falling with speed, then viscous"
    signature = "large pressure offset at low speed falling as the speed rises; stick-slip"
    Params = StribeckParams
    fit_params = ("coulomb_force", "static_force", "stribeck_velocity")
    breakaway_params = ("static_force",)
    #: fitted as coulomb_force + an excess >= 0 (the curve falls from F_s to F_c)
    excess_params: ClassVar[dict[str, str]] = {"static_force": "coulomb_force"}
    nests: ClassVar[dict[str, str]] = {
        "coulomb_friction": "static_force = coulomb_force (no breakaway hump) and "
                            "viscous_coefficient = 0"}

    def kernel_terms(self, t, component) -> bool:
        p = self.params
        t[K.T_FC] += p.coulomb_force
        t[K.T_STR_DF] += p.static_force - p.coulomb_force
        t[K.T_STR_VS] = p.stribeck_velocity
        t[K.T_B] += p.viscous_coefficient
        t[K.T_FS] += max(p.static_force, p.coulomb_force)
        return True


EFFECT = StribeckFriction
