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

The equations are :func:`flow_controller_step`, compiled, called by
:meth:`FlowController.step` and by the in-process compiled loop alike;
:func:`flow_loop_steps` steps it with the pump it commands in one compiled call
(:meth:`FlowController.drive`: the flow loop's frequency response, ``sim.hil``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import P_ATM
from .component import Component
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, nonneg, param, positive
from .variable_pump import VPUMP_OUT, VariablePump, variable_pump_step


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


#: the kernel's rows: parameters, state, outputs, inputs
FCTRL = param_layout("FlowControllerRow", FlowControllerParams)
FCTRL_STATE = layout("FlowControllerState", ("integral",))
FCTRL_OUT = layout("FlowControllerOut", ("displacement_command",))
FCTRL_IN = layout("FlowControllerIn", ("q_ref", "q_meas", "pressure"))


def flow_controller_step(prm: np.ndarray, st: np.ndarray, out: np.ndarray, q_ref: float,
                         q_meas: float, pressure: float, h: float) -> None:
    """One exchange step (the module docstring's law); ``st`` in ``FCTRL_STATE`` (the
    integral, m^3/s of flow), ``out`` gets ``FCTRL_OUT``."""
    sgn = 1.0 if prm[FCTRL.sign] >= 0.0 else -1.0
    if prm[FCTRL.measured] > 0.0:  # q_meas is the pump's delivered flow, sign included
        st[FCTRL_STATE.integral] += h * prm[FCTRL.integral_gain] * (sgn * q_ref - q_meas)
    q = sgn * q_ref + prm[FCTRL.leak_conductance] * max(pressure - prm[FCTRL.tank_pressure],
                                                        0.0) + st[FCTRL_STATE.integral]
    d = q / (prm[FCTRL.speed] / (2.0 * math.pi))
    d_max = prm[FCTRL.max_displacement]
    out[FCTRL_OUT.displacement_command] = min(max(d, -d_max), d_max)


def flow_loop_steps(prm: np.ndarray, st: np.ndarray, out: np.ndarray, pt: np.ndarray,
                    pump_prm: np.ndarray, pump_st: np.ndarray, ring: np.ndarray,
                    pump_out: np.ndarray, ref: np.ndarray, pressure: float, h: float,
                    q: np.ndarray) -> None:
    """``ref.size`` exchange steps of the controller (rows ``prm``, ``st``, ``out``) and the
    variable pump it commands (its port row 0 of ``pt``, rows ``pump_prm``, ``pump_st``,
    ``ring``, ``pump_out``; ``physics.variable_pump``) at the constant port ``pressure``:
    the reference ``ref[k - 1]`` (one step late, as a signal in the rig) and the flow the pump
    delivered at the step before; ``q[k]`` gets the pump's flow of step ``k``, sign
    included. The same calls, in the same order, as stepping the two components."""
    q_meas = 0.0
    for k in range(ref.size):
        flow_controller_step(prm, st, out, ref[k - 1] if k else ref[0], q_meas, pressure, h)
        variable_pump_step(pt, 0, pump_prm, pump_st, ring, pump_out,
                           out[FCTRL_OUT.displacement_command], h)
        q_meas = pump_out[VPUMP_OUT.q]
        q[k] = q_meas


if JIT:
    flow_controller_step = kernel(flow_controller_step)
    # (native: a warm ``hydrig simulate`` of the HIL testbed runs it without numba)
    flow_loop_steps = kernel(flow_loop_steps, network=True, native=True)


class FlowController(Component):
    kind = "flow_controller"
    Params = FlowControllerParams

    def __init__(self, name: str, params: FlowControllerParams) -> None:
        super().__init__(name)
        self.p = params
        self.inputs.update(q_ref=0.0, q_meas=0.0, pressure=params.tank_pressure)
        self.param_row = pack(FCTRL, params)
        self.state_row = np.zeros(len(FCTRL_STATE))
        self._out = np.zeros(len(FCTRL_OUT))

    #: the integral term [m^3/s], in the state row
    integral = property(lambda self: float(self.state_row[FCTRL_STATE.integral]),
                        lambda self, x: self.state_row.__setitem__(FCTRL_STATE.integral, x))

    def initialize(self, t0: float) -> None:
        self.integral = 0.0
        self.outputs.update(displacement_command=0.0)

    def step(self, t: float, h: float) -> None:
        i = self.inputs
        flow_controller_step(self.param_row, self.state_row, self._out, i["q_ref"],
                             i["q_meas"], i["pressure"], h)
        self.outputs["displacement_command"] = float(self._out[FCTRL_OUT.displacement_command])

    def drive(self, pump: VariablePump, ref: np.ndarray, pressure: float,
              h: float) -> np.ndarray:
        """The flow [m^3/s] ``pump`` delivers at each of ``ref.size`` exchange steps ``h`` of
        this controller commanding it from the flow reference ``ref`` (one step late) at the
        constant measured ``pressure``, its port as it is set (:func:`flow_loop_steps`)."""
        pump.prepare(h)
        q = np.empty(ref.size)
        flow_loop_steps(self.param_row, self.state_row, self._out, pump.ports_in(),
                        pump.param_row, pump.state_row, pump.ring, pump._out,
                        np.ascontiguousarray(ref, dtype=float), pressure, h, q)
        pump.ports_out()
        return q
