"""4/3 directional valve, closed centre (seed 000: ports P, T, A, B).

Spool (seed 000, eq. 1): ``dU/dt = (U_in - U) / tau``, tau = 1e-4 s, integrated exactly
(``U <- U_in + (U - U_in) * exp(-h/tau)``); U is the spool command in volts.

Paths (seed 000, eq. 2-5): for U > 0, P->A and B->T open; for U < 0, P->B and A->T; for U = 0
all closed. Each open path is an orifice ``Q = Cv*|U_eff|*sign(dp)*sqrt(|dp|)``
(Cv = 7e-8 m^3/(s V Pa^0.5)), solved in closed form against its two lines
(``physics.orifice``). A closed port reflects: ``f = 0``, ``e = c``.

Effects that act here: ``valve_time_constant`` (tau), ``valve_dead_time`` (command delay),
``valve_overlap`` (dead band of the spool: ``U_eff = sign(U)*max(|U| - U_ov, 0)``).
A port whose pressure would fall below the vapour pressure is held there while a vapour
cavity opens at the line end (``Port.floor``, mass-conserving).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .component import Component
from .orifice import orifice_flow
from .params import ParamSet, nonneg, positive


@dataclass(frozen=True)
class ValveParams(ParamSet):
    section = "valve"
    flow_coefficient: float = positive(7e-8, "m^3/(s V Pa^0.5)", "Cv per open path (seed 000)")
    time_constant: float = positive(1e-4, "s", "spool time constant tau (seed 000)")
    max_command: float = positive(10.0, "V", "command saturation |U|")
    transition_pressure: float = positive(2.0e3, "Pa", "laminar/turbulent transition dp_t")
    leakage_conductance: float = nonneg(0.0, "m^3/(s Pa)", "centre leakage P->A/B, A/B->T")


class DirectionalValve43(Component):
    kind = "valve"
    Params = ValveParams

    def __init__(self, name: str, params: ValveParams) -> None:
        super().__init__(name)
        self.p = params
        self.P = self.add_port("P", "hydraulic", "supply")
        self.T = self.add_port("T", "hydraulic", "return")
        self.A = self.add_port("A", "hydraulic", "work port A (cap side)")
        self.B = self.add_port("B", "hydraulic", "work port B (rod side)")
        self.inputs["command"] = 0.0
        self.spool = 0.0
        self.tau = params.time_constant
        self.dead_time = 0.0
        self.overlap = 0.0
        self._queue: deque[float] = deque()
        self._decay = (0.0, 0.0, 0.0)  # (h, tau, exp(-h/tau)), recomputed when either changes

    def initialize(self, t0: float) -> None:
        for eff in self.effects:
            eff.configure_valve(self)
        self._queue.clear()
        self.outputs.update(spool=self.spool, q_pa=0.0, q_bt=0.0, q_pb=0.0, q_at=0.0)

    def _command(self, h: float) -> float:
        u = max(-self.p.max_command, min(self.p.max_command, self.inputs["command"]))
        if self.dead_time > 0.0:
            self._queue.append(u)
            n = round(self.dead_time / h)
            u = self._queue.popleft() if len(self._queue) > n else 0.0
        return u

    def step(self, t: float, h: float) -> None:
        u_in = self._command(h)
        h_c, tau_c, decay = self._decay
        if h_c != h or tau_c != self.tau:
            decay = math.exp(-h / self.tau)
            self._decay = (h, self.tau, decay)
        self.spool = u_in + (self.spool - u_in) * decay
        u = self.spool
        u_eff = math.copysign(max(abs(u) - self.overlap, 0.0), u)
        k = self.p.flow_coefficient * abs(u_eff)
        dp_t = self.p.transition_pressure
        P, T, A, B = self.P, self.T, self.A, self.B
        q_pa = q_bt = q_pb = q_at = 0.0
        if u_eff > 0.0:
            q_pa = orifice_flow(k, P.c - A.c, P.zc + A.zc, dp_t)
            q_bt = orifice_flow(k, B.c - T.c, B.zc + T.zc, dp_t)
            P.f, A.f, B.f, T.f = q_pa, -q_pa, q_bt, -q_bt
        elif u_eff < 0.0:
            q_pb = orifice_flow(k, P.c - B.c, P.zc + B.zc, dp_t)
            q_at = orifice_flow(k, A.c - T.c, A.zc + T.zc, dp_t)
            P.f, B.f, A.f, T.f = q_pb, -q_pb, q_at, -q_at
        else:
            P.f = A.f = B.f = T.f = 0.0
        g = self.p.leakage_conductance
        if g > 0.0:  # laminar centre leakage, P->A, P->B, A->T, B->T (linear, explicit)
            self._leak(g)
        p_vap = self.vapour_pressure
        for port in (P, T, A, B):
            port.e = port.c - port.zc * port.f
            port.floor(p_vap, h)
        o = self.outputs
        o["spool"], o["q_pa"], o["q_bt"], o["q_pb"], o["q_at"] = u, q_pa, q_bt, q_pb, q_at

    def _leak(self, g: float) -> None:
        P, T, A, B = self.P, self.T, self.A, self.B
        for src, dst in ((P, A), (P, B), (A, T), (B, T)):
            q = g * (src.c - dst.c) / (1.0 + g * (src.zc + dst.zc))
            src.f += q
            dst.f -= q
