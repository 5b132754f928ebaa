"""Variable-displacement pump/motor with displacement dynamics and dead time (seed 004).

Displacement D follows the command D_cmd (input ``displacement_command`` [m^3/rev], either
sign: negative is over-centre, the unit motors and takes flow from its line) through the
seed's best-fit pump model (seed 004, eq. 1):

    G_P(s) = exp(-Td s) / ((s/wn)^2 + 2 zeta (s/wn) + 1),   wn = 24.85 rad/s,
                                                          2 zeta = 1.63, Td = 0.06-0.08 s

the dead time as a delay line of Td/h exchange steps (a fraction of a step interpolated
linearly between the two commands around it, as the hoses' delays are, so that a fit of Td
sees a smooth response), the second-order lag in exact zero-order-hold form
(``physics.lti``), so a step command gives the analytic response at every exchange instant
when Td is a whole number of steps. D is clipped to +-max_displacement after the lag.

Effects that act here: ``pump_dead_time`` (Td) and ``pump_displacement_dynamics`` (wn,
zeta); each replaces the pump's own parameter.

Flow out of port P at shaft speed n [rev/s], with the volumetric loss as a laminar leakage
K_leak (the pressure-dependent efficiency the seed's flow controller compensates by a
look-up table):

    Q_out = n D - K_leak (p - p_tank)

With the TLM boundary p = c + Zc Q_out this is linear in p and solved exactly each step:
p = (c + Zc (n D + K_leak p_tank)) / (1 + Zc K_leak). Q-type (resistive) at its port.
The fixed pump's ``variable_displacement`` option (``physics.pump``) takes its command from
a parameter and integrates the lag by Euler steps; this one is commanded by a signal, as
the seed's supply and flow controllers command it, and motors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import P_ATM
from .component import PORT, Component, port_floor
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .lti import ZOH, ZohFilter, zoh_advance
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class VariablePumpParams(ParamSet):
    section = "variable_pump"
    max_displacement: float = positive(28e-6, "m^3", "largest displacement per revolution")
    speed: float = param(1800.0 * 2 * math.pi / 60, "rad/s", "shaft speed", lo=0.0, hi=1e3)
    natural_frequency: float = positive(24.85, "rad/s", "wn of G_P (seed 004, eq. 1)")
    damping_ratio: float = positive(0.815, "1", "zeta of G_P: 2 zeta = 1.63 (seed 004)")
    dead_time: float = nonneg(0.07, "s", "Td of G_P (seed 004: 0.06-0.08 s)")
    leak_conductance: float = nonneg(0.0, "m^3/(s Pa)", "volumetric loss K_leak")
    tank_pressure: float = positive(P_ATM, "Pa", "absolute pressure at the inlet")
    initial_displacement: float = param(0.0, "m^3", "D at t = 0 (steady)", lo=-1.0, hi=1.0)


#: the kernel's rows: parameters (VariablePumpParams, then the dead time's ring length and
#: fraction of a step, the vapour pressure and G_P's lag in ``lti.ZOH``), state, outputs,
#: inputs; ``ring`` holds the last ``n_ring`` commands
VPUMP = param_layout("VariablePumpRow", VariablePumpParams,
                     ("n_ring", "frac", "vapour_pressure", *(f"lag_{f}" for f in ZOH._fields)))
VPUMP_STATE = layout("VariablePumpState", ("displacement", "energy_out", "slot", "lag_x0",
                                           "lag_x1"))
VPUMP_OUT = layout("VariablePumpOut", ("displacement", "q", "p"))
VPUMP_IN = layout("VariablePumpIn", ("displacement_command",))
#: port signals :func:`variable_pump_step` sets to an output, to the bit (recorded once)
VPUMP_PORT_OUT = {"P.e": "p"}
_LAG = VPUMP.lag_a00
_LAG_X = VPUMP_STATE.lag_x0


def variable_pump_step(pt: np.ndarray, i: int, prm: np.ndarray, st: np.ndarray,
                       ring: np.ndarray, out: np.ndarray, cmd: float, h: float) -> None:
    """One exchange step of the pump at port row ``i`` of ``pt`` (the module docstring): the
    command through the dead time (ring ``ring``, interpolated by ``frac``) and G_P's lag,
    the clip, the exact boundary solve with the leakage, a cavity at the port."""
    n_ring = int(prm[VPUMP.n_ring])
    if n_ring > 0:  # Td = (n + frac) h: the command n + 1 steps ago (older) and n steps ago
        slot = int(st[VPUMP_STATE.slot])
        older = ring[slot]
        ring[slot] = cmd
        slot = (slot + 1) % n_ring
        st[VPUMP_STATE.slot] = slot
        frac = prm[VPUMP.frac]
        cmd = older if frac == 0.0 else (1.0 - frac) * ring[slot] + frac * older
    d = zoh_advance(prm[_LAG:_LAG + len(ZOH)], st[_LAG_X:_LAG_X + 2], cmd)
    d_max = prm[VPUMP.max_displacement]
    disp = min(max(d, -d_max), d_max)
    st[VPUMP_STATE.displacement] = disp
    q_geo = prm[VPUMP.speed] / (2.0 * math.pi) * disp
    k = prm[VPUMP.leak_conductance]
    p_tank = prm[VPUMP.tank_pressure]
    if pt[i, PORT.connected] > 0.0:
        zc = pt[i, PORT.zc]
        p = (pt[i, PORT.c] + zc * (q_geo + k * p_tank)) / (1.0 + zc * k)
    else:
        p = p_tank
    q_out = q_geo - k * (p - p_tank)
    pt[i, PORT.e] = p
    pt[i, PORT.f] = -q_out
    port_floor(pt, i, prm[VPUMP.vapour_pressure], h)
    st[VPUMP_STATE.energy_out] += (pt[i, PORT.e] - p_tank) * q_out * h
    out[VPUMP_OUT.displacement] = disp
    out[VPUMP_OUT.q] = -pt[i, PORT.f]
    out[VPUMP_OUT.p] = pt[i, PORT.e]


if JIT:
    variable_pump_step = kernel(variable_pump_step)


class VariablePump(Component):
    kind = "variable_pump"
    Params = VariablePumpParams

    def __init__(self, name: str, params: VariablePumpParams) -> None:
        super().__init__(name)
        self.p = params
        self.port = self.add_port("P", "hydraulic", "outlet (inlet when motoring)")
        self.inputs["displacement_command"] = params.initial_displacement
        self.state_row = pack(VPUMP_STATE, displacement=params.initial_displacement,
                              energy_out=0.0, slot=0.0, lag_x0=0.0, lag_x1=0.0)
        self.param_row = np.empty(0)  # set by prepare(h)
        self.ring = np.zeros(1)  # the last n_ring commands (variable_pump_step)
        self._h = 0.0
        self._out = np.zeros(len(VPUMP_OUT))
        # G_P as the effects leave it (initialize)
        self.dead_time = params.dead_time
        self.natural_frequency = params.natural_frequency
        self.damping_ratio = params.damping_ratio

    #: displacement D [m^3/rev] and the hydraulic energy delivered [J], in the state row
    displacement = property(
        lambda self: float(self.state_row[VPUMP_STATE.displacement]),
        lambda self, x: self.state_row.__setitem__(VPUMP_STATE.displacement, x))
    energy_out = property(lambda self: float(self.state_row[VPUMP_STATE.energy_out]),
                          lambda self, x: self.state_row.__setitem__(VPUMP_STATE.energy_out, x))

    def transfer_function(self) -> tuple[list[float], list[float]]:
        """num, den of G_P without the dead time."""
        wn, z = self.natural_frequency, self.damping_ratio
        return [1.0], [1.0 / wn ** 2, 2.0 * z / wn, 1.0]

    def prepare(self, h: float) -> None:
        """The parameter row for the exchange step ``h``; a new ``h`` starts the lag and the
        dead time's ring at the steady state of the present displacement."""
        if self._h == h:
            return
        num, den = self.transfer_function()
        lag = ZohFilter(num, den, h)
        steps = self.dead_time / h
        n = math.floor(steps + 1e-9)
        frac = steps - n if steps - n > 1e-9 else 0.0
        n_ring = n + (1 if frac else 0)  # the commands of the last n (+1 for the fraction)
        self.param_row = pack(VPUMP, self.p, n_ring=n_ring, frac=frac,
                              vapour_pressure=self.vapour_pressure,
                              **{f"lag_{f}": v for f, v in zip(ZOH._fields, lag.row,
                                                                strict=True)})
        st = self.state_row
        st[_LAG_X:_LAG_X + 2] = lag.steady(self.displacement)
        st[VPUMP_STATE.slot] = 0.0
        self.ring = np.full(max(n_ring, 1), self.displacement)
        self._h = h

    def initialize(self, t0: float) -> None:
        self.displacement = self.p.initial_displacement
        self.energy_out = 0.0
        self.dead_time = self.p.dead_time
        self.natural_frequency = self.p.natural_frequency
        self.damping_ratio = self.p.damping_ratio
        for eff in self.effects:
            eff.configure_pump(self)
        self._h = 0.0
        self.port.f = 0.0
        self.outputs.update(displacement=self.displacement, q=0.0, p=self.port.e)

    def step(self, t: float, h: float) -> None:
        self.prepare(h)
        pt = self.ports_in()
        variable_pump_step(pt, 0, self.param_row, self.state_row, self.ring, self._out,
                           self.inputs["displacement_command"], h)
        self.ports_out()
        self.outputs.update(zip(VPUMP_OUT._fields, self._out.tolist(), strict=True))
