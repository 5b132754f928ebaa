"""Double-acting cylinder: two compressible chambers, piston, rod and load mass, end stops.

Chambers (seed 000, actuator code; Merritt eq. 2-7), flows q_a, q_b into the chambers:

    V_a = V0_a + A_a * x               V_b = V0_b + A_b * (S - x)
    dp_a/dt = Be_a / V_a * (q_a - A_a * v - q_leak_a)
    dp_b/dt = Be_b / V_b * (q_b + A_b * v - q_leak_b)

with the TLM boundary at each port, ``q = (c - p) / Zc``, taken implicitly in ``p`` (stable
for any line impedance). Be may depend on pressure (``entrained_air``).

Piston (Newton), x from the retracted end, v = dx/dt, absolute pressures:

    m dv/dt = p_a A_a - p_b A_b - p_atm (A_a - A_b) - m g sin(angle) + F_load + F_effects + F_rod

F_effects are the loads and kinetic friction of the enabled effects; stiction follows Karnopp:
while |v| < v_stick and the net driving force is within the effects' static limit, v = 0.
The rod port (optional, mechanical TLM) pushes back with ``F_rod = -(c + Zc v)``, implicit in v.
End stops at x = 0 and x = S are inelastic: position clamped, velocity into the stop zeroed.
Absolute pressure never falls below the vapour pressure: below it the chamber holds there
and the missing oil becomes a vapour void that must be refilled before the pressure rises
again (``kernels.cavitate``; ``cavity_volume`` is the current void), so mass is conserved.

Sub-stepping: semi-implicit Euler with ``substeps`` sub-steps per sample at ``sample_rate``
(10 kHz), in the compiled :func:`physics.kernels.cylinder_substeps`. ``samples['p_a']`` and
``['p_b']`` hold the chamber pressures at the sample rate for the last exchange step.
Built-in effects act through the kernel's terms vector; effects added by users through entry
points act through their Python hooks, sub-step by sub-step (slower, same semantics).

Seed 000: A_a = 0.004948 m^2 and A_b = 0.001909 m^2 in the thesis code; the rig's 80 mm bore
and 50 mm rod give 5.027e-3 and 3.063e-3 m^2. V0 = 8e-4 m^3, Be = 900 MPa, stroke 0.4 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, SimulationError
from ..units import P_ATM, G
from . import kernels as K
from .component import PORT, Component
from .effects.base import overrides
from .effects.compiled_law import CylinderLaws, has_laws
from .jit import JIT, kernel
from .layout import layout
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
    load_force: float = param(0.0, "N", "constant external force on the rod, +x = extending "
                              "(a drag or a dead load not in the mass)", lo=-1e7, hi=1e7)


CYLINDER_OUT = layout("CylinderOut", ("x", "v", "p_a", "p_b", "q_a", "q_b", "volume_in_a",
                                      "volume_in_b"))
#: port signals :func:`cylinder_step` sets to an output, to the bit (recorded once)
CYLINDER_PORT_OUT = {"A.e": "p_a", "A.f": "q_a", "B.e": "p_b", "B.f": "q_b"}


def cylinder_step(pt: np.ndarray, ia: int, ib: int, ir: int, st: np.ndarray, g: np.ndarray,
                  tm: np.ndarray, tc_area: np.ndarray, tc_end: np.ndarray, bd: np.ndarray,
                  n_samples: int, n_sub: int, dt: float, out_pa: np.ndarray,
                  out_pb: np.ndarray, flows: np.ndarray, out: np.ndarray, law_f: tuple,
                  law_s: tuple, law_la: tuple, law_lb: tuple, law_a: tuple, q0: int, nq: int,
                  lp: np.ndarray, ls: np.ndarray) -> bool:
    """One exchange step of the cylinder on port rows ``ia, ib, ir`` (chambers, rod) of
    ``pt``: the line boundary into ``bd``, the sub-steps (``kernels.cylinder_substeps``,
    with the plug-in laws ``q0 .. q0 + nq - 1``), the ports' efforts and flows; ``out`` gets
    ``CYLINDER_OUT``. False when the state left the finite range (the ports are then left
    as they were)."""
    rod_on = pt[ir, PORT.connected] > 0.0
    bd[K.B_CA], bd[K.B_ZA] = pt[ia, PORT.c], pt[ia, PORT.zc]
    bd[K.B_CB], bd[K.B_ZB] = pt[ib, PORT.c], pt[ib, PORT.zc]
    bd[K.B_AOPEN], bd[K.B_BOPEN] = pt[ia, PORT.connected], pt[ib, PORT.connected]
    bd[K.B_RODC] = pt[ir, PORT.c] if rod_on else 0.0
    bd[K.B_RODZ] = pt[ir, PORT.zc] if rod_on else 0.0
    K.cylinder_substeps(st, g, tm, tc_area, tc_end, bd, n_samples, n_sub, dt, out_pa, out_pb,
                        flows, law_f, law_s, law_la, law_lb, law_a, q0, nq, lp, ls)
    # the flows read once, right after the kernel stored them: a later reload of the pair
    # (after the port-table stores, which numba cannot tell from ``flows``) is one 16-byte
    # load of two 8-byte stores, which the CPU cannot forward (a stall every step)
    qa, qb = flows[0], flows[1]
    v, pa, pb = st[K.S_V], st[K.S_PA], st[K.S_PB]
    if not (math.isfinite(pa) and math.isfinite(pb) and math.isfinite(v)):
        return False
    pt[ia, PORT.f], pt[ib, PORT.f] = qa, qb
    pt[ia, PORT.e], pt[ib, PORT.e] = pa, pb
    pt[ir, PORT.f] = -v
    pt[ir, PORT.e] = (pt[ir, PORT.c] + pt[ir, PORT.zc] * v) if rod_on else 0.0
    out[CYLINDER_OUT.x], out[CYLINDER_OUT.v] = st[K.S_X], v
    out[CYLINDER_OUT.p_a], out[CYLINDER_OUT.p_b] = pa, pb
    out[CYLINDER_OUT.q_a], out[CYLINDER_OUT.q_b] = qa, qb
    out[CYLINDER_OUT.volume_in_a] = st[K.S_VINA]
    out[CYLINDER_OUT.volume_in_b] = st[K.S_VINB]
    return True


if JIT:
    cylinder_step = kernel(cylinder_step)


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
        self.A = self.add_port("A", "hydraulic", "cap-side chamber")
        self.B = self.add_port("B", "hydraulic", "rod-side chamber")
        self.rod = self.add_port("rod", "mechanical", "rod end: force [N] in the link, "
                                 "velocity into the cylinder = -dx/dt")
        self.sample_rate["p_a"] = self.sample_rate["p_b"] = params.sample_rate
        g = np.zeros(K.N_GEOM)
        g[K.G_AA], g[K.G_AB], g[K.G_S] = params.area_a, params.area_b, params.stroke
        g[K.G_V0A], g[K.G_V0B], g[K.G_M] = (params.dead_volume_a, params.dead_volume_b,
                                            params.mass)
        g[K.G_FCONST] = (-params.ambient_pressure * (params.area_a - params.area_b)
                         - params.mass * G * math.sin(math.radians(params.angle))
                         + params.load_force)
        g[K.G_VSTICK], g[K.G_PVAP], g[K.G_BE] = (params.stick_velocity, vapour_pressure,
                                                 bulk_modulus)
        self._geom = g
        self._state = np.zeros(K.N_STATE)
        self._state[K.S_X] = params.initial_position
        self._state[K.S_PA] = self._state[K.S_PB] = params.initial_pressure
        self._bound = np.zeros(K.N_BOUND)
        self._flows = np.zeros(2)
        self._out = np.zeros(len(CYLINDER_OUT))
        self.terms = K.new_terms(params.ambient_pressure, params.stroke)
        self.coupling_area = np.zeros(0)
        self.coupling_end = np.zeros(0)
        self._plugins: list = []  # plug-ins with Python hooks (the Python loop)
        self.laws = CylinderLaws([])  # plug-ins with compiled laws (effects.compiled_law)
        self._hook_laws = self.laws  # the same, when Python hooks run beside them
        self._split = (0.0, 1, 1, 0.0)  # (h, samples per step, sub-steps per sample, dt)

    @classmethod
    def build(cls, name: str, params: CylinderParams, fluid) -> Cylinder:
        return cls(name, params, fluid.bulk_modulus, fluid.vapour_pressure)

    # -- state, read-only views -----------------------------------------------------------
    x = property(lambda self: float(self._state[K.S_X]))
    v = property(lambda self: float(self._state[K.S_V]))
    pa = property(lambda self: float(self._state[K.S_PA]))
    pb = property(lambda self: float(self._state[K.S_PB]))
    volume_in_a = property(lambda self: float(self._state[K.S_VINA]))
    volume_in_b = property(lambda self: float(self._state[K.S_VINB]))
    cavity_volume = property(lambda self: float(self._state[K.S_VOIDA] + self._state[K.S_VOIDB]))
    energy_hydraulic_in = property(lambda self: float(self._state[K.S_EHYD]))
    energy_friction = property(lambda self: float(self._state[K.S_EFRIC]))

    def initialize(self, t0: float) -> None:
        self.terms = K.new_terms(self.p.ambient_pressure, self.p.stroke)
        self._plugins = []
        with_laws = []
        for eff in self.effects:
            eff.configure_cylinder(self)
            if eff.kernel_terms(self.terms, self):
                continue
            if overrides(eff, "bulk_modulus"):
                raise ConfigError(f"effect {eff.name}: a plug-in cannot change the cylinder's "
                                  "bulk modulus; use a built-in effect", key=f"effects.{eff.name}")
            (with_laws if has_laws(eff) else self._plugins).append(eff)
        self._hook_laws = CylinderLaws([])
        if with_laws and self._plugins:  # one path for all: the laws called from Python
            self._hook_laws = CylinderLaws(with_laws)
            self._plugins += with_laws
            with_laws = []
        self.laws = CylinderLaws(with_laws)
        self.A.e, self.B.e = self.pa, self.pb
        self._publish(np.empty(0), np.empty(0))

    def _publish(self, pa_samples: np.ndarray, pb_samples: np.ndarray) -> None:
        self.samples["p_a"] = pa_samples
        self.samples["p_b"] = pb_samples
        s = self._state.tolist()
        o = self.outputs
        o["x"], o["v"], o["p_a"], o["p_b"] = s[K.S_X], s[K.S_V], s[K.S_PA], s[K.S_PB]
        o["q_a"], o["q_b"] = self.A.f, self.B.f
        o["volume_in_a"], o["volume_in_b"] = s[K.S_VINA], s[K.S_VINB]

    def step(self, t: float, h: float) -> None:
        if self._split[0] != h:
            n_samples = max(1, round(h * self.p.sample_rate))
            n_sub = int(self.p.substeps)
            self._split = (h, n_samples, n_sub, h / (n_samples * n_sub))
        _, n_samples, n_sub, dt = self._split
        pa_s = np.empty(n_samples)
        pb_s = np.empty(n_samples)
        if not self._plugins:
            pt = self.ports_in()
            lw = self.laws
            if cylinder_step(pt, 0, 1, 2, self._state, self._geom, self.terms,
                             self.coupling_area, self.coupling_end, self._bound, n_samples,
                             n_sub, dt, pa_s, pb_s, self._flows, self._out, lw.force,
                             lw.static, lw.leak_a, lw.leak_b, lw.advance, 0, lw.count,
                             lw.params, lw.state):
                self.ports_out()
                self._publish(pa_s, pb_s)
                return
        bd = self._bound
        A, B, rod = self.A, self.B, self.rod
        if self._plugins:
            bd[:8] = (A.c, A.zc, B.c, B.zc, A.connected, B.connected,
                      rod.c if rod.connected else 0.0, rod.zc if rod.connected else 0.0)
            self._step_with_plugins(n_samples, n_sub, dt, pa_s, pb_s)
        v, pa, pb = self._state[K.S_V:K.S_PB + 1].tolist()
        if not (math.isfinite(pa) and math.isfinite(pb) and math.isfinite(v)):
            raise SimulationError(f"{self.name}: state left the finite range at t = {t:.6g} s "
                                  f"(p_a={pa}, p_b={pb}, v={v})")
        A.f, B.f = self._flows.tolist()
        A.e, B.e = pa, pb
        rod.f = -v
        rod.e = (rod.c + rod.zc * v) if rod.connected else 0.0
        self._publish(pa_s, pb_s)

    def _step_with_plugins(self, n_samples: int, n_sub: int, dt: float, pa_s: np.ndarray,
                           pb_s: np.ndarray) -> None:
        """Plug-in effects' Python hooks, evaluated every sub-step around the kernel (an
        effect with compiled laws among them: its laws, called from Python)."""
        s, bd = self._state, self._bound
        one = np.empty(1)
        one_b = np.empty(1)
        lw = self._hook_laws
        rows = {id(e): q for q, e in enumerate(lw.effects)}
        hooks = [(e, rows.get(id(e), -1)) for e in self._plugins]

        def force(e, q, x, v, pa, pb):
            return lw.force[q](lw.params[q], lw.state[q], x, v, pa, pb) if q >= 0 else \
                e.force(x, v, pa, pb)

        def static(e, q, x, v, pa, pb):
            return lw.static[q](lw.params[q], lw.state[q], x, v, pa, pb) if q >= 0 else \
                e.static_limit(pa, pb)

        def leakage(e, q, x, v, pa, pb):
            if q < 0:
                return e.leakage(x, pa, pb)
            p, st = lw.params[q], lw.state[q]
            return lw.leak_a[q](p, st, x, v, pa, pb), lw.leak_b[q](p, st, x, v, pa, pb)

        for i in range(n_samples):
            for _ in range(n_sub):
                x, v, pa, pb = s[K.S_X], s[K.S_V], s[K.S_PA], s[K.S_PB]
                bd[K.B_XF] = sum(force(e, q, x, v, pa, pb) for e, q in hooks)
                bd[K.B_XSTATIC] = sum(static(e, q, x, v, pa, pb) for e, q in hooks)
                leaks = [leakage(e, q, x, v, pa, pb) for e, q in hooks]
                bd[K.B_XLA] = sum(la for la, _ in leaks)
                bd[K.B_XLB] = sum(lb for _, lb in leaks)
                K.cylinder_substeps(s, self._geom, self.terms, self.coupling_area,
                                    self.coupling_end, bd, 1, 1, dt, one, one_b, self._flows,
                                    lw.force, lw.static, lw.leak_a, lw.leak_b, lw.advance,
                                    0, 0, lw.params, lw.state)
                for e, q in hooks:
                    if q >= 0:
                        lw.advance[q](lw.params[q], lw.state[q], dt, s[K.S_X], s[K.S_V])
                    else:
                        e.advance(dt, s[K.S_X], s[K.S_V])
            pa_s[i] = one[0]
            pb_s[i] = one_b[0]
