"""entrained_air: undissolved air in the oil softens it at low pressure (Merritt eq. 2-27).

``1/Be_eff = 1/Be_oil + x(p)/p``, ``x(p) = x0 (p0/p) / (1 - x0 + x0 p0/p)``: air fraction
``x0`` at ``p0`` compressed isothermally (``physics.kernels.bulk_modulus``); acts on the
cylinder chambers and on the oil of the hoses attached to them.

The air is in all the oil, the hoses' too. On a double-acting or telescopic cylinder the
air of the hose at each port (its oil volume ``V_h = A_line L``) is lumped into that
chamber's capacitance (``physics.kernels.chamber_modulus``)::

    C_a = V_a / Be_oil + (V_a + V_h,a) x(p_a)/p_a

while the TLM hose keeps the oil's wave speed. Where the air matters (low pressure) its
compliance is orders of magnitude above the oil's (x0 = 0.036 at 1 bar: x/p = 3.6e-7 1/Pa
against 1/Be = 1.1e-9 1/Pa), so the hose behaves as a volume at the chamber's pressure and
lumping it at the cylinder end is a good approximation (the valve's restriction sits at the
hose's far end). The whole hose volume goes to the cylinder end: a hose between two
chambers would count it twice (no such rig uses this effect). The ram cylinder keeps its
chamber-only air (its own ``air_fraction``).

The same air is in the oil the pumps draw: a fixed pump's swept volume fills at its inlet
pressure with oil and air, so it delivers ``s(p)/s(p_in)`` of it at the outlet pressure p,
``s(p) = 1 - x0 + x0 p0/p`` (``physics.pump``): with x0 = 0.036 the cylinder extends 2-4 %
slower than the displacement says, a steady-state sign of air that the chambers' compliance
alone cannot give.

Air trapped in the chambers only (not carried by the flow) is the sibling ``chamber_air``:
compliance without the aerated delivery. Both may be on (their compliances add).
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

    def configure_rig(self, components: dict) -> None:
        for comp in components.values():
            if getattr(comp, "kind", "") == "pump":
                comp.inlet_air = (self.params.air_fraction, self.params.reference_pressure)

    def kernel_terms(self, t, component) -> bool:
        t[K.T_AIR_X0] = self.params.air_fraction
        t[K.T_AIR_P0] = self.params.reference_pressure
        if getattr(component, "kind", "") in ("cylinder", "telescopic"):
            ports = component.ports
            t[K.T_AIR_VHA] = ports["A"].line_volume if "A" in ports else 0.0
            t[K.T_AIR_VHB] = ports["B"].line_volume if "B" in ports else 0.0
        return True


EFFECT = EntrainedAir
