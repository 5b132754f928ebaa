"""The cylinder a HIL testbed emulates (seed 004, "Vehicle Model"): pressures in, flows out.

The sensed workport pressures (inputs ``p_a``, ``p_b``, absolute Pa) drive a piston and its
load; the flows that cylinder would take are the references of the workport flow
controllers (outputs ``q_a``: flow into the cap side from workport A; ``q_b``: flow out of
the rod side into workport B; both m^3/s):

    m dv/dt = p_a A_a - p_b A_b - p_atm (A_a - A_b) - m g sin(angle) + F_load + F_friction
    q_a = A_a v,   q_b = A_b v

x from the retracted end, inelastic end stops. F_friction is the seal friction of the
effects attached to this component (``lugre_friction`` with ``component: NAME``, as seed
004 fits it; any built-in cylinder friction law), evaluated by the compiled law of the
effect library (``physics.kernels.effect_force``, ``static_limit``, ``lugre_velocity``,
``lugre_z``), with the same semi-implicit sub-steps as the cylinder kernel. The chamber
compliance is not modelled here: in the HIL loop the real hoses and the test valve's volumes
carry it.

The equations are :func:`emulated_step`, compiled, called by :meth:`EmulatedCylinder.step`
and by the in-process compiled loop alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..units import P_ATM, G
from . import kernels as K
from .component import Component
from .effects.base import overrides
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class EmulatedCylinderParams(ParamSet):
    section = "emulated_cylinder"
    area_a: float = positive(5.027e-3, "m^2", "cap-side area A_a")
    area_b: float = positive(3.063e-3, "m^2", "rod-side area A_b")
    stroke: float = positive(1.0, "m", "stroke")
    mass: float = positive(500.0, "kg", "piston, rod and the load reflected to the rod")
    angle: float = param(0.0, "deg", "inclination, 90 = vertical rod up", lo=-90.0, hi=90.0)
    load_force: float = param(0.0, "N", "constant external force, +x = extending",
                              lo=-1e7, hi=1e7)
    viscous_load: float = nonneg(0.0, "N s/m", "a viscous load on the rod (digging)")
    initial_position: float = nonneg(0.1, "m", "x at t = 0")
    ambient_pressure: float = positive(P_ATM, "Pa", "pressure on the rod end")
    substeps: float = param(10, "1", "sub-steps per exchange step", lo=1, hi=10000)
    stick_velocity: float = positive(1e-4, "m/s", "Karnopp stick window")


#: the kernel's rows: parameters, state, outputs, inputs (the effects' terms are the
#: cylinder's, ``kernels.T_*``)
EMU = param_layout("EmulatedCylinderRow", EmulatedCylinderParams)
EMU_STATE = layout("EmulatedCylinderState", ("x", "v", "z", "dz"))
EMU_OUT = layout("EmulatedCylinderOut", ("x", "v", "q_a", "q_b", "friction"))
EMU_IN = layout("EmulatedCylinderIn", ("p_a", "p_b"))


def emulated_step(prm: np.ndarray, st: np.ndarray, tm: np.ndarray, none: np.ndarray,
                  out: np.ndarray, pa: float, pb: float, h: float) -> None:
    """One exchange step of the piston under the sensed pressures ``pa``, ``pb`` (the module
    docstring), in ``substeps`` semi-implicit sub-steps with the effects' friction (terms
    ``tm``; ``none`` an empty array: no telescopic stages); ``st`` in ``EMU_STATE``, ``out``
    gets ``EMU_OUT``."""
    area_a, area_b, mass = prm[EMU.area_a], prm[EMU.area_b], prm[EMU.mass]
    stroke, v_stick = prm[EMU.stroke], prm[EMU.stick_velocity]
    f_drive = (pa * area_a - pb * area_b - prm[EMU.ambient_pressure] * (area_a - area_b)
               - mass * G * math.sin(math.radians(prm[EMU.angle])) + prm[EMU.load_force])
    n = int(prm[EMU.substeps])
    dt = h / n
    x, v, z, dz = st[EMU_STATE.x], st[EMU_STATE.v], st[EMU_STATE.z], st[EMU_STATE.dz]
    f_eff = 0.0
    lugre = tm[K.T_LG_ON] > 0.0
    for _ in range(n):
        f_eff = K.effect_force(tm, none, none, x, v, pa, pb, 0.0)
        v_old = v
        f_hold = f_drive - tm[K.T_LG_S0] * z if lugre else f_drive  # against the bristles
        if abs(v) < v_stick and abs(f_hold) <= K.static_limit(tm, pa, pb) and \
                K.static_limit(tm, pa, pb) > 0.0:
            v = 0.0
        else:
            b_eff = 0.0
            if v != 0.0:
                dv = 1e-3 * v
                f_probe = K.effect_force(tm, none, none, x, v + dv, pa, pb, 0.0)
                b_eff = max(-(f_probe - f_eff) / dv, 0.0)
            if lugre:  # the LuGre force implicit (kernels.lugre_velocity)
                v = K.lugre_velocity(tm, z, mass * v / dt + f_drive + f_eff + b_eff * v,
                                     mass / dt + b_eff, v, dt)
            else:
                v = (v + dt / mass * (f_drive + f_eff + b_eff * v)) / (1.0 + dt * b_eff / mass)
            if v * v_old < 0.0 and K.static_limit(tm, pa, pb) > 0.0:
                v = 0.0
        x += v * dt
        if x <= 0.0:
            x, v = 0.0, max(v, 0.0)
        elif x >= stroke:
            x, v = stroke, min(v, 0.0)
        if lugre:
            z_new = K.lugre_z(tm, z, v, dt)
            dz = (z_new - z) / dt
            f_eff -= tm[K.T_LG_S0] * z_new + tm[K.T_LG_S1] * dz + tm[K.T_LG_S2] * v
            z = z_new
    st[EMU_STATE.x], st[EMU_STATE.v], st[EMU_STATE.z], st[EMU_STATE.dz] = x, v, z, dz
    out[EMU_OUT.x], out[EMU_OUT.v] = x, v
    out[EMU_OUT.q_a], out[EMU_OUT.q_b] = area_a * v, area_b * v
    out[EMU_OUT.friction] = f_eff


if JIT:
    emulated_step = kernel(emulated_step)


class EmulatedCylinder(Component):
    kind = "emulated_cylinder"
    Params = EmulatedCylinderParams

    def __init__(self, name: str, params: EmulatedCylinderParams) -> None:
        super().__init__(name)
        if params.initial_position > params.stroke:
            raise ConfigError("initial_position exceeds the stroke",
                              key=f"components.{name}.initial_position")
        self.p = params
        self.inputs.update(p_a=params.ambient_pressure, p_b=params.ambient_pressure)
        self.param_row = pack(EMU, params)
        self.state_row = pack(EMU_STATE, x=params.initial_position, v=0.0, z=0.0, dz=0.0)
        self.terms = K.new_terms(params.ambient_pressure, params.stroke)
        self._empty = np.zeros(0)
        self._out = np.zeros(len(EMU_OUT))

    #: position [m] and velocity [m/s] of the rod, in the state row
    x = property(lambda self: float(self.state_row[EMU_STATE.x]),
                 lambda self, val: self.state_row.__setitem__(EMU_STATE.x, val))
    v = property(lambda self: float(self.state_row[EMU_STATE.v]),
                 lambda self, val: self.state_row.__setitem__(EMU_STATE.v, val))

    def initialize(self, t0: float) -> None:
        p = self.p
        self.state_row[:] = pack(EMU_STATE, x=p.initial_position, v=0.0, z=0.0, dz=0.0)
        self.terms = K.new_terms(p.ambient_pressure, p.stroke)
        self.terms[K.T_B] += p.viscous_load
        for eff in self.effects:
            eff.configure_cylinder(self)
            if not eff.kernel_terms(self.terms, self) or overrides(eff, "force"):
                raise ConfigError(f"effect {eff.name}: the emulated cylinder takes built-in "
                                  "friction laws only", key=f"effects.{eff.name}")
        o = self.outputs
        o["x"], o["v"], o["q_a"], o["q_b"], o["friction"] = (
            self.x, 0.0, 0.0, 0.0, 0.0)

    def step(self, t: float, h: float) -> None:
        emulated_step(self.param_row, self.state_row, self.terms, self._empty, self._out,
                      self.inputs["p_a"], self.inputs["p_b"], h)
        self.outputs.update(zip(EMU_OUT._fields, self._out.tolist(), strict=True))
