"""coulomb_friction: dry seal friction with stiction (seed 000: F = mu * F_normal).

    F = -F_c * sign(v)                 while sliding
    |F| <= F_s                         while stuck (Karnopp, in the cylinder)

Seed 000 takes F_normal = 4020.8 N (8 bar on the 80 mm bore); the Hopsan reference rig of
the same size uses F_c = 400 N.
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import kernels as K
from ..params import ParamSet, nonneg
from .base import Effect


@dataclass(frozen=True)
class CoulombParams(ParamSet):
    coulomb_force: float = nonneg(400.0, "N", "sliding friction force F_c")
    static_force: float = nonneg(500.0, "N", "breakaway (stiction) force F_s")


class CoulombFriction(Effect):
    name = "coulomb_friction"
    target = "cylinder"
    explanation = "dry seal friction: a constant force against the motion, more to break away"
    signature = "pressure offset against the motion, same size at any speed; a breakaway peak"
    Params = CoulombParams
    fit_params = ("coulomb_force",)

    def kernel_terms(self, t, component) -> bool:
        p = self.params
        t[K.T_FC] += p.coulomb_force
        t[K.T_FS] += max(p.static_force, p.coulomb_force)
        return True


EFFECT = CoulombFriction
