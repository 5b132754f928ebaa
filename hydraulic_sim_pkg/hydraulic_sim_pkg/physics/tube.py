"""Tube wall friction and fitting losses, lumped between two lines (seed 003's conduit).

The lossless TLM lines on either side carry the tube's fluid inertia and compliance (their
inductance ``Zc T = rho L / A`` is the water column's); this component adds the pressure
drop that the lines leave out, as a Q-type (resistive) element between ports ``A`` and ``B``,
flow q from A to B, tube of length L and bore d, mean velocity u = q / (pi d^2 / 4):

    dp(q) = (f(Re) L / d + K_minor) * rho u |u| / 2          Darcy-Weisbach
    f(Re) = max(64 / Re, 0.3164 Re^-0.25),  Re = |u| d / nu  Hagen-Poiseuille, Blasius

(the two friction laws meet at Re = 1187, a continuous stand-in for the 2000-4000
transition; Blasius holds to Re ~ 1e5). ``K_minor`` sums the entry, exit and fitting loss
coefficients. With the line waves c_A, c_B and impedances Z_A, Z_B the flow solves

    c_A - c_B = (Z_A + Z_B) q + dp(q)

which is monotone in q; Newton's method from the laminar solution, bracketed, converges in
a few iterations. Energy dissipated: ``energy_dissipated = sum (p_A q_A + p_B q_B) h``,
the power into both ports (exact for the step-constant flow). A line end that would fall
below the vapour pressure opens a cavity (``Port.floor``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .component import Component
from .params import ParamSet, nonneg, positive


@dataclass(frozen=True)
class TubeParams(ParamSet):
    section = "tube"
    length: float = positive(0.254, "m", "tube length L (seed 003: 10 in)")
    bore: float = positive(3.175e-3, "m", "inner diameter d (seed 003: 0.125 in)")
    minor_loss: float = nonneg(1.5, "1", "K: entry, exit and fitting loss coefficients")


def pressure_drop(q: float, length: float, bore: float, density: float, nu: float,
                  k_minor: float) -> tuple[float, float]:
    """(dp [Pa], d dp/dq [Pa s/m^3]) for flow q [m^3/s] (module docstring)."""
    area = math.pi * bore * bore / 4.0
    u = abs(q) / area
    lam = 128.0 * density * nu * length / (math.pi * bore ** 4)  # Pa s/m^3
    if u == 0.0:
        return 0.0, lam
    re = u * bore / nu
    dyn = 0.5 * density * u * u
    if 64.0 / re >= 0.3164 * re ** -0.25:
        dp = lam * abs(q) + k_minor * dyn
        slope = lam + 2.0 * k_minor * dyn / abs(q)
    else:
        f = 0.3164 * re ** -0.25
        dp = (f * length / bore + k_minor) * dyn
        slope = (1.75 * f * length / bore + 2.0 * k_minor) * dyn / abs(q)
    return math.copysign(dp, q), slope


class Tube(Component):
    kind = "tube"
    Params = TubeParams

    def __init__(self, name: str, params: TubeParams, density: float = 998.0,
                 kinematic_viscosity: float = 1.0e-6) -> None:
        super().__init__(name)
        self.p = params
        self.density = density
        self.nu = kinematic_viscosity
        self.A = self.add_port("A", "hydraulic", "end A (flow A -> B positive)")
        self.B = self.add_port("B", "hydraulic", "end B")
        self.energy_dissipated = 0.0  # J
        self._q = 0.0

    @classmethod
    def build(cls, name: str, params: TubeParams, fluid) -> Tube:
        return cls(name, params, fluid.density, fluid.kinematic_viscosity)

    def initialize(self, t0: float) -> None:
        self.outputs.update(q=0.0, dp=0.0, reynolds=0.0, energy_dissipated=0.0)

    def flow(self, dc: float, zs: float) -> float:
        """q solving ``dc = zs q + dp(q)`` (module docstring)."""
        p = self.p
        if dc == 0.0:
            return 0.0
        s = 1.0 if dc > 0.0 else -1.0
        target = abs(dc)
        lo, hi = 0.0, target / zs if zs > 0.0 else math.inf
        _, slope0 = pressure_drop(0.0, p.length, p.bore, self.density, self.nu, p.minor_loss)
        q = target / (zs + slope0)
        if hi < math.inf:
            q = min(q, hi)
        for _ in range(60):
            dp, slope = pressure_drop(q, p.length, p.bore, self.density, self.nu,
                                      p.minor_loss)
            r = zs * q + dp - target
            if r > 0.0:
                hi = q
            else:
                lo = q
            if abs(r) <= 1e-12 * target:
                break
            q_new = q - r / (zs + slope)
            q = q_new if lo < q_new < hi else 0.5 * (lo + hi) if hi < math.inf else 2.0 * q
        return s * q

    def step(self, t: float, h: float) -> None:
        A, B = self.A, self.B
        if not (A.connected and B.connected):
            q = 0.0
        else:
            q = self.flow(A.c - B.c, A.zc + B.zc)
        A.f, B.f = q, -q
        for port in (A, B):
            port.e = port.c - port.zc * port.f
            port.floor(self.vapour_pressure, h)
        dp = A.e - B.e
        self.energy_dissipated += (A.e * A.f + B.e * B.f) * h
        u = abs(q) / (math.pi * self.p.bore ** 2 / 4.0)
        self.outputs["q"] = q
        self.outputs["dp"] = dp
        self.outputs["energy_dissipated"] = self.energy_dissipated
        self.outputs["reynolds"] = u * self.p.bore / self.nu
