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
"""

from __future__ import annotations

from dataclasses import dataclass

from ..units import P_ATM
from .component import Component
from .lti import ZohFilter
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


class PressureController(Component):
    kind = "pressure_controller"
    Params = PressureControllerParams

    def __init__(self, name: str, params: PressureControllerParams) -> None:
        super().__init__(name)
        self.p = params
        self.inputs["pressure"] = params.setpoint_before
        self.inputs["displacement"] = 0.0
        self._h = 0.0
        self.integral = 0.0
        self.kc = params.critical_gain_low

    def _setup(self, h: float) -> None:
        p = self.p
        wl, wf = p.lead_frequency, p.feed_forward_frequency
        self._lead = ZohFilter([1.0], [1.0 / wl, 1.0], h)  # e / (s/wl + 1), state of the lead
        self._dbar = ZohFilter([1.0], [p.switch_time_constant, 1.0], h)
        wn, z = p.pump_natural_frequency, p.pump_damping_ratio
        num = [1.0 / wn ** 2, 2.0 * z / wn, 1.0]
        den = [1.0 / wf ** 2, 2.0 / wf, 1.0]
        self._ff = ZohFilter(num, den, h) if p.feed_forward else None
        self._h = h

    def gains(self, kc: float) -> tuple[float, float, float]:
        """(Kp, Ki, Kd) of Ziegler-Nichols from the critical gain ``kc``."""
        kp = 0.6 * kc
        return kp, 1.2 * kp / self.p.critical_period, kp * self.p.critical_period / 8.0

    def setpoint_at(self, t: float) -> float:
        return self.p.setpoint if t >= self.p.step_time else self.p.setpoint_before

    def initialize(self, t0: float) -> None:
        self._h = 0.0
        self.integral = 0.0
        self.outputs.update(displacement_command=0.0, setpoint=self.setpoint_at(t0),
                            error=0.0, critical_gain=self.kc)

    def step(self, t: float, h: float) -> None:
        if self._h != h:
            self._setup(h)
        p = self.p
        r = self.setpoint_at(t)
        e = r - self.inputs["pressure"]
        d_bar = self._dbar.advance(abs(self.inputs["displacement"]))
        self.kc = p.critical_gain_high if d_bar >= p.switch_displacement else \
            p.critical_gain_low
        kp, ki, kd = self.gains(self.kc)
        # (Kd s + Kp)/(s/wl + 1) e = Kd wl e + (Kp - Kd wl) e/(s/wl + 1)
        wl = p.lead_frequency
        lagged = self._lead.advance(e)
        u_pd = kd * wl * e + (kp - kd * wl) * lagged
        u = u_pd + self.integral
        u_ff = self._ff.advance(u) if self._ff is not None else u
        d_max = p.max_displacement
        u_sat = min(max(u_ff, -d_max), d_max)
        self.integral += h * (ki * e + p.antiwindup_gain * (u_sat - u_ff))
        o = self.outputs
        o["displacement_command"], o["setpoint"], o["error"] = u_sat, r, e
        o["critical_gain"] = self.kc
