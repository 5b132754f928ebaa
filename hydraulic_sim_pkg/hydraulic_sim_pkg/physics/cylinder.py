"""Double-acting cylinder: two compressible chambers, piston, rod and load mass, end stops.

Chambers (seed 000, actuator code; Merritt eq. 2-7), flows q_a, q_b into the chambers:

    V_a = V0_a + A_a * x               V_b = V0_b + A_b * (S - x)
    dp_a/dt = Be_a / V_a * (q_a - A_a * v - q_leak_a)
    dp_b/dt = Be_b / V_b * (q_b + A_b * v - q_leak_b)

with the TLM boundary at each port, ``q = (c - p) / Zc``, taken implicitly in ``p`` (stable
for any line impedance). Be may depend on pressure (``entrained_air``).

Piston (Newton), x from the retracted end, v = dx/dt, absolute pressures:

    m dv/dt = p_a A_a - p_b A_b - p_atm (A_a - A_b) - m g sin(angle) + F_effects + F_rod

F_effects are the loads and kinetic friction of the enabled effects; stiction follows Karnopp:
while |v| < v_stick and the net driving force is within the effects' static limit, v = 0.
The rod port (optional, mechanical TLM) pushes back with ``F_rod = -(c + Zc v)``, implicit in v.
End stops at x = 0 and x = S are inelastic: position clamped, velocity into the stop zeroed.
Absolute pressure never falls below the vapour pressure (cavitation floor); the volume
that the floor adds is counted in ``cavity_volume`` so the mass balance still closes.

Sub-stepping: semi-implicit Euler with ``n_sub`` sub-steps per 10 kHz sample (velocity first,
then position, then pressures with the new velocity). ``samples['p_a']``/``['p_b']`` hold the
chamber pressures at the transducer rate for the last exchange step.

Seed 000: A_a = 0.004948 m^2 and A_b = 0.001909 m^2 in the thesis code; the rig's 80 mm bore
and 50 mm rod give 5.027e-3 and 3.063e-3 m^2. V0 = 8e-4 m^3, Be = 900 MPa, stroke 0.4 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..units import P_ATM, G
from .component import Component
from .effects.base import overrides
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class CylinderParams(ParamSet):
    section = "cylinder"
    area_a: float = positive(5.027e-3, "m^2", "piston area, cap side A_a (80 mm bore)")
    area_b: float = positive(3.063e-3, "m^2", "annulus area, rod side A_b (80/50 mm)")
    stroke: float = positive(0.4, "m", "stroke S (seed 000)")
    dead_volume_a: float = positive(8e-4, "m^3", "dead volume of chamber A, V0_a (seed 000)")
    dead_volume_b: float = positive(8e-4, "m^3", "dead volume of chamber B, V0_b (seed 000)")
    mass: float = positive(30.0, "kg", "moving mass: piston, rod and load")
    angle: float = param(0.0, "deg", "inclination of the axis; 90 = vertical, rod up",
                         lo=-90.0, hi=90.0)
    initial_position: float = nonneg(0.0, "m", "x at t = 0 (0 = fully retracted)")
    initial_pressure: float = positive(P_ATM, "Pa", "absolute chamber pressure at t = 0")
    ambient_pressure: float = positive(P_ATM, "Pa", "pressure acting on the rod's end")
    sample_rate: float = positive(1.0e4, "Hz", "rate of the chamber-pressure samples")
    substeps: float = param(1, "1", "integration sub-steps per sample", lo=1, hi=1000)
    stick_velocity: float = positive(1e-4, "m/s", "Karnopp stick window |v| < v_stick")


class Cylinder(Component):
    kind = "cylinder"
    Params = CylinderParams

    def __init__(self, name: str, params: CylinderParams, bulk_modulus: float = 900e6,
                 vapour_pressure: float = 2.0e3) -> None:
        super().__init__(name)
        if params.initial_position > params.stroke:
            raise ConfigError(f"initial_position {params.initial_position} m exceeds the "
                              f"stroke {params.stroke} m", key="cylinder.initial_position")
        self.p = params
        self.bulk_modulus_oil = bulk_modulus
        self.vapour_pressure = vapour_pressure
        self.A = self.add_port("A", "hydraulic", "cap-side chamber")
        self.B = self.add_port("B", "hydraulic", "rod-side chamber")
        self.rod = self.add_port("rod", "mechanical", "rod end: force [N] in the link, "
                                 "velocity into the cylinder = -dx/dt")
        self.x = params.initial_position
        self.v = 0.0
        self.pa = self.pb = params.initial_pressure
        self.sample_rate["p_a"] = self.sample_rate["p_b"] = params.sample_rate
        # mass-balance ledger [m^3]
        self.volume_in_a = self.volume_in_b = 0.0
        self.cavity_volume = 0.0
        self.energy_hydraulic_in = 0.0  # sum over ports of p*q*dt [J]
        self.energy_friction = 0.0  # dissipated by the effects' forces [J]
        self._forces: list = []
        self._static: list = []
        self._leaks: list = []
        self._moduli: list = []
        self._stateful: list = []

    @classmethod
    def build(cls, name: str, params: CylinderParams, fluid) -> Cylinder:
        return cls(name, params, fluid.bulk_modulus, fluid.vapour_pressure)

    def initialize(self, t0: float) -> None:
        for eff in self.effects:
            eff.configure_cylinder(self)
            for hook, bucket in (("force", self._forces), ("static_limit", self._static),
                                 ("leakage", self._leaks), ("bulk_modulus", self._moduli),
                                 ("advance", self._stateful)):
                if overrides(eff, hook):
                    bucket.append(eff)
        self.A.e, self.B.e = self.pa, self.pb
        self._publish(np.empty(0), np.empty(0))

    # -- helpers ------------------------------------------------------------------------
    def _modulus(self, p: float) -> float:
        be = self.bulk_modulus_oil
        for eff in self._moduli:
            be = eff.bulk_modulus(p, be)
        return be

    def _publish(self, pa_samples: np.ndarray, pb_samples: np.ndarray) -> None:
        self.samples["p_a"] = pa_samples
        self.samples["p_b"] = pb_samples
        o = self.outputs
        o["x"], o["v"], o["p_a"], o["p_b"] = self.x, self.v, self.pa, self.pb
        o["q_a"], o["q_b"] = self.A.f, self.B.f
        o["volume_in_a"], o["volume_in_b"] = self.volume_in_a, self.volume_in_b

    # -- the step -------------------------------------------------------------------------
    def step(self, t: float, h: float) -> None:
        prm = self.p
        n_samples = max(1, round(h * prm.sample_rate))
        n_sub = int(prm.substeps)
        dt = h / (n_samples * n_sub)
        A_a, A_b, S, m = prm.area_a, prm.area_b, prm.stroke, prm.mass
        f_const = -prm.ambient_pressure * (A_a - A_b) - m * G * math.sin(math.radians(prm.angle))
        ca, za, cb, zb = self.A.c, self.A.zc, self.B.c, self.B.zc
        a_open, b_open = self.A.connected, self.B.connected
        rod_c, rod_z = (self.rod.c, self.rod.zc) if self.rod.connected else (0.0, 0.0)
        forces, static, leaks = self._forces, self._static, self._leaks
        moduli, stateful = self._moduli, self._stateful
        v_stick = prm.stick_velocity
        p_vap = self.vapour_pressure
        x, v, pa, pb = self.x, self.v, self.pa, self.pb
        be_a = be_b = self.bulk_modulus_oil
        va_in = vb_in = e_fric = e_hyd = 0.0
        qa = qb = 0.0
        pa_s = np.empty(n_samples)
        pb_s = np.empty(n_samples)
        for i in range(n_samples):
            for _ in range(n_sub):
                # -- piston ---------------------------------------------------------------
                f_drive = pa * A_a - pb * A_b + f_const - rod_c
                f_eff = 0.0
                for eff in forces:
                    f_eff += eff.force(x, v, pa, pb)
                v_old = v
                if static and abs(v) < v_stick:
                    limit = 0.0
                    for eff in static:
                        limit += eff.static_limit(pa, pb)
                    if abs(f_drive) <= limit:
                        v = 0.0
                    else:
                        v = (v + dt / m * (f_drive + f_eff)) / (1.0 + dt * rod_z / m)
                else:
                    v = (v + dt / m * (f_drive + f_eff)) / (1.0 + dt * rod_z / m)
                    if static and v * v_old < 0.0:
                        v = 0.0  # friction cannot reverse the motion within one step
                e_fric -= f_eff * v * dt
                x += v * dt
                if x <= 0.0:
                    x = 0.0
                    v = max(v, 0.0)
                elif x >= S:
                    x = S
                    v = min(v, 0.0)
                for eff in stateful:
                    eff.advance(dt, x, v)
                # -- chambers -------------------------------------------------------------
                la = lb = 0.0
                for eff in leaks:
                    dla, dlb = eff.leakage(x, pa, pb)
                    la += dla
                    lb += dlb
                vol_a = prm.dead_volume_a + A_a * x
                vol_b = prm.dead_volume_b + A_b * (S - x)
                if moduli:
                    be_a = self._modulus(pa)
                    be_b = self._modulus(pb)
                ka = dt * be_a / vol_a
                kb = dt * be_b / vol_b
                if a_open:
                    pa_new = (pa + ka * (ca / za - A_a * v - la)) / (1.0 + ka / za)
                    qa = (ca - pa_new) / za
                else:
                    pa_new = pa + ka * (-A_a * v - la)
                    qa = 0.0
                if b_open:
                    pb_new = (pb + kb * (cb / zb + A_b * v - lb)) / (1.0 + kb / zb)
                    qb = (cb - pb_new) / zb
                else:
                    pb_new = pb + kb * (A_b * v - lb)
                    qb = 0.0
                if pa_new < p_vap:
                    self.cavity_volume += (p_vap - pa_new) / ka * dt
                    pa_new = p_vap
                if pb_new < p_vap:
                    self.cavity_volume += (p_vap - pb_new) / kb * dt
                    pb_new = p_vap
                pa, pb = pa_new, pb_new
                va_in += qa * dt
                vb_in += qb * dt
                e_hyd += (pa * qa + pb * qb) * dt
            pa_s[i] = pa
            pb_s[i] = pb
        if not (math.isfinite(pa) and math.isfinite(pb) and math.isfinite(v)):
            from ..errors import SimulationError

            raise SimulationError(f"{self.name}: state left the finite range at t = {t:.6g} s "
                                  f"(p_a={pa}, p_b={pb}, v={v}); reduce the step")
        self.x, self.v, self.pa, self.pb = x, v, pa, pb
        self.volume_in_a += va_in
        self.volume_in_b += vb_in
        self.energy_hydraulic_in += e_hyd
        self.energy_friction += e_fric
        self.A.f, self.B.f = qa, qb
        self.A.e, self.B.e = pa, pb
        self.rod.f = -v
        self.rod.e = rod_c + rod_z * v
        self._publish(pa_s, pb_s)
