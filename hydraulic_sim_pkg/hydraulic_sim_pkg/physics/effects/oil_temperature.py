"""oil_temperature: the oil runs at another temperature than the model assumes.

Sets the fluid temperature; density, viscosity (Walther, ``physics.fluid``) and the bulk
modulus follow: ``Be(T) = Be_ref * (1 - k_T (T - T_ref))``, k_T ~ 5e-3 1/K for mineral oil
(thermal softening; Manring, Hydraulic Control Systems, ch. 2). Orifice flow scales with
``1/sqrt(rho)``, gap leakage with ``1/mu``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fluid import FluidParams
from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class TemperatureParams(ParamSet):
    temperature: float = param(333.15, "K", "oil temperature in the run", lo=253.15, hi=393.15)
    modulus_coefficient: float = param(5e-3, "1/K", "relative bulk modulus loss per K",
                                       lo=0.0, hi=0.02)


class OilTemperature(Effect):
    name = "oil_temperature"
    target = "fluid"
    explanation = "hotter or colder oil: changed viscosity, density and stiffness"
    signature = "slower or faster pressure dynamics; leakage and viscous losses scaled"
    Params = TemperatureParams
    fit_params = ("temperature",)

    def apply_fluid(self, fluid: FluidParams) -> FluidParams:
        p = self.params
        factor = max(1.0 - p.modulus_coefficient * (p.temperature - fluid.temperature), 0.2)
        return fluid.replace(temperature=p.temperature, bulk_modulus=fluid.bulk_modulus * factor)


EFFECT = OilTemperature
