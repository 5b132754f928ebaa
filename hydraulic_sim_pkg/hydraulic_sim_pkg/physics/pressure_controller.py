"""Supply-pressure controller of the HIL testbed: PID, Ziegler-Nichols gains, gain switching,
anti-windup and the pump-inverse feed-forward (seed 004, eq. 2 and Fig. 18).

Error e = r - y, r the set point (a step from ``setpoint_before`` to ``setpoint`` at
``step_time``, absolute Pa), y the sensed supply pressure (input ``pressure``). Gains
(Ziegler-Nichols from the critical gain Kc and period Tc, seed 004):

    Kp = 0.6 Kc,   Ki = 1.2 Kp / Tc,   Kd = Kp Tc / 8,        Tc = 0.385 s

Kc switches with the filtered measured displacement (input ``displacement``):

    Kc = Kc1 if D_bar >= d_TH else Kc2,   D_bar = d_meas / (T s + 1),
    Kc1 = 2.0, Kc2 = 3.5 cc/rev/MPa (2.0e-12, 3.5e-12 m^3/(rev Pa)), T = 1 s, d_TH = 6 cc/rev

Proportional and derivative action through the lead (eq. 2):

    u_PD = (Kd s + Kp) / (s / w_lead + 1) e,   w_lead = 60 rad/s

(the seed prints the denominator as ``60 s + 1``, a 60 s time constant that would leave no
derivative action inside the loop's bandwidth; it is read as a 60 rad/s roll-off). The
integral with back-calculation anti-windup of gain W (seed 004: 7 cc/MPa/s):

    dI/dt = Ki e + W (u_sat - u)

The feed-forward term "inverts the pump transfer function and adds two fast poles" to
overdrive the pump (eq. 2): the command passes through

    G_FF(s) = Gbar_P(s)^-1 / (s/w_ff + 1)^2,   w_ff = 40 rad/s

before it is clipped to +-max_displacement and sent (output ``displacement_command``);
``feed_forward: false`` leaves it out. The seed's block diagram (Fig. 18) is not in the
text, so where G_FF sits is read from its definition: it has the pump lag's inverse and a
unit static gain, so it shapes the displacement command, not the pressure set point.
All filters are exact zero-order-hold forms (``physics.lti``) at the exchange step.

The equations are :func:`pressure_controller_step`, compiled (the filters by
``lti.zoh_advance``), called by :meth:`PressureController.step` and by the in-process
compiled loop alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..units import P_ATM
from .component import Component
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .lti import ZOH, ZohFilter, zoh_advance
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class PressureControllerParams(ParamSet):
    section = "pressure_controller"
    setpoint: float = positive(15e6 + P_ATM, "Pa", "set point after the step (absolute)")
    setpoint_before: float = positive(P_ATM, "Pa", "set point before the step (absolute)")
    step_time: float = nonneg(0.5, "s", "time of the set-point step")
    critical_gain_high: float = positive(2.0e-12, "m^3/Pa", "Kc1 per rev, used while "
                                         "D_bar >= d_TH (seed 004: 2.0 cc/rev/MPa)")
    critical_gain_low: float = positive(3.5e-12, "m^3/Pa", "Kc2 per rev, used while "
                                        "D_bar < d_TH (seed 004: 3.5 cc/rev/MPa)")
    critical_period: float = positive(0.385, "s", "Tc (seed 004)")
    switch_displacement: float = positive(6e-6, "m^3", "d_TH per rev (seed 004: 6 cc/rev)")
    switch_time_constant: float = positive(1.0, "s", "T of the D_bar filter (seed 004)")
    lead_frequency: float = positive(60.0, "rad/s", "roll-off of the PD lead")
    antiwindup_gain: float = nonneg(7.0, "1/s", "W: back-calculation gain (seed 004: "
                                    "7 cc/MPa/s; here per unit of the clipped excess)")
    feed_forward: bool = param(True, "1", "pump-inverse feed-forward G_FF on")
    feed_forward_frequency: float = positive(40.0, "rad/s", "the two fast poles of G_FF")
    pump_natural_frequency: float = positive(24.85, "rad/s", "wn of the inverted Gbar_P")
    pump_damping_ratio: float = positive(0.815, "1", "zeta of the inverted Gbar_P")
    max_displacement: float = positive(28e-6, "m^3", "command limit per rev")


_FILTERS = ("lead", "dbar", "ff")
#: the kernel's rows: parameters (PressureControllerParams, then the lead, the D_bar filter
#: and G_FF in ``lti.ZOH``), state (the integral, Kc, the filters' states), outputs, inputs
PCTRL = param_layout("PressureControllerRow", PressureControllerParams,
                     tuple(f"{n}_{f}" for n in _FILTERS for f in ZOH._fields))
PCTRL_STATE = layout("PressureControllerState", ("integral", "kc", *(
    f"{n}_x{i}" for n in _FILTERS for i in range(2))))
PCTRL_OUT = layout("PressureControllerOut", ("displacement_command", "setpoint", "error",
                                             "critical_gain"))
PCTRL_IN = layout("PressureControllerIn", ("pressure", "displacement"))
_NZ = len(ZOH)
_LEAD, _DBAR, _FF = PCTRL.lead_a00, PCTRL.dbar_a00, PCTRL.ff_a00
_LEAD_X, _DBAR_X, _FF_X = PCTRL_STATE.lead_x0, PCTRL_STATE.dbar_x0, PCTRL_STATE.ff_x0


def zn_gains(kc: float, tc: float) -> tuple[float, float, float]:
    """(Kp, Ki, Kd) of Ziegler-Nichols from the critical gain ``kc`` and period ``tc``."""
    kp = 0.6 * kc
    return kp, 1.2 * kp / tc, kp * tc / 8.0


def setpoint_at(prm: np.ndarray, t: float) -> float:
    """The set point r at ``t`` (the step at ``step_time``)."""
    return prm[PCTRL.setpoint] if t >= prm[PCTRL.step_time] else prm[PCTRL.setpoint_before]


def pressure_controller_step(prm: np.ndarray, st: np.ndarray, out: np.ndarray,
                             pressure: float, displacement: float, t: float,
                             h: float) -> None:
    """One exchange step of the controller (the module docstring's equations): gain
    switching on D_bar, the PD lead, the integral with anti-windup, G_FF, the clip;
    ``st`` in ``PCTRL_STATE``, ``out`` gets ``PCTRL_OUT``."""
    r = setpoint_at(prm, t)
    e = r - pressure
    d_bar = zoh_advance(prm[_DBAR:_DBAR + _NZ], st[_DBAR_X:_DBAR_X + 2], abs(displacement))
    kc = prm[PCTRL.critical_gain_high] if d_bar >= prm[PCTRL.switch_displacement] else \
        prm[PCTRL.critical_gain_low]
    kp, ki, kd = zn_gains(kc, prm[PCTRL.critical_period])
    # (Kd s + Kp)/(s/wl + 1) e = Kd wl e + (Kp - Kd wl) e/(s/wl + 1)
    wl = prm[PCTRL.lead_frequency]
    lagged = zoh_advance(prm[_LEAD:_LEAD + _NZ], st[_LEAD_X:_LEAD_X + 2], e)
    u_pd = kd * wl * e + (kp - kd * wl) * lagged
    u = u_pd + st[PCTRL_STATE.integral]
    u_ff = zoh_advance(prm[_FF:_FF + _NZ], st[_FF_X:_FF_X + 2], u) \
        if prm[PCTRL.feed_forward] > 0.0 else u
    d_max = prm[PCTRL.max_displacement]
    u_sat = min(max(u_ff, -d_max), d_max)
    st[PCTRL_STATE.integral] += h * (ki * e + prm[PCTRL.antiwindup_gain] * (u_sat - u_ff))
    st[PCTRL_STATE.kc] = kc
    out[PCTRL_OUT.displacement_command] = u_sat
    out[PCTRL_OUT.setpoint] = r
    out[PCTRL_OUT.error] = e
    out[PCTRL_OUT.critical_gain] = kc


if JIT:
    zn_gains = kernel(zn_gains, native=True)  # (called at set-up)
    setpoint_at = kernel(setpoint_at, native=True)  # (called at set-up)
    pressure_controller_step = kernel(pressure_controller_step)


class PressureController(Component):
    kind = "pressure_controller"
    Params = PressureControllerParams

    def __init__(self, name: str, params: PressureControllerParams) -> None:
        super().__init__(name)
        self.p = params
        self.inputs["pressure"] = params.setpoint_before
        self.inputs["displacement"] = 0.0
        self._h = 0.0
        self.state_row = np.zeros(len(PCTRL_STATE))
        self.state_row[PCTRL_STATE.kc] = params.critical_gain_low
        self.param_row = self._row({})
        self._out = np.zeros(len(PCTRL_OUT))

    #: the integral term [m^3/rev] and the critical gain in use, in the state row
    integral = property(lambda self: float(self.state_row[PCTRL_STATE.integral]),
                        lambda self, x: self.state_row.__setitem__(PCTRL_STATE.integral, x))
    kc = property(lambda self: float(self.state_row[PCTRL_STATE.kc]),
                  lambda self, x: self.state_row.__setitem__(PCTRL_STATE.kc, x))

    def _row(self, filters: dict[str, ZohFilter]) -> np.ndarray:
        zero = np.zeros(len(ZOH))
        return pack(PCTRL, self.p, **{f"{n}_{f}": v for n in _FILTERS for f, v in zip(
            ZOH._fields, filters[n].row if n in filters else zero, strict=True)})

    def prepare(self, h: float) -> None:
        """The parameter row for the exchange step ``h``; a new ``h`` starts the filters at
        zero."""
        if self._h == h:
            return
        p = self.p
        wl, wf = p.lead_frequency, p.feed_forward_frequency
        wn, z = p.pump_natural_frequency, p.pump_damping_ratio
        filters = {"lead": ZohFilter([1.0], [1.0 / wl, 1.0], h),  # e / (s/wl + 1)
                   "dbar": ZohFilter([1.0], [p.switch_time_constant, 1.0], h)}
        if p.feed_forward:
            filters["ff"] = ZohFilter([1.0 / wn ** 2, 2.0 * z / wn, 1.0],
                                      [1.0 / wf ** 2, 2.0 / wf, 1.0], h)
        self.param_row = self._row(filters)
        self.state_row[_LEAD_X:] = 0.0
        self._h = h

    def gains(self, kc: float) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) of Ziegler-Nichols from the critical gain ``kc``."""
        kp, ki, kd = zn_gains(float(kc), self.p.critical_period)
        return float(kp), float(ki), float(kd)

    def setpoint_at(self, t: float) -> float:
        return float(setpoint_at(self.param_row, float(t)))

    def initialize(self, t0: float) -> None:
        self._h = 0.0
        self.integral = 0.0
        self.kc = self.p.critical_gain_low
        self.outputs.update(displacement_command=0.0, setpoint=self.setpoint_at(t0),
                            error=0.0, critical_gain=self.kc)

    def step(self, t: float, h: float) -> None:
        self.prepare(h)
        i = self.inputs
        pressure_controller_step(self.param_row, self.state_row, self._out, i["pressure"],
                                 i["displacement"], t, h)
        self.outputs.update(zip(PCTRL_OUT._fields, self._out.tolist(), strict=True))
