"""Fixed-displacement pump with relief valve (seed 000 rig: gear pump, 15 HP motor).

Delivered flow (port ``P``, flow out of the pump is ``-f``):

    Q_geo    = D * n_rev * eta_v * s(p) / s(p_in)     D [m^3/rev], n_rev [rev/s]
    Q_relief = G_r * max(p - p_crack, 0)              relief valve, pressure-flow gradient G_r
    Q_leak   = K_leak * (p - p_tank)                  leakage (``pump_volumetric_efficiency``)
    Q_out    = Q_geo - Q_relief - Q_leak

With the TLM boundary ``p = c - Zc*f`` and ``f = -Q_out`` this is piecewise linear in ``p``
and is solved exactly each step (no iteration, stable for any gradient):

    p = (c + Zc*(Q_geo + G_r*p_crack*[open] + K_leak*p_tank)) / (1 + Zc*(G_r*[open] + K_leak))

Free air in the oil (``entrained_air``, a fraction x0 at p0): the displacement fills at the
inlet pressure p_in with oil and air, and the air is compressed to the outlet pressure p, so
the pump delivers ``s(p) / s(p_in)`` of its swept volume, ``s(p) = 1 - x0 + x0 p0/p``
(``kernels.free_air_volume``; isothermal air): at 200 bar about ``1 - x0``. The air goes with
the oil to the chambers, where ``entrained_air`` makes it compliant. ``s(p)`` is taken at the
step's own outlet pressure: with it the TLM boundary is quadratic in ``p`` (``den p = a +
zc Q_geo s(p)``), solved exactly for its positive root (``_aerated_outlet``); without air,
``s = 1``.

Option (seed 004, eq. for G_P): the displacement follows its command through a second-order
lag with dead time, ``G_P(s) = exp(-Td s) / ((s/wn)^2 + 2 zeta s/wn + 1)``, wn = 24.85 rad/s,
2 zeta = 1.63, Td = 0.06-0.08 s, integrated exactly per sub-step (zero-order hold).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..units import P_ATM
from . import kernels as K
from .component import PORT, Component, port_floor
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class PumpParams(ParamSet):
    section = "pump"
    displacement: float = positive(7.5e-6, "m^3", "geometric displacement per revolution")
    speed: float = param(150.8, "rad/s", "shaft speed (1440 rpm)", lo=0.0, hi=1.0e3)
    volumetric_efficiency: float = param(1.0, "1", "constant volumetric efficiency",
                                         lo=0.0, hi=1.0, lo_open=True)
    relief_pressure: float = positive(200e5 + P_ATM, "Pa", "relief valve cracking pressure "
                                      "(absolute)")
    relief_gradient: float = positive(1.0e-9, "m^3/(s Pa)", "relief valve pressure-flow "
                                      "gradient above cracking")
    tank_pressure: float = positive(P_ATM, "Pa", "absolute pressure at the pump inlet")
    start_time: float = nonneg(0.0, "s", "time the motor is switched on")
    ramp_time: float = nonneg(0.05, "s", "time to reach full speed")
    variable_displacement: bool = param(False, "1", "seed 004 displacement dynamics on")
    displacement_command: float = param(1.0, "1", "displacement command as a fraction",
                                        lo=0.0, hi=1.0)
    natural_frequency: float = positive(24.85, "rad/s", "displacement dynamics wn (seed 004)")
    damping_ratio: float = positive(0.815, "1", "displacement dynamics zeta (seed 004)")
    dead_time: float = nonneg(0.07, "s", "displacement dynamics dead time (seed 004)")


def _ramp_integral(x: float, ramp: float) -> float:
    """Integral of ``clip(tau / ramp, 0, 1)`` from 0 to ``x``."""
    if x <= 0.0:
        return 0.0
    if x <= ramp:
        return 0.5 * x * x / ramp
    return 0.5 * ramp + (x - ramp)


def _ramp_mean(a: float, h: float, ramp: float) -> float:
    """Mean over ``[a, a + h]`` of the motor's speed fraction ``clip(tau / ramp, 0, 1)``
    (tau: time since switch-on), so a start between exchange instants keeps its timing."""
    if a + h <= 0.0:
        return 0.0
    if ramp <= 0.0:
        return min(1.0, (a + h) / h) if a < 0.0 else 1.0
    if a >= ramp:
        return 1.0
    return (_ramp_integral(a + h, ramp) - _ramp_integral(a, ramp)) / h


def _aerated_outlet(a: float, den: float, zq: float, x0: float, p0: float,
                    p_min: float) -> float:
    """The outlet pressure of ``den p = a + zq s(p)``, ``s(p) = 1 - x0 + x0 p0/p`` (the
    pump's TLM boundary with the aerated delivery at this step's pressure): the positive root
    of ``den p^2 - (a + zq (1 - x0)) p - zq x0 p0 = 0`` (one, for zq x0 p0 > 0), in the form
    without cancellation for either sign of the linear term. Below ``p_min`` (a line that
    pulls the outlet towards vacuum) ``s`` is held at ``s(p_min)`` and the boundary is linear
    again: the delivery the caller takes at ``max(p, p_min)`` is the one solved for."""
    bq = a + zq * (1.0 - x0)
    cq = zq * x0 * p0
    if cq > 0.0:
        root = math.sqrt(bq * bq + 4.0 * den * cq)
        p = (bq + root) / (2.0 * den) if bq >= 0.0 else 2.0 * cq / (root - bq)
        if p >= p_min:
            return p
    return (a + zq * K.free_air_volume(x0, p0, p_min)) / den


if JIT:
    _aerated_outlet = kernel(_aerated_outlet)
    _ramp_integral = kernel(_ramp_integral)
    _ramp_mean = kernel(_ramp_mean)

#: the kernel's rows: parameters (PumpParams, then what the rig and effects set), state, outputs
PUMP = param_layout("PumpRow", PumpParams, ("leak_conductance", "vapour_pressure",
                                            "inlet_air", "air_reference_pressure"))
PUMP_STATE = layout("PumpState", ("fraction", "energy_out"))
PUMP_OUT = layout("PumpOut", ("p", "q", "q_relief", "fraction"))
#: revolutions per radian, 1 / (2 pi): the geometric flow times it, not divided by 2 pi (a
#: division every step, on the pump's path to its outlet pressure)
_PER_RAD = 1.0 / (2.0 * math.pi)


def pump_step(pt: np.ndarray, i: int, prm: np.ndarray, st: np.ndarray, out: np.ndarray,
              t: float, h: float) -> None:
    """One exchange step of the pump at port row ``i`` of ``pt`` (the module docstring's
    equations: motor ramp, exact relief solve at the TLM boundary, a cavity at the outlet if
    the line pulls harder); ``st`` in ``PUMP_STATE``, ``out`` gets ``PUMP_OUT``."""
    ramp = _ramp_mean(t - prm[PUMP.start_time], h, prm[PUMP.ramp_time])
    q_geo = prm[PUMP.displacement] * st[PUMP_STATE.fraction] * prm[PUMP.speed] * \
        _PER_RAD * ramp * prm[PUMP.volumetric_efficiency]
    x0 = prm[PUMP.inlet_air]
    zc, c = pt[i, PORT.zc], pt[i, PORT.c]
    k_leak = prm[PUMP.leak_conductance]
    p_tank = prm[PUMP.tank_pressure]
    p_crack = prm[PUMP.relief_pressure]
    if x0 > 0.0:  # aerated oil: the swept volume filled at p_in, delivered at this step's p
        p0 = prm[PUMP.air_reference_pressure]
        q_geo /= K.free_air_volume(x0, p0, p_tank)
        # closed relief first, then open: p = (c + zc (q_geo s(p) + rest)) / den, exactly
        p = _aerated_outlet(c + zc * k_leak * p_tank, 1.0 + zc * k_leak, zc * q_geo, x0, p0,
                            1.0e3)
        q_relief = 0.0
        if p > p_crack:
            g = prm[PUMP.relief_gradient]
            p = _aerated_outlet(c + zc * (g * p_crack + k_leak * p_tank),
                                1.0 + zc * (g + k_leak), zc * q_geo, x0, p0, 1.0e3)
            q_relief = g * (p - p_crack)
        q_geo *= K.free_air_volume(x0, p0, max(p, 1.0e3))
    else:
        # closed relief first
        p = (c + zc * (q_geo + k_leak * p_tank)) / (1.0 + zc * k_leak)
        q_relief = 0.0
        if p > p_crack:
            g = prm[PUMP.relief_gradient]
            p = (c + zc * (q_geo + g * p_crack + k_leak * p_tank)) / (1.0 + zc * (g + k_leak))
            q_relief = g * (p - p_crack)
    q_out = q_geo - q_relief - k_leak * (p - p_tank)
    pt[i, PORT.e] = p
    pt[i, PORT.f] = -q_out
    port_floor(pt, i, prm[PUMP.vapour_pressure], h)
    st[PUMP_STATE.energy_out] += (pt[i, PORT.e] - p_tank) * q_out * h
    out[PUMP_OUT.p] = p
    out[PUMP_OUT.q] = q_out
    out[PUMP_OUT.q_relief] = q_relief
    out[PUMP_OUT.fraction] = st[PUMP_STATE.fraction]


if JIT:
    pump_step = kernel(pump_step)


class FixedPump(Component):
    """Flow source with a relief valve; Q-type (resistive) at its port."""

    kind = "pump"
    Params = PumpParams

    def __init__(self, name: str, params: PumpParams) -> None:
        super().__init__(name)
        self.p = params
        self.port = self.add_port("P", "hydraulic", "pressure port")
        self.leak_conductance = 0.0  # set by pump_volumetric_efficiency
        self.inlet_air = (0.0, P_ATM)  # free air (x0 at p0) in the oil drawn: entrained_air
        self._rate = 0.0
        self._delay: deque[float] = deque()
        self.state_row = pack(PUMP_STATE, fraction=0.0 if params.variable_displacement
                              else 1.0, energy_out=0.0)
        self.param_row = np.empty(0)  # set in initialize, once the effects have acted
        self._out = np.zeros(len(PUMP_OUT))

    #: displacement fraction and the hydraulic energy delivered [J], in the kernel's state row
    fraction = property(lambda self: float(self.state_row[PUMP_STATE.fraction]),
                        lambda self, x: self.state_row.__setitem__(PUMP_STATE.fraction, x))
    energy_out = property(lambda self: float(self.state_row[PUMP_STATE.energy_out]),
                          lambda self, x: self.state_row.__setitem__(PUMP_STATE.energy_out, x))

    def initialize(self, t0: float) -> None:
        for eff in self.effects:
            eff.configure_pump(self)
        self.param_row = pack(PUMP, self.p, leak_conductance=self.leak_conductance,
                              vapour_pressure=self.vapour_pressure,
                              inlet_air=self.inlet_air[0],
                              air_reference_pressure=self.inlet_air[1])
        self.port.f = 0.0
        self.outputs.update(p=self.port.e, q=0.0, q_relief=0.0, fraction=self.fraction)
        if self.p.variable_displacement:
            self._delay.clear()

    def _displacement(self, h: float) -> None:
        """Seed 004's displacement dynamics (dead time, then the second-order lag)."""
        p = self.p
        n_delay = max(0, round(p.dead_time / h))
        self._delay.append(p.displacement_command)
        cmd = self._delay.popleft() if len(self._delay) > n_delay else 0.0
        self._second_order(cmd, h)

    def _second_order(self, u: float, h: float) -> None:
        """x'' = wn^2 (u - x) - 2 zeta wn x', semi-implicit Euler in sub-steps."""
        wn, z = self.p.natural_frequency, self.p.damping_ratio
        n = max(1, math.ceil(h * wn / 0.05))
        dt = h / n
        x, v = self.fraction, self._rate
        for _ in range(n):
            v += dt * (wn * wn * (u - x) - 2.0 * z * wn * v)
            x += dt * v
        self.fraction, self._rate = x, v

    def step(self, t: float, h: float) -> None:
        if self.p.variable_displacement:
            self._displacement(h)
        pt = self.ports_in()
        pump_step(pt, 0, self.param_row, self.state_row, self._out, t, h)
        self.ports_out()
        self.outputs.update(zip(PUMP_OUT._fields, self._out.tolist(), strict=True))
