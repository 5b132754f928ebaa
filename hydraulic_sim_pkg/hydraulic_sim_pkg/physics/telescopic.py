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
LuGre with its bristle state z, implicit in the velocity step (``lugre_velocity``), the
bulk modulus ``Be(p)`` of ``entrained_air``, with the air of the hose at port A lumped into
the chamber); leakage here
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
from .component import PORT, Component
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, nonneg, param, positive

_EPS = 1e-12


def _extending_stage(x: np.ndarray, strokes: np.ndarray) -> int:
    """Index of the stage that moves next when extending (largest not yet out), or -1."""
    for i in range(x.size):
        if x[i] < strokes[i] - _EPS:
            return i
    return -1


def _retracting_stage(x: np.ndarray) -> int:
    """Index of the stage that moves next when pushed in (smallest not yet in), or -1."""
    for i in range(x.size - 1, -1, -1):
        if x[i] > _EPS:
            return i
    return -1


def _extend_by(x: np.ndarray, strokes: np.ndarray, dx: float) -> float:
    """Move the stages by ``dx`` (negative: push in) in their order; returns what moved."""
    moved = 0.0
    while abs(dx) > _EPS:
        i = _extending_stage(x, strokes) if dx > 0 else _retracting_stage(x)
        if i < 0:
            break
        room = strokes[i] - x[i] if dx > 0 else -x[i]
        step = min(dx, room) if dx > 0 else max(dx, room)
        x[i] += step
        moved += step
        dx -= step
    return moved


def _active_area(x: np.ndarray, areas: np.ndarray, strokes: np.ndarray,
                 direction: float) -> float:
    """Area of the stage that moves in ``direction`` (at an end, the last one that did)."""
    i = _extending_stage(x, strokes) if direction >= 0.0 else _retracting_stage(x)
    if i < 0:
        i = x.size - 1 if direction >= 0.0 else 0
    return areas[i]


def _total(x: np.ndarray) -> float:
    total = 0.0
    for i in range(x.size):
        total += x[i]
    return total


def _volume(x: np.ndarray, areas: np.ndarray) -> float:
    vol = 0.0
    for i in range(x.size):
        vol += areas[i] * x[i]
    return vol


if JIT:
    # (native=True: also called from Python while the cylinder is set up)
    _extending_stage = kernel(_extending_stage, native=True)
    _retracting_stage = kernel(_retracting_stage, native=True)
    _extend_by = kernel(_extend_by, native=True)
    _active_area = kernel(_active_area, native=True)
    _total = kernel(_total, native=True)
    _volume = kernel(_volume, native=True)


class StagePack:
    """Stage extensions and the order rule. Stages are kept largest area first; the rule is
    the compiled functions above, which :func:`telescopic_step` calls too."""

    def __init__(self, areas: tuple[float, ...], strokes: tuple[float, ...],
                 extension: float = 0.0) -> None:
        if len(areas) != len(strokes) or not areas:
            raise ConfigError("stage_areas and stage_strokes need the same, non-zero length",
                              key="stage_areas")
        if any(a <= 0 for a in areas) or any(s <= 0 for s in strokes):
            raise ConfigError("stage areas and strokes must be > 0", key="stage_areas")
        order = sorted(range(len(areas)), key=lambda i: -areas[i])
        self.areas = [float(areas[i]) for i in order]
        self.strokes = [float(strokes[i]) for i in order]
        self.area_row = np.array(self.areas)  # the same, as the kernels take them
        self.stroke_row = np.array(self.strokes)
        self.x = np.zeros(len(areas))
        self.extend_by(extension)

    @property
    def total(self) -> float:
        return float(_total(self.x))

    @property
    def stroke(self) -> float:
        return float(sum(self.strokes))

    def extending_stage(self) -> int | None:
        i = int(_extending_stage(self.x, self.stroke_row))
        return None if i < 0 else i

    def retracting_stage(self) -> int | None:
        i = int(_retracting_stage(self.x))
        return None if i < 0 else i

    def extend_by(self, dx: float) -> float:
        return float(_extend_by(self.x, self.stroke_row, float(dx)))

    def volume(self) -> float:
        return float(_volume(self.x, self.area_row))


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


# the kernel terms this cylinder reads (physics.kernels.effect_force, static_limit, lugre_*,
# chamber_modulus and its own leakage); an effect that sets any other term is refused
_TERMS_READ = frozenset((
    K.T_FC, K.T_FS, K.T_STR_DF, K.T_STR_VS, K.T_B, K.T_SEAL_F0, K.T_SEAL_KP, K.T_LEAK_I,
    K.T_LEAK_A, K.T_AIR_X0, K.T_AIR_P0, K.T_CUSH_L, K.T_CUSH_B, K.T_LG_ON, K.T_LG_FC, K.T_LG_FS,
    K.T_LG_VS, K.T_LG_S0, K.T_LG_S1, K.T_LG_S2, K.T_P_AMB, K.T_STROKE, K.T_AIR_VHA,
    K.T_CAIR_X0, K.T_CAIR_P0))
_TERM_NAMES = {v: k for k, v in vars(K).items() if k.startswith("T_") and isinstance(v, int)}


TELE = param_layout("TelescopicRow", TelescopicParams, ("bulk_modulus", "vapour_pressure"))
TELE_STATE = layout("TelescopicState", ("v", "p_a", "z", "dz", "volume_in_a"))
TELE_OUT = layout("TelescopicOut", ("x", "v", "p_a", "q_a", "active_area", "volume_in_a"))
#: port signals :func:`telescopic_step` sets to an output, to the bit (recorded once)
TELE_PORT_OUT = {"A.e": "p_a", "A.f": "q_a"}


def telescopic_step(pt: np.ndarray, ia: int, ir: int, prm: np.ndarray, st: np.ndarray,
                    xs: np.ndarray, areas: np.ndarray, strokes: np.ndarray, tm: np.ndarray,
                    tc_area: np.ndarray, tc_end: np.ndarray, n: int, out_pa: np.ndarray,
                    out: np.ndarray, h: float) -> None:
    """One exchange step of the telescopic cylinder (the module docstring's equations) on
    port rows ``ia`` (chamber) and ``ir`` (rod), in ``n`` samples; stage extensions ``xs``
    (largest area first), ``st`` in ``TELE_STATE``, ``out`` gets ``TELE_OUT``."""
    dt = h / n
    m = prm[TELE.mass]
    p_amb = prm[TELE.ambient_pressure]
    f_g = -m * G * math.sin(math.radians(prm[TELE.angle]))
    c, z, connected = pt[ia, PORT.c], pt[ia, PORT.zc], pt[ia, PORT.connected] > 0.0
    rod_on = pt[ir, PORT.connected] > 0.0
    rod_c = pt[ir, PORT.c] if rod_on else 0.0
    rod_z = pt[ir, PORT.zc] if rod_on else 0.0
    v, pa = st[TELE_STATE.v], st[TELE_STATE.p_a]
    bz, bdz = st[TELE_STATE.z], st[TELE_STATE.dz]  # LuGre bristles
    be, p_vap = prm[TELE.bulk_modulus], prm[TELE.vapour_pressure]
    lugre = tm[K.T_LG_ON] > 0.0
    air = tm[K.T_AIR_X0] > 0.0 or tm[K.T_CAIR_X0] > 0.0
    q = 0.0
    area = _active_area(xs, areas, strokes, v)
    for i in range(n):
        x = _total(xs)
        # which stage moves: by the sign of the motion, or at rest by the net force
        if v > 0.0:
            area = _active_area(xs, areas, strokes, 1.0)
        elif v < 0.0:
            area = _active_area(xs, areas, strokes, -1.0)
        else:
            a_ext = _active_area(xs, areas, strokes, 1.0)
            a_ret = _active_area(xs, areas, strokes, -1.0)
            area = a_ext if (pa - p_amb) * a_ext + f_g - rod_c > 0.0 else a_ret
        f_drive = (pa - p_amb) * area + f_g - rod_c
        f_eff = K.effect_force(tm, tc_area, tc_end, x, v, pa, p_amb, 0.0)
        limit = K.static_limit(tm, pa, p_amb)
        f_hold = f_drive - tm[K.T_LG_S0] * bz if lugre else f_drive  # against the bristles
        if limit > 0.0 and abs(v) < prm[TELE.stick_velocity] and abs(f_hold) <= limit:
            v = 0.0
        elif lugre:  # the LuGre force implicit (kernels.lugre_velocity)
            v = K.lugre_velocity(tm, bz, m * v / dt + f_drive + f_eff, m / dt + rod_z, v, dt)
        else:
            v = (v + dt / m * (f_drive + f_eff)) / (1.0 + dt * rod_z / m)
        moved = _extend_by(xs, strokes, v * dt)
        if abs(moved - v * dt) > 1e-15:  # reached an end of the whole stroke
            v = 0.0
        if lugre:
            bz_new = K.lugre_z(tm, bz, v, dt)
            bdz = (bz_new - bz) / dt
            bz = bz_new
        leak = (tm[K.T_LEAK_I] + tm[K.T_LEAK_A]) * max(pa - p_amb, 0.0)
        vol = prm[TELE.dead_volume] + _volume(xs, areas)
        k = dt * (K.chamber_modulus(tm, pa, be, vol, tm[K.T_AIR_VHA]) if air else be) / vol
        if connected:
            pa_new = (pa + k * (c / z - moved * area / dt - leak)) / (1.0 + k / z)
            q = (c - pa_new) / z
        else:
            pa_new = pa + k * (-moved * area / dt - leak)
        pa = max(pa_new, p_vap)
        st[TELE_STATE.volume_in_a] += q * dt
        out_pa[i] = pa
    st[TELE_STATE.v], st[TELE_STATE.p_a] = v, pa
    st[TELE_STATE.z], st[TELE_STATE.dz] = bz, bdz
    pt[ia, PORT.f], pt[ia, PORT.e] = q, pa
    pt[ir, PORT.f] = -v
    pt[ir, PORT.e] = rod_c + rod_z * v
    out[TELE_OUT.x], out[TELE_OUT.v], out[TELE_OUT.p_a], out[TELE_OUT.q_a] = _total(xs), v, pa, q
    out[TELE_OUT.active_area] = area
    out[TELE_OUT.volume_in_a] = st[TELE_STATE.volume_in_a]


if JIT:
    telescopic_step = kernel(telescopic_step)


class TelescopicCylinder(Component):
    kind = "telescopic"
    Params = TelescopicParams

    def __init__(self, name: str, params: TelescopicParams, bulk_modulus: float = 900e6,
                 vapour_pressure: float = 2.0e3) -> None:
        super().__init__(name)
        self.p = params
        self.stages = StagePack(params.stage_areas, params.stage_strokes,
                                params.initial_extension)
        self.A = self.add_port("A", "hydraulic", "the common chamber")
        self.rod = self.add_port("rod", "mechanical", "top of the smallest stage")
        self.param_row = pack(TELE, params, bulk_modulus=bulk_modulus,
                              vapour_pressure=vapour_pressure)
        self.state_row = pack(TELE_STATE, v=0.0, p_a=params.initial_pressure, z=0.0, dz=0.0,
                              volume_in_a=0.0)
        self._out = np.zeros(len(TELE_OUT))
        self.sample_rate["p_a"] = params.sample_rate
        self.terms = K.new_terms(params.ambient_pressure, self.stages.stroke)
        self.coupling_area = np.zeros(0)
        self.coupling_end = np.zeros(0)

    @classmethod
    def build(cls, name: str, params: TelescopicParams, fluid) -> TelescopicCylinder:
        return cls(name, params, fluid.bulk_modulus, fluid.vapour_pressure)

    v = property(lambda self: float(self.state_row[TELE_STATE.v]))
    pa = property(lambda self: float(self.state_row[TELE_STATE.p_a]))
    volume_in_a = property(lambda self: float(self.state_row[TELE_STATE.volume_in_a]))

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
        self.state_row[TELE_STATE.z] = self.state_row[TELE_STATE.dz] = 0.0
        self.A.e = self.pa
        st = self.stages
        o = self.outputs
        o["x"], o["v"], o["p_a"], o["q_a"] = st.total, self.v, self.pa, self.A.f
        o["active_area"] = float(_active_area(st.x, st.area_row, st.stroke_row, 0.0))
        o["volume_in_a"] = self.volume_in_a
        self.samples["p_a"] = np.empty(0)

    def samples_per_step(self, h: float) -> int:
        return max(1, round(h * self.p.sample_rate))

    def step(self, t: float, h: float) -> None:
        n = self.samples_per_step(h)
        out_pa = np.empty(n)
        st = self.stages
        pt = self.ports_in()
        telescopic_step(pt, 0, 1, self.param_row, self.state_row, st.x, st.area_row, st.stroke_row,
                        self.terms, self.coupling_area, self.coupling_end, n, out_pa,
                        self._out, h)
        self.ports_out()
        self.outputs.update(zip(TELE_OUT._fields, self._out.tolist(), strict=True))
        self.samples["p_a"] = out_pa
