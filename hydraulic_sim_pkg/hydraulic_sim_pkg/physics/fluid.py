"""Hydraulic fluid: density, viscosity with temperature, effective bulk modulus.

- Density with temperature (linear thermal expansion):
  ``rho(T) = rho_ref / (1 + alpha * (T - T_ref))``, alpha ~ 7e-4 1/K for mineral oil.
- Kinematic viscosity with temperature (Walther / ASTM D341, two-point form):
  ``log10(log10(nu_cSt + 0.7)) = A - B * log10(T_K)``. With one reference point and the
  viscosity index of a typical ISO VG 68 mineral oil, B = 3.6 (ASTM D341 slope), so
  ``A = log10(log10(nu_ref + 0.7)) + B * log10(T_ref)``.
- Effective bulk modulus: the pure-oil ``Be`` is the seed 000 value, 900 MPa; entrained air
  (Merritt eq. 2-27) is the ``entrained_air`` effect, hose walls ``hose_compliance``.

Seed 000: HP ENKLO 68, rho = 851.8 kg/m^3, nu = 6.83e-5 m^2/s at 40 C, run at 38 C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import ParamSet, param, positive

_WALTHER_SLOPE = 3.6


@dataclass(frozen=True)
class FluidParams(ParamSet):
    section = "fluid"
    density: float = positive(851.8, "kg/m^3", "density at the reference temperature (seed 000)")
    kinematic_viscosity: float = positive(6.83e-5, "m^2/s", "kinematic viscosity at the "
                                          "reference temperature (seed 000, 40 C)")
    reference_temperature: float = positive(313.15, "K", "temperature of the density and "
                                            "viscosity values")
    temperature: float = param(311.15, "K", "oil temperature in the run (seed 000: 38 C)",
                               lo=233.15, hi=423.15)
    bulk_modulus: float = positive(900e6, "Pa", "bulk modulus of the oil without air (seed 000)")
    thermal_expansion: float = param(7.0e-4, "1/K", "volumetric thermal expansion coefficient",
                                     lo=0.0, hi=2e-3)
    vapour_pressure: float = positive(2.0e3, "Pa", "absolute pressure floor (cavitation)")


@dataclass(frozen=True)
class Fluid:
    """Fluid properties at the run temperature."""

    density: float  # kg/m^3
    kinematic_viscosity: float  # m^2/s
    bulk_modulus: float  # Pa
    vapour_pressure: float  # Pa
    temperature: float  # K

    @property
    def dynamic_viscosity(self) -> float:
        """mu = rho * nu [Pa s]."""
        return self.density * self.kinematic_viscosity

    @property
    def speed_of_sound(self) -> float:
        """a = sqrt(Be / rho) [m/s]."""
        return math.sqrt(self.bulk_modulus / self.density)


def viscosity_at(nu_ref: float, t_ref: float, t: float) -> float:
    """Walther (ASTM D341) kinematic viscosity at ``t`` [K] from one reference point [m^2/s]."""
    nu_cst = nu_ref * 1e6
    a = math.log10(math.log10(nu_cst + 0.7)) + _WALTHER_SLOPE * math.log10(t_ref)
    nu_t = 10.0 ** (10.0 ** (a - _WALTHER_SLOPE * math.log10(t))) - 0.7
    return nu_t * 1e-6


def fluid_from_params(p: FluidParams) -> Fluid:
    """Properties at ``p.temperature``."""
    dt = p.temperature - p.reference_temperature
    return Fluid(
        density=p.density / (1.0 + p.thermal_expansion * dt),
        kinematic_viscosity=viscosity_at(p.kinematic_viscosity, p.reference_temperature,
                                         p.temperature),
        bulk_modulus=p.bulk_modulus,
        vapour_pressure=p.vapour_pressure,
        temperature=p.temperature,
    )
