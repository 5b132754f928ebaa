"""lugre_friction: the LuGre bristle model (Canudas de Wit et al., 1995; seed 004 fits it).

    g(v)   = F_c + (F_s - F_c) exp(-(v/v_s)^2)
    dz/dt  = v - sigma0 |v| z / g(v)
    F      = -(sigma0 z + sigma1 dz/dt + sigma2 v)

The bristles carry the rod at rest: a small force deflects them by ``F/sigma0`` (presliding),
the rod breaks away when they carry ``g(0) = F_s``, and in steady sliding the force is
``g(v) + sigma2 v``. Each sub-step takes z's exact solution for the step's velocity held
(``physics.kernels.lugre_z``) and the rod's velocity implicit in the whole law
(``kernels.lugre_force``, ``lugre_velocity``: the stuck rod on its bristles is a stiff
spring-mass mode); the stiction of other friction laws on the same cylinder holds the rod
against the drive and the bristles' spring together. Every cylinder kind that takes it
(``cylinder``, ``telescopic``, ``ram_cylinder``, ``emulated_cylinder``) calls these.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .. import kernels as K
from ..params import ParamSet, nonneg, positive
from .base import Effect


@dataclass(frozen=True)
class LuGreParams(ParamSet):
    coulomb_force: float = nonneg(300.0, "N", "Coulomb level F_c")
    static_force: float = nonneg(600.0, "N", "static level F_s")
    stribeck_velocity: float = positive(0.01, "m/s", "Stribeck velocity v_s")
    bristle_stiffness: float = positive(1.0e6, "N/m", "sigma0")
    bristle_damping: float = nonneg(1.0e3, "N s/m", "sigma1")
    viscous_coefficient: float = nonneg(500.0, "N s/m", "sigma2")


class LuGreFriction(Effect):
    name = "lugre_friction"
    target = "cylinder"
    explanation = "seal friction with bristle dynamics: presliding spring, Stribeck, hysteresis"
    signature = "Stribeck-like offset with a lag at reversals and a spring-like start"
    Params = LuGreParams
    #: the steady curve's parameters as Stribeck's (F_c, F_s, v_s; so that the fitted
    #: family contains the fitted Stribeck family but for the bristles) and sigma2
    fit_params = ("coulomb_force", "static_force", "stribeck_velocity", "viscous_coefficient")
    #: rigid bristles (sigma0 -> inf, sigma1 = 0): z follows g(v)/sigma0 at once and the
    #: force is the steady curve g(v) + sigma2 v, Stribeck's law (Canudas de Wit 1995)
    breakaway_params = ("static_force",)
    #: fitted as coulomb_force + an excess >= 0 (g(v) falls from F_s to F_c)
    excess_params: ClassVar[dict[str, str]] = {"static_force": "coulomb_force"}
    nests: ClassVar[dict[str, str]] = {
        "stribeck_friction": "rigid bristles: bristle_stiffness -> inf, bristle_damping = 0 "
                             "(the steady curve g(v) + sigma2 v)",
        "viscous_friction": "coulomb_force = static_force = 0 (g = 0: the bristles carry "
                            "nothing, F = sigma2 v)"}
    nest_values: ClassVar[dict[str, dict[str, str | float]]] = {
        "viscous_friction": {"viscous_coefficient": "coefficient", "coulomb_force": 0.0,
                             "static_force": 0.0}}

    def kernel_terms(self, t, component) -> bool:
        p = self.params
        t[K.T_LG_ON] = 1.0
        t[K.T_LG_FC], t[K.T_LG_FS], t[K.T_LG_VS] = (p.coulomb_force, p.static_force,
                                                   p.stribeck_velocity)
        t[K.T_LG_S0], t[K.T_LG_S1], t[K.T_LG_S2] = (p.bristle_stiffness, p.bristle_damping,
                                                   p.viscous_coefficient)
        return True


EFFECT = LuGreFriction
