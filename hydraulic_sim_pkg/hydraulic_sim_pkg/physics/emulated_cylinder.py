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
        self.x = params.initial_position
        self.v = 0.0
        self._z = self._dz = 0.0
        self.terms = K.new_terms(params.ambient_pressure, params.stroke)
        self._empty = np.zeros(0)

    def initialize(self, t0: float) -> None:
        p = self.p
        self.x, self.v, self._z, self._dz = p.initial_position, 0.0, 0.0, 0.0
        self.terms = K.new_terms(p.ambient_pressure, p.stroke)
        self.terms[K.T_B] += p.viscous_load
        for eff in self.effects:
            eff.configure_cylinder(self)
            if not eff.kernel_terms(self.terms, self) or overrides(eff, "force"):
                raise ConfigError(f"effect {eff.name}: the emulated cylinder takes built-in "
                                  "friction laws only", key=f"effects.{eff.name}")
        self._publish(0.0)

    def _publish(self, force: float) -> None:
        o = self.outputs
        o["x"], o["v"] = self.x, self.v
        o["q_a"], o["q_b"] = self.p.area_a * self.v, self.p.area_b * self.v
        o["friction"] = force

    def step(self, t: float, h: float) -> None:
        p, tm = self.p, self.terms
        pa, pb = self.inputs["p_a"], self.inputs["p_b"]
        f_drive = (pa * p.area_a - pb * p.area_b - p.ambient_pressure * (p.area_a - p.area_b)
                   - p.mass * G * math.sin(math.radians(p.angle)) + p.load_force)
        n = int(p.substeps)
        dt = h / n
        x, v, z, dz = self.x, self.v, self._z, self._dz
        e = self._empty
        f_eff = 0.0
        lugre = tm[K.T_LG_ON] > 0.0
        for _ in range(n):
            f_eff = K.effect_force(tm, e, e, x, v, pa, pb, 0.0)
            v_old = v
            f_hold = f_drive - tm[K.T_LG_S0] * z if lugre else f_drive  # against the bristles
            if abs(v) < p.stick_velocity and abs(f_hold) <= K.static_limit(tm, pa, pb) and \
                    K.static_limit(tm, pa, pb) > 0.0:
                v = 0.0
            else:
                b_eff = 0.0
                if v != 0.0:
                    dv = 1e-3 * v
                    f_probe = K.effect_force(tm, e, e, x, v + dv, pa, pb, 0.0)
                    b_eff = max(-(f_probe - f_eff) / dv, 0.0)
                if lugre:  # the LuGre force implicit (kernels.lugre_velocity)
                    v = K.lugre_velocity(tm, z, p.mass * v / dt + f_drive + f_eff + b_eff * v,
                                         p.mass / dt + b_eff, v, dt)
                else:
                    v = (v + dt / p.mass * (f_drive + f_eff + b_eff * v)) / (
                        1.0 + dt * b_eff / p.mass)
                if v * v_old < 0.0 and K.static_limit(tm, pa, pb) > 0.0:
                    v = 0.0
            x += v * dt
            if x <= 0.0:
                x, v = 0.0, max(v, 0.0)
            elif x >= p.stroke:
                x, v = p.stroke, min(v, 0.0)
            if lugre:
                z_new = K.lugre_z(tm, z, v, dt)
                dz = (z_new - z) / dt
                f_eff -= tm[K.T_LG_S0] * z_new + tm[K.T_LG_S1] * dz + tm[K.T_LG_S2] * v
                z = z_new
        self.x, self.v, self._z, self._dz = x, v, z, dz
        self._publish(f_eff)
