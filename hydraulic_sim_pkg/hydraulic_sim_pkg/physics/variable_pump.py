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
from collections import deque
from dataclasses import dataclass

from ..units import P_ATM
from .component import Component
from .lti import ZohFilter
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


class VariablePump(Component):
    kind = "variable_pump"
    Params = VariablePumpParams

    def __init__(self, name: str, params: VariablePumpParams) -> None:
        super().__init__(name)
        self.p = params
        self.port = self.add_port("P", "hydraulic", "outlet (inlet when motoring)")
        self.inputs["displacement_command"] = params.initial_displacement
        self.displacement = params.initial_displacement
        self._lag: ZohFilter | None = None
        self._delay: deque[float] = deque()
        self._frac = 0.0  # the fraction of a step in Td / h
        self._h = 0.0
        # G_P as the effects leave it (initialize)
        self.dead_time = params.dead_time
        self.natural_frequency = params.natural_frequency
        self.damping_ratio = params.damping_ratio
        self.energy_out = 0.0  # hydraulic energy delivered, J

    def transfer_function(self) -> tuple[list[float], list[float]]:
        """num, den of G_P without the dead time."""
        wn, z = self.natural_frequency, self.damping_ratio
        return [1.0], [1.0 / wn ** 2, 2.0 * z / wn, 1.0]

    def _setup(self, h: float) -> None:
        num, den = self.transfer_function()
        self._lag = ZohFilter(num, den, h)
        self._lag.reset(self.displacement)
        steps = self.dead_time / h
        n = math.floor(steps + 1e-9)
        self._frac = steps - n if steps - n > 1e-9 else 0.0
        # the commands of the last n (+1 for the interpolated fraction) steps
        self._delay = deque([self.displacement] * (n + (1 if self._frac else 0)))
        self._h = h

    def initialize(self, t0: float) -> None:
        self.displacement = self.p.initial_displacement
        self.dead_time = self.p.dead_time
        self.natural_frequency = self.p.natural_frequency
        self.damping_ratio = self.p.damping_ratio
        for eff in self.effects:
            eff.configure_pump(self)
        self._h = 0.0
        self.port.f = 0.0
        self.outputs.update(displacement=self.displacement, q=0.0, p=self.port.e)

    def step(self, t: float, h: float) -> None:
        if self._h != h:
            self._setup(h)
        prm, port = self.p, self.port
        cmd = self.inputs["displacement_command"]
        if self._delay:
            self._delay.append(cmd)
            older = self._delay.popleft()
            # Td = (n + f) h: the command n + 1 steps ago (older) and n steps ago
            cmd = older if not self._frac else \
                (1.0 - self._frac) * self._delay[0] + self._frac * older
        d = self._lag.advance(cmd)
        d_max = prm.max_displacement
        self.displacement = min(max(d, -d_max), d_max)
        q_geo = prm.speed / (2.0 * math.pi) * self.displacement
        k = prm.leak_conductance
        if port.connected:
            p = (port.c + port.zc * (q_geo + k * prm.tank_pressure)) / (1.0 + port.zc * k)
        else:
            p = prm.tank_pressure
        q_out = q_geo - k * (p - prm.tank_pressure)
        port.e, port.f = p, -q_out
        port.floor(self.vapour_pressure, h)
        self.energy_out += (port.e - prm.tank_pressure) * q_out * h
        o = self.outputs
        o["displacement"], o["q"], o["p"] = self.displacement, -port.f, port.e
