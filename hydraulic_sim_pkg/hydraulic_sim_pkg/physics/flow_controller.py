"""Workport flow controller of the HIL testbed (seed 004, Fig. 21).

The pump displacement that makes the reference flow ``q_ref`` [m^3/s] (input, from the
emulated cylinder): a feed-forward term compensated for the pump's volumetric loss (the
seed's look-up table over workport pressure and displacement; here the same laminar loss
the pump model has, K_leak (p - p_tank), input ``pressure``) plus an integral of the flow
error on the measured flow (input ``q_meas``; Ki = 8.5 1/s, seed 004):

    D_cmd = (sign q_ref + K_leak (p - p_tank)) / n + Ki int (sign q_ref - q_meas) dt / n

``sign = -1`` for a pump that must take the flow (workport A of an extending cylinder: the
flow leaves the valve into the emulated chamber, so the pump motors), +1 for one that
delivers it. ``measured: false`` (the seed's port B, whose flow is not measured) leaves
the integral out. Output ``displacement_command`` [m^3/rev], clipped to +-max_displacement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..units import P_ATM
from .component import Component
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class FlowControllerParams(ParamSet):
    section = "flow_controller"
    integral_gain: float = nonneg(8.5, "1/s", "Ki on the flow error (seed 004)")
    measured: bool = param(True, "1", "the flow is measured (integral on)")
    sign: float = param(1.0, "1", "+1: the pump delivers q_ref; -1: it takes it", lo=-1.0,
                        hi=1.0)
    speed: float = param(1800.0 * 2 * math.pi / 60, "rad/s", "pump shaft speed", lo=0.0,
                         hi=1e3, lo_open=True)
    leak_conductance: float = nonneg(0.0, "m^3/(s Pa)", "the pump's volumetric loss, as "
                                     "calibrated (K_leak)")
    tank_pressure: float = positive(P_ATM, "Pa", "pump inlet pressure")
    max_displacement: float = positive(28e-6, "m^3", "command limit per rev")


class FlowController(Component):
    kind = "flow_controller"
    Params = FlowControllerParams

    def __init__(self, name: str, params: FlowControllerParams) -> None:
        super().__init__(name)
        self.p = params
        self.inputs.update(q_ref=0.0, q_meas=0.0, pressure=params.tank_pressure)
        self.integral = 0.0  # m^3 of flow error

    def initialize(self, t0: float) -> None:
        self.integral = 0.0
        self.outputs.update(displacement_command=0.0)

    def step(self, t: float, h: float) -> None:
        p, i = self.p, self.inputs
        sgn = 1.0 if p.sign >= 0.0 else -1.0
        q_ref = i["q_ref"]
        if p.measured:  # q_meas is the pump's delivered flow, sign included
            self.integral += h * p.integral_gain * (sgn * q_ref - i["q_meas"])
        q = sgn * q_ref + p.leak_conductance * max(i["pressure"] - p.tank_pressure, 0.0) \
            + self.integral
        d = q / (p.speed / (2.0 * math.pi))
        self.outputs["displacement_command"] = min(max(d, -p.max_displacement),
                                                   p.max_displacement)
