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
cavity opens at the line end (``component.port_floor``, mass-conserving). A port with no
line (a single-acting cylinder on port A) is closed: its paths carry no flow.

The equations are :func:`valve_step`, compiled, called by :meth:`DirectionalValve43.step`
and by the in-process compiled loop alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .component import PORT, Component, port_floor
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .orifice import orifice_flow_kl
from .params import ParamSet, nonneg, positive


@dataclass(frozen=True)
class ValveParams(ParamSet):
    section = "valve"
    flow_coefficient: float = positive(7e-8, "m^3/(s V Pa^0.5)", "Cv per open path (seed 000)")
    time_constant: float = positive(1e-4, "s", "spool time constant tau (seed 000)")
    max_command: float = positive(10.0, "V", "command saturation |U|")
    transition_pressure: float = positive(2.0e3, "Pa", "laminar/turbulent transition dp_t")
    leakage_conductance: float = nonneg(0.0, "m^3/(s Pa)", "centre leakage P->A/B, A/B->T")


#: the kernel's rows: parameters (ValveParams, then what effects and the step size set),
#: state, outputs; ``n_dead`` is the dead time in exchange steps, ``decay`` exp(-h/tau)
VALVE = param_layout("ValveRow", ValveParams, ("tau", "overlap", "n_dead", "decay",
                                               "vapour_pressure"))
VALVE_STATE = layout("ValveState", ("spool", "dead_slot"))
VALVE_OUT = layout("ValveOut", ("spool", "q_pa", "q_bt", "q_pb", "q_at"))


def _path(pt: np.ndarray, src: int, dst: int, k: float, kl: float, dp_t: float) -> float:
    """Flow through one open path ``src -> dst`` (closed when either end has no line);
    ``kl = k / sqrt(dp_t)`` (``orifice.orifice_flow_kl``)."""
    if pt[src, PORT.connected] <= 0.0 or pt[dst, PORT.connected] <= 0.0:
        return 0.0
    q = orifice_flow_kl(k, kl, pt[src, PORT.c] - pt[dst, PORT.c],
                        pt[src, PORT.zc] + pt[dst, PORT.zc], dp_t)
    pt[src, PORT.f] += q
    pt[dst, PORT.f] -= q
    return q


def valve_step(pt: np.ndarray, ip: int, it: int, ia: int, ib: int, prm: np.ndarray,
               st: np.ndarray, dead: np.ndarray, out: np.ndarray, u_cmd: float,
               h: float) -> None:
    """One exchange step of the valve on port rows ``ip, it, ia, ib`` of ``pt``: command
    saturation and dead time (ring ``dead`` of ``n_dead`` commands), the exact first-order
    spool, the open paths' orifices, centre leakage, the line-end cavities; ``st`` in
    ``VALVE_STATE``, ``out`` gets ``VALVE_OUT``."""
    u_max = prm[VALVE.max_command]
    u = max(-u_max, min(u_max, u_cmd))
    n_dead = int(prm[VALVE.n_dead])
    if n_dead > 0:  # the command of n_dead steps ago (0 before the first n_dead steps)
        slot = int(st[VALVE_STATE.dead_slot])
        u_old = dead[slot]
        dead[slot] = u
        st[VALVE_STATE.dead_slot] = (slot + 1) % n_dead
        u = u_old
    spool = u + (st[VALVE_STATE.spool] - u) * prm[VALVE.decay]
    st[VALVE_STATE.spool] = spool
    u_eff = math.copysign(max(abs(spool) - prm[VALVE.overlap], 0.0), spool)
    k = prm[VALVE.flow_coefficient] * abs(u_eff)
    dp_t = prm[VALVE.transition_pressure]
    for i in (ip, it, ia, ib):
        pt[i, PORT.f] = 0.0
    q_pa = q_bt = q_pb = q_at = 0.0
    kl = k / math.sqrt(dp_t) if u_eff != 0.0 else 0.0  # once for both open paths
    if u_eff > 0.0:
        q_pa = _path(pt, ip, ia, k, kl, dp_t)
        q_bt = _path(pt, ib, it, k, kl, dp_t)
    elif u_eff < 0.0:
        q_pb = _path(pt, ip, ib, k, kl, dp_t)
        q_at = _path(pt, ia, it, k, kl, dp_t)
    g = prm[VALVE.leakage_conductance]
    if g > 0.0:  # laminar centre leakage, P->A, P->B, A->T, B->T (linear, explicit)
        for src, dst in ((ip, ia), (ip, ib), (ia, it), (ib, it)):
            q = g * (pt[src, PORT.c] - pt[dst, PORT.c]) / (
                1.0 + g * (pt[src, PORT.zc] + pt[dst, PORT.zc]))
            pt[src, PORT.f] += q
            pt[dst, PORT.f] -= q
    for i in (ip, it, ia, ib):
        pt[i, PORT.e] = pt[i, PORT.c] - pt[i, PORT.zc] * pt[i, PORT.f]
        port_floor(pt, i, prm[VALVE.vapour_pressure], h)
    out[VALVE_OUT.spool] = spool
    out[VALVE_OUT.q_pa] = q_pa
    out[VALVE_OUT.q_bt] = q_bt
    out[VALVE_OUT.q_pb] = q_pb
    out[VALVE_OUT.q_at] = q_at


if JIT:
    _path = kernel(_path)
    valve_step = kernel(valve_step)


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
        self.tau = params.time_constant
        self.dead_time = 0.0
        self.overlap = 0.0
        self.state_row = pack(VALVE_STATE, spool=0.0, dead_slot=0.0)
        self.param_row = np.empty(0)  # set by prepare(h)
        self.dead_ring = np.zeros(0)  # the last n_dead commands, a ring (see valve_step)
        self._prepared_for: tuple = ()  # (h, dead time, tau, overlap, p_vap) of param_row
        self._out = np.zeros(len(VALVE_OUT))

    spool = property(lambda self: float(self.state_row[VALVE_STATE.spool]),
                     lambda self, x: self.state_row.__setitem__(VALVE_STATE.spool, x))

    def initialize(self, t0: float) -> None:
        for eff in self.effects:
            eff.configure_valve(self)
        self._prepared_for = ()
        self.dead_ring = np.zeros(0)
        self.state_row[VALVE_STATE.dead_slot] = 0.0
        self.outputs.update(spool=self.spool, q_pa=0.0, q_bt=0.0, q_pb=0.0, q_at=0.0)

    def prepare(self, h: float) -> None:
        """The parameter row for exchange step ``h`` (spool decay, dead time in steps); a
        change of ``h`` or of the dead time restarts the dead-time ring empty."""
        key = (h, self.dead_time, self.tau, self.overlap, self.vapour_pressure)
        if key == self._prepared_for:
            return
        n_dead = round(self.dead_time / h) if self.dead_time > 0.0 else 0
        self.param_row = pack(VALVE, self.p, tau=self.tau, overlap=self.overlap,
                              n_dead=n_dead, decay=math.exp(-h / self.tau),
                              vapour_pressure=self.vapour_pressure)
        if key[:2] != self._prepared_for[:2]:
            self.dead_ring = np.zeros(max(n_dead, 1))
            self.state_row[VALVE_STATE.dead_slot] = 0.0
        self._prepared_for = key

    def step(self, t: float, h: float) -> None:
        self.prepare(h)
        pt = self.ports_in()
        valve_step(pt, 0, 1, 2, 3, self.param_row, self.state_row, self.dead_ring, self._out,
                   self.inputs["command"], h)
        self.ports_out()
        self.outputs.update(zip(VALVE_OUT._fields, self._out.tolist(), strict=True))
