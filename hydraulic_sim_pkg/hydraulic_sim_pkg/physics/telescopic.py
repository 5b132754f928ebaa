"""Telescopic cylinder: N nested stages, each with its own area and stroke (single acting).

Stage order (the physical rule for a telescopic cylinder under a common pressure p):

- extending, the stage needing the least pressure for the load moves first: the largest area
  first, then the next smaller one when it reaches its stroke;
- pushed in (by the load or by a mechanism), the smallest stage, which needs the highest
  pressure to hold the load, gives way first; the largest goes last.

With the active area A_k (one chamber, x the total extension, V0 the dead volume):

    V = V0 + sum_i A_i x_i
    dp/dt = Be / V * (q - A_k * v - q_leak)
    m dv/dt = (p - p_amb) A_k - m g sin(angle) + F_effects - F_rod

At a stage change A_k steps, so at a steady load the pressure steps by ``F/A_k+1 - F/A_k``
and, at a steady flow, the speed by ``q/A_k+1 - q/A_k``: the signature in a measured trace.
The moving mass is lumped (stage masses are small beside the load; say so if yours are not).
:class:`StagePack` holds the ordering logic. Friction, leakage, entrained air and end
cushions act through the same terms as on the double-acting cylinder (``physics.kernels``:
LuGre with its bristle state z, the bulk modulus ``Be(p)`` of ``entrained_air``); leakage here
leaves the single chamber. An effect that sets a term this cylinder has no use for (a
``telescopic_coupling``, leakage from a chamber B) is refused with an error naming both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..units import P_ATM, G
from . import kernels as K
from .component import Component
from .params import ParamSet, nonneg, param, positive

_EPS = 1e-12


class StagePack:
    """Stage extensions and the order rule. Stages are kept largest area first."""

    def __init__(self, areas: tuple[float, ...], strokes: tuple[float, ...],
                 extension: float = 0.0) -> None:
        if len(areas) != len(strokes) or not areas:
            raise ConfigError("stage_areas and stage_strokes need the same, non-zero length",
                              key="stage_areas")
        if any(a <= 0 for a in areas) or any(s <= 0 for s in strokes):
            raise ConfigError("stage areas and strokes must be > 0", key="stage_areas")
        order = sorted(range(len(areas)), key=lambda i: -areas[i])
        self.areas = [areas[i] for i in order]
        self.strokes = [strokes[i] for i in order]
        self.x = [0.0] * len(areas)
        self.extend_by(extension)

    @property
    def total(self) -> float:
        return sum(self.x)

    @property
    def stroke(self) -> float:
        return sum(self.strokes)

    def extending_stage(self) -> int | None:
        """Index of the stage that moves next when extending (largest not yet out)."""
        for i, (x, s) in enumerate(zip(self.x, self.strokes, strict=True)):
            if x < s - _EPS:
                return i
        return None

    def retracting_stage(self) -> int | None:
        """Index of the stage that moves next when pushed in (smallest not yet in)."""
        for i in range(len(self.x) - 1, -1, -1):
            if self.x[i] > _EPS:
                return i
        return None

    def extend_by(self, dx: float) -> float:
        """Move the stages by ``dx`` (negative: push in) in their order; returns what moved."""
        moved = 0.0
        while abs(dx) > _EPS:
            i = self.extending_stage() if dx > 0 else self.retracting_stage()
            if i is None:
                break
            room = self.strokes[i] - self.x[i] if dx > 0 else -self.x[i]
            step = min(dx, room) if dx > 0 else max(dx, room)
            self.x[i] += step
            moved += step
            dx -= step
        return moved

    def volume(self) -> float:
        return sum(a * x for a, x in zip(self.areas, self.x, strict=True))


@dataclass(frozen=True)
class TelescopicParams(ParamSet):
    section = "telescopic"
    stage_areas: tuple = positive((9.5e-3, 5.0e-3, 2.0e-3), "m^2", "area of each stage")
    stage_strokes: tuple = positive((0.15, 0.15, 0.15), "m", "stroke of each stage")
    dead_volume: float = positive(2e-4, "m^3", "dead volume of the chamber")
    mass: float = positive(50.0, "kg", "moving mass (stages and load, lumped)")
    angle: float = param(90.0, "deg", "inclination; 90 = vertical", lo=-90.0, hi=90.0)
    initial_extension: float = nonneg(0.0, "m", "total extension at t = 0")
    initial_pressure: float = positive(P_ATM, "Pa", "absolute pressure at t = 0")
    ambient_pressure: float = positive(P_ATM, "Pa", "pressure on the outside of the stages")
    sample_rate: float = positive(1.0e4, "Hz", "rate of the pressure samples")
    stick_velocity: float = positive(1e-4, "m/s", "Karnopp stick window")


# the kernel terms this cylinder reads (physics.kernels.effect_force, static_limit, lugre_z,
# bulk_modulus and its own leakage); an effect that sets any other term is refused
_TERMS_READ = frozenset((
    K.T_FC, K.T_FS, K.T_STR_DF, K.T_STR_VS, K.T_B, K.T_SEAL_F0, K.T_SEAL_KP, K.T_LEAK_I,
    K.T_LEAK_A, K.T_AIR_X0, K.T_AIR_P0, K.T_CUSH_L, K.T_CUSH_B, K.T_LG_ON, K.T_LG_FC, K.T_LG_FS,
    K.T_LG_VS, K.T_LG_S0, K.T_LG_S1, K.T_LG_S2, K.T_P_AMB, K.T_STROKE))
_TERM_NAMES = {v: k for k, v in vars(K).items() if k.startswith("T_") and isinstance(v, int)}


class TelescopicCylinder(Component):
    kind = "telescopic"
    Params = TelescopicParams

    def __init__(self, name: str, params: TelescopicParams, bulk_modulus: float = 900e6,
                 vapour_pressure: float = 2.0e3) -> None:
        super().__init__(name)
        self.p = params
        self.stages = StagePack(params.stage_areas, params.stage_strokes,
                                params.initial_extension)
        self.be = bulk_modulus
        self.p_vap = vapour_pressure
        self.A = self.add_port("A", "hydraulic", "the common chamber")
        self.rod = self.add_port("rod", "mechanical", "top of the smallest stage")
        self.v = 0.0
        self.z = 0.0  # LuGre bristle deflection [m] and its rate [m/s]
        self.dz = 0.0
        self.pa = params.initial_pressure
        self.sample_rate["p_a"] = params.sample_rate
        self.volume_in_a = 0.0
        self.terms = K.new_terms(params.ambient_pressure, self.stages.stroke)
        self.coupling_area = np.zeros(0)
        self.coupling_end = np.zeros(0)

    @classmethod
    def build(cls, name: str, params: TelescopicParams, fluid) -> TelescopicCylinder:
        return cls(name, params, fluid.bulk_modulus, fluid.vapour_pressure)

    def initialize(self, t0: float) -> None:
        self.terms = K.new_terms(self.p.ambient_pressure, self.stages.stroke)
        for eff in self.effects:
            eff.configure_cylinder(self)
            before = self.terms.copy()
            if not eff.kernel_terms(self.terms, self):
                raise ConfigError(f"effect {eff.name} has no terms for a telescopic cylinder; "
                                  "plug-in effects act on double-acting cylinders only",
                                  key=f"effects.{eff.name}")
            unused = [_TERM_NAMES[i] for i in np.flatnonzero(self.terms != before)
                      if i not in _TERMS_READ]
            if unused:
                raise ConfigError(f"effect {eff.name} cannot act on telescopic cylinder "
                                  f"{self.name}: it acts through kernel terms a single-acting "
                                  f"telescopic cylinder does not have ({', '.join(unused)})",
                                  key=f"effects.{eff.name}")
        self.z = self.dz = 0.0
        self.A.e = self.pa
        self._publish(np.empty(0), self._active_area(0.0))

    def _active_area(self, direction: float) -> float:
        st = self.stages
        i = st.extending_stage() if direction >= 0.0 else st.retracting_stage()
        if i is None:
            i = len(st.areas) - 1 if direction >= 0.0 else 0
        return st.areas[i]

    def _publish(self, pa_s: np.ndarray, area: float) -> None:
        o = self.outputs
        o["x"], o["v"], o["p_a"], o["q_a"] = self.stages.total, self.v, self.pa, self.A.f
        o["active_area"] = area
        o["volume_in_a"] = self.volume_in_a
        self.samples["p_a"] = pa_s

    def step(self, t: float, h: float) -> None:
        prm = self.p
        n = max(1, round(h * prm.sample_rate))
        dt = h / n
        m = prm.mass
        p_amb = prm.ambient_pressure
        f_g = -m * G * math.sin(math.radians(prm.angle))
        c, z, connected = self.A.c, self.A.zc, self.A.connected
        rod_c, rod_z = (self.rod.c, self.rod.zc) if self.rod.connected else (0.0, 0.0)
        st = self.stages
        pa, v, bz, bdz = self.pa, self.v, self.z, self.dz  # bz, bdz: LuGre bristles
        tm = self.terms
        lugre = tm[K.T_LG_ON] > 0.0
        air = tm[K.T_AIR_X0] > 0.0
        q = 0.0
        out = np.empty(n)
        area = self._active_area(v)
        for i in range(n):
            x = st.total
            # which stage moves: by the sign of the motion, or at rest by the net force
            if v > 0.0:
                area = self._active_area(1.0)
            elif v < 0.0:
                area = self._active_area(-1.0)
            else:
                a_ext, a_ret = self._active_area(1.0), self._active_area(-1.0)
                area = a_ext if (pa - p_amb) * a_ext + f_g - rod_c > 0.0 else a_ret
            f_drive = (pa - p_amb) * area + f_g - rod_c
            f_eff = K.effect_force(tm, self.coupling_area, self.coupling_end, x, v, pa, p_amb,
                                   bz, bdz, 0.0)
            limit = K.static_limit(tm, pa, p_amb)
            if limit > 0.0 and abs(v) < prm.stick_velocity and abs(f_drive) <= limit:
                v = 0.0
            else:
                v = (v + dt / m * (f_drive + f_eff)) / (1.0 + dt * rod_z / m)
            moved = st.extend_by(v * dt)
            if abs(moved - v * dt) > 1e-15:  # reached an end of the whole stroke
                v = 0.0
            if lugre:
                bz_new = K.lugre_z(tm, bz, v, dt)
                bdz = (bz_new - bz) / dt
                bz = bz_new
            leak = (tm[K.T_LEAK_I] + tm[K.T_LEAK_A]) * max(pa - p_amb, 0.0)
            vol = prm.dead_volume + st.volume()
            k = dt * (K.bulk_modulus(tm, pa, self.be) if air else self.be) / vol
            if connected:
                pa_new = (pa + k * (c / z - moved * area / dt - leak)) / (1.0 + k / z)
                q = (c - pa_new) / z
            else:
                pa_new = pa + k * (-moved * area / dt - leak)
            pa = max(pa_new, self.p_vap)
            self.volume_in_a += q * dt
            out[i] = pa
        self.pa, self.v, self.z, self.dz = pa, v, bz, bdz
        self.A.f, self.A.e = q, pa
        self.rod.f = -v
        self.rod.e = rod_c + rod_z * v
        self._publish(out, area)
