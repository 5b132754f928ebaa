"""chamber_air: free air trapped in the cylinder chambers (pockets at the ports, the
cushions, a badly bled cylinder) softens them at low pressure, without aerating the flow.

The chamber's capacitance with a volume fraction ``x_c0`` of free air at ``p_c0``
(isothermal air, Merritt eq. 2-27; Jelali & Kroll, *Hydraulic Servo-systems*, sec. 3.2)::

    C = V / Be_oil + V x_c(p)/p,    x_c(p) = (x_c0 p_c0/p) / s(p),   s(p) = 1 - x_c0 + x_c0 p_c0/p
    Be_eff(p) = V / C = 1 / (1/Be_oil + x_c(p)/p)                      [Pa]

(``physics.kernels.trapped_air_compressibility``, summed in ``chamber_modulus``), with V the
chamber's current volume [m^3], p its absolute pressure [Pa]. The air stays in the chamber:
the oil the hose delivers occupies its own volume there, so in a steady motion the rod's
speed is still ``Q / A`` -- chamber air shows only where the pressure changes (a slower,
rounded build-up after a valve switching, a softer, lower-frequency ringing, a delay before
motion), never as a steady slow-down.

That is what tells it from ``entrained_air``, air dispersed in all the oil: there the hoses'
oil is aerated too and the pump draws air with the oil, so its delivery at outlet pressure
is ``s(p)/s(p_in)`` of the swept volume and a steady extension is slower (2-4 % at
x0 = 0.036). Both may be enabled: their compliances add in the chambers.

Hosts: the double-acting and the telescopic cylinder (its main chamber; the telescopic
coupling's chamber is not counted). The ram cylinder has this air as its own
``air_fraction`` and the emulated cylinder has no chamber: both are refused by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ...units import P_ATM
from .. import kernels as K
from ..params import ParamSet, param, positive
from .base import Effect


@dataclass(frozen=True)
class ChamberAirParams(ParamSet):
    air_fraction: float = param(0.01, "1", "trapped air volume fraction of each chamber at p0",
                                lo=0.0, hi=0.2)
    reference_pressure: float = positive(P_ATM, "Pa", "p0 (absolute)")


class ChamberAir(Effect):
    name = "chamber_air"
    target = "cylinder"
    hosts = ("cylinder", "telescopic_cylinder")
    instead: ClassVar[dict[str, str]] = {
        "ram_cylinder": "a ram cylinder's chamber air is its own parameter: set "
                        "{component}.air_fraction (volume fraction at ambient pressure) "
                        "instead"}
    explanation = ("air trapped in the cylinder chambers: soft chambers at low pressure, "
                   "the oil delivered is not aerated")
    signature = ("slow, rounded pressure build-up and softer ringing after a switching; "
                 "no steady slow-down of the rod")
    fit_params = ("air_fraction",)
    Params = ChamberAirParams

    def kernel_terms(self, t, component) -> bool:
        t[K.T_CAIR_X0] = self.params.air_fraction
        t[K.T_CAIR_P0] = self.params.reference_pressure
        return True


EFFECT = ChamberAir
