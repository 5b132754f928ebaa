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
below the vapour pressure opens a cavity (``physics.component.port_floor``).

The equations live once, in the compiled :func:`tube_step` over the port table (rows in
the layouts ``TUBE``, ``TUBE_STATE``, ``TUBE_OUT``); :meth:`Tube.step` and the in-process
compiled loop (``sim.compiled``) both call it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .component import PORT, Component, port_floor
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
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


TUBE = param_layout("TubeRow", TubeParams, ("density", "nu", "vapour_pressure"))
TUBE_STATE = layout("TubeState", ("energy_dissipated",))
TUBE_OUT = layout("TubeOut", ("q", "dp", "reynolds", "energy_dissipated"))
#: port signals :func:`tube_step` sets to an output, to the bit (none: a line-end cavity
#: changes the port's flow after ``q``)
TUBE_PORT_OUT: dict[str, str] = {}


def tube_flow(prm: np.ndarray, dc: float, zs: float) -> float:
    """q solving ``dc = zs q + dp(q)`` (module docstring)."""
    length, bore, k_minor = prm[TUBE.length], prm[TUBE.bore], prm[TUBE.minor_loss]
    density, nu = prm[TUBE.density], prm[TUBE.nu]
    if dc == 0.0:
        return 0.0
    s = 1.0 if dc > 0.0 else -1.0
    target = abs(dc)
    lo, hi = 0.0, target / zs if zs > 0.0 else math.inf
    _, slope0 = pressure_drop(0.0, length, bore, density, nu, k_minor)
    q = target / (zs + slope0)
    if hi < math.inf:
        q = min(q, hi)
    for _ in range(60):
        dp, slope = pressure_drop(q, length, bore, density, nu, k_minor)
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


def tube_step(pt: np.ndarray, ia: int, ib: int, prm: np.ndarray, st: np.ndarray,
              out: np.ndarray, h: float) -> None:
    """One exchange step of the tube on port rows ``ia``, ``ib`` of ``pt``: the flow, the
    line-end cavities, the energy; ``st`` in ``TUBE_STATE``, ``out`` gets ``TUBE_OUT``."""
    if not (pt[ia, PORT.connected] > 0.0 and pt[ib, PORT.connected] > 0.0):
        q = 0.0
    else:
        q = tube_flow(prm, pt[ia, PORT.c] - pt[ib, PORT.c], pt[ia, PORT.zc] + pt[ib, PORT.zc])
    pt[ia, PORT.f], pt[ib, PORT.f] = q, -q
    for i in (ia, ib):
        pt[i, PORT.e] = pt[i, PORT.c] - pt[i, PORT.zc] * pt[i, PORT.f]
        port_floor(pt, i, prm[TUBE.vapour_pressure], h)
    dp = pt[ia, PORT.e] - pt[ib, PORT.e]
    st[TUBE_STATE.energy_dissipated] += (pt[ia, PORT.e] * pt[ia, PORT.f]
                                         + pt[ib, PORT.e] * pt[ib, PORT.f]) * h
    bore = prm[TUBE.bore]
    u = abs(q) / (math.pi * bore ** 2 / 4.0)
    out[TUBE_OUT.q] = q
    out[TUBE_OUT.dp] = dp
    out[TUBE_OUT.reynolds] = u * bore / prm[TUBE.nu]
    out[TUBE_OUT.energy_dissipated] = st[TUBE_STATE.energy_dissipated]


if JIT:
    pressure_drop = kernel(pressure_drop)
    tube_flow = kernel(tube_flow)
    tube_step = kernel(tube_step)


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
        self.state_row = pack(TUBE_STATE, energy_dissipated=0.0)
        self.param_row = np.empty(0)  # set in initialize (the vapour pressure is the rig's)
        self._out = np.zeros(len(TUBE_OUT))

    @classmethod
    def build(cls, name: str, params: TubeParams, fluid) -> Tube:
        return cls(name, params, fluid.density, fluid.kinematic_viscosity)

    #: hydraulic energy dissipated [J], in the kernel's state row
    energy_dissipated = property(
        lambda self: float(self.state_row[TUBE_STATE.energy_dissipated]),
        lambda self, x: self.state_row.__setitem__(TUBE_STATE.energy_dissipated, x))

    def initialize(self, t0: float) -> None:
        self.param_row = pack(TUBE, self.p, density=self.density, nu=self.nu,
                              vapour_pressure=self.vapour_pressure)
        self.outputs.update(q=0.0, dp=0.0, reynolds=0.0, energy_dissipated=0.0)

    def flow(self, dc: float, zs: float) -> float:
        """q solving ``dc = zs q + dp(q)`` (:func:`tube_flow`)."""
        return float(tube_flow(pack(TUBE, self.p, density=self.density, nu=self.nu,
                                    vapour_pressure=self.vapour_pressure), dc, zs))

    def step(self, t: float, h: float) -> None:
        pt = self.ports_in()
        tube_step(pt, 0, 1, self.param_row, self.state_row, self._out, h)
        self.ports_out()
        self.outputs.update(zip(TUBE_OUT._fields, self._out.tolist(), strict=True))
