"""Single-chamber cylinder carrying its load mass under gravity (seed 003 master and slave).

One working chamber (port ``A``) under the piston; the other side is vented to the ambient
pressure or, for a double-acting cylinder whose rod-side loop is pre-charged and not
modelled as lines, held at a constant ``back_pressure`` on the annulus ``back_area``. The
load (calibrated masses, carriage, piston and rod: ``load_mass + moving_mass``) rides on the
rod; ``angle = 90`` is vertical, rod up. Both ends of the stroke are free: the master mass
falls from the top, the slave mass is lifted from the bottom.

Chamber (Merritt eq. 2-7), flow q into the chamber, x from the bottom of the stroke:

    V = V0 + A x
    dp/dt = Be(p) / V * (q - A v - q_gap - q_eff)

Piston and load (Newton), absolute pressures, +x = up the axis:

    m dv/dt = p A - p_back A_back - p_atm (A - A_back) - m g sin(angle) + F_load + F_seal

Seal and clearance (Durfee and Xia, "Modeling of tiny hydraulic cylinders", 2011; seed 003,
eq. 15 and 17), for a piston of diameter D = bore with a clearance gap delta over a land of
length l (delta = 0: a contact seal or a rolling diaphragm, no gap):

    q_gap   = pi D delta^3 / (12 mu l) * (p - p_side)      Poiseuille flow through the gap
    F_shear = -pi mu D l / delta * v                        Couette shear in the gap
    F_seal  = -sign(v) (F_c + k_p (p - p_atm)^+) - F_shear  fixed and pressure-proportional
                                                            seal friction, stiction F_s

The seed's eq. 15 also has a pressure term on the gap annulus (-0.5 pi delta P D, < 1 % of
the pressure force for delta = 10 um) and eq. 17 a Couette flow term 0.5 pi U delta D
(< 0.1 % of A U); both are left out. Eq. 16 and 18 (O-ring hydrodynamic friction and
leakage, from a film-thickness theory that diverges as P -> 0) are replaced by the fixed
and proportional terms above, which is what a contact seal's measured friction looks like.

The seal terms are the cylinder's own parameters (so master and slave can differ) and
share the compiled friction law of the effect library: they add to the same terms vector
(``physics.kernels``: ``T_FC``, ``T_FS``, ``T_SEAL_KP``, ``T_B``) as the built-in effects
attached to this cylinder (``coulomb_friction``, ``viscous_friction``, ``stribeck_friction``,
``lugre_friction``, ``seal_pressure_friction``, ``external_leakage``, ``entrained_air``,
with ``component: NAME`` in the rig's effects), and :func:`physics.kernels.effect_force`,
``static_limit``, ``bulk_modulus``, ``lugre_velocity``, ``lugre_z`` and ``cavitate``
evaluate them. ``air_fraction`` is air trapped in the ram's chamber: compliance only
(Merritt eq. 2-27 in ``bulk_modulus``), the air that ``chamber_air`` adds to a double-acting
cylinder; it is held in the terms' air slots (``T_AIR_X0``, ``T_AIR_P0``) because the ram
lumps no hose, and it does not aerate the pump's delivery as ``entrained_air`` does.

End stops: a stiff damped bumper on the penetration depth d beyond either end,
``F_stop = k_stop d + c_stop d'`` (the carriage and the frame are not rigid; it also lets the
water column, whose inertia reflected to the piston is rho L A^2 / A_tube, about 2 kg for
the seed's tube, stop over a few milliseconds instead of within one exchange step, where a
TLM coupling cannot conserve energy); ``stop_stiffness = 0`` clamps inelastically instead.

A latch holds the rod until ``release_time`` (the experimenter lets the master mass go, as
in the seed's runs, which start at rest): until then the chamber takes no flow.

Sub-steps: semi-implicit Euler (velocity implicit in the rod's viscous terms, the bumper's
damping and the LuGre force, Karnopp stiction; then position; then the chamber pressure
with the TLM line implicit), at least ``substeps`` per exchange step and enough that the
oil column's natural frequency sqrt(Be A^2 / (V m)) is resolved with 20 steps per radian.

Energies booked per run [J]: ``energy_port`` (absolute-pressure work of the fluid
entering through A), ``energy_friction`` (seal and shear), ``energy_stop`` (dissipated in
the end-stop bumpers, or the kinetic energy lost in an inelastic clamp), ``energy_leak``
(p q_gap and the effects' leakage at the chamber pressure), ``work_piston`` (fluid work on
the piston, p A v).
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
from .layout import layout
from .params import ParamSet, nonneg, param, positive

# state vector
(R_X, R_V, R_P, R_Z, R_DZ, R_VOID, R_EPORT, R_EFRIC, R_ESTOP, R_ELEAK, R_WPIST,
 R_VIN) = range(12)
N_RSTATE = 12
# geometry vector
(Q_A, Q_S, Q_V0, Q_M, Q_FCONST, Q_VSTICK, Q_PVAP, Q_BE, Q_KGAP, Q_PSIDE, Q_PBACK, Q_KSTOP,
 Q_CSTOP) = range(13)
N_RGEOM = 13


@dataclass(frozen=True)
class RamCylinderParams(ParamSet):
    section = "ram_cylinder"
    bore: float = positive(0.0178, "m", "bore B = piston diameter (seed 003, Table 6)")
    stroke: float = positive(0.0178, "m", "stroke S (seed 003, Table 6)")
    dead_volume: float = positive(1.0e-6, "m^3", "chamber volume at x = 0, fittings included")
    load_mass: float = nonneg(1.0, "kg", "calibrated masses on the carriage")
    moving_mass: float = positive(0.05, "kg", "piston, rod and carriage")
    angle: float = param(90.0, "deg", "inclination of the axis; 90 = vertical, rod up",
                         lo=-90.0, hi=90.0)
    initial_position: float = nonneg(0.0, "m", "x at t = 0 (0 = bottom of the stroke)")
    initial_pressure: float = nonneg(0.0, "Pa", "absolute chamber pressure at t = 0 (0: the "
                                     "line's, i.e. the rig's initial_pressure, the pre-charge)")
    ambient_pressure: float = positive(P_ATM, "Pa", "pressure on the vented side and the rod")
    back_area: float = nonneg(0.0, "m^2", "annulus held at back_pressure (0: vented)")
    back_pressure: float = nonneg(0.0, "Pa", "absolute pressure on back_area (0: the initial "
                                  "pressure, a rod-side loop at the same pre-charge)")
    seal_force: float = nonneg(0.0, "N", "fixed (Coulomb) seal friction F_c")
    static_force: float = nonneg(0.0, "N", "breakaway seal force F_s at rest")
    seal_pressure_coefficient: float = nonneg(0.0, "N/Pa", "k_p: seal friction per Pa "
                                              "(gauge) in the chamber")
    clearance: float = nonneg(0.0, "m", "radial clearance gap delta (0: sealed)", hi=1e-3)
    land_length: float = positive(5.0e-3, "m", "length l of the piston land in the gap")
    air_fraction: float = param(0.0, "1", "undissolved air in the chamber, volume fraction "
                                "at the ambient pressure (Merritt eq. 2-27)", lo=0.0, hi=0.2)
    substeps: float = param(1, "1", "least integration sub-steps per exchange step",
                            lo=1, hi=10000)
    stick_velocity: float = positive(1e-5, "m/s", "Karnopp stick window |v| < v_stick")
    load_force: float = param(0.0, "N", "constant external force on the rod, +x = up",
                              lo=-1e6, hi=1e6)
    stop_stiffness: float = nonneg(1.0e6, "N/m", "end-stop bumper stiffness k_stop "
                                   "(0: inelastic clamp)")
    stop_damping: float = nonneg(2.0e3, "N s/m", "end-stop bumper damping c_stop")
    release_time: float = nonneg(0.0, "s", "the rod is held (a latch on the carriage) until "
                                 "then; 0: free from the start", hi=1e3)

    @property
    def area(self) -> float:
        """Piston area A = pi B^2 / 4 [m^2] (seed 003, eq. 13-14)."""
        return math.pi * self.bore ** 2 / 4.0

    @property
    def mass(self) -> float:
        return self.load_mass + self.moving_mass


def gap_conductance(p: RamCylinderParams, viscosity: float) -> float:
    """pi D delta^3 / (12 mu l) [m^3/(s Pa)] (seed 003, eq. 17); ``viscosity`` mu [Pa s]."""
    if p.clearance <= 0.0:
        return 0.0
    return math.pi * p.bore * p.clearance ** 3 / (12.0 * viscosity * p.land_length)


def gap_shear(p: RamCylinderParams, viscosity: float) -> float:
    """pi mu D l / delta [N s/m] (seed 003, eq. 15, second term)."""
    if p.clearance <= 0.0:
        return 0.0
    return math.pi * viscosity * p.bore * p.land_length / p.clearance


def ram_substeps(st: np.ndarray, g: np.ndarray, tm: np.ndarray, empty: np.ndarray, c: float,
                 zc: float, connected: bool, n_sub: int, dt: float) -> float:
    """Advance the cylinder ``n_sub`` steps of ``dt`` in place; returns the last port flow.

    Equations: module docstring. ``c``/``zc``: the line's wave and impedance at port A;
    ``empty``: an empty array (no telescopic stages; the kernels allocate nothing).
    """
    x, v, p, z, dz, void = st[R_X], st[R_V], st[R_P], st[R_Z], st[R_DZ], st[R_VOID]
    area, stroke, v0, m = g[Q_A], g[Q_S], g[Q_V0], g[Q_M]
    fconst, v_stick, p_vap, be0 = g[Q_FCONST], g[Q_VSTICK], g[Q_PVAP], g[Q_BE]
    k_gap, p_side, p_back = g[Q_KGAP], g[Q_PSIDE], g[Q_PBACK]
    k_stop, c_stop = g[Q_KSTOP], g[Q_CSTOP]
    p_amb = tm[K.T_P_AMB]
    has_static = tm[K.T_FS] > 0.0 or tm[K.T_SEAL_F0] > 0.0 or tm[K.T_SEAL_KP] > 0.0
    lugre = tm[K.T_LG_ON] > 0.0
    air = tm[K.T_AIR_X0] > 0.0
    k_ext = tm[K.T_LEAK_A] + tm[K.T_LEAK_I]
    e_port = e_fric = e_stop = e_leak = w_pist = v_in = 0.0
    q = 0.0
    for _ in range(n_sub):
        f_drive = p * area + fconst
        depth = -x if x < 0.0 else (x - stroke if x > stroke else 0.0)
        soft = k_stop > 0.0 and depth > 0.0
        if soft:  # bumper: spring on the penetration, damper implicit below
            f_drive += k_stop * depth if x < 0.0 else -k_stop * depth
        f_eff = K.effect_force(tm, empty, empty, x, v, p, p_back, 0.0)
        v_old = v
        f_hold = f_drive - tm[K.T_LG_S0] * z if lugre else f_drive  # against the bristles
        if has_static and not soft and abs(v) < v_stick and \
                abs(f_hold) <= K.static_limit(tm, p, p_back):
            v = 0.0
        else:
            b_eff = 0.0
            if v != 0.0:
                b_eff = K.speed_damping(tm, empty, empty, x, v, p, p_back, 0.0, f_eff)
            c_b = c_stop if soft else 0.0
            if lugre:  # the LuGre force implicit (kernels.lugre_velocity)
                v = K.lugre_velocity(tm, z, m * v / dt + f_drive + f_eff + b_eff * v,
                                     m / dt + b_eff + c_b, v, dt)
            else:
                v = (v + dt / m * (f_drive + f_eff + b_eff * v)) / \
                    (1.0 + dt * (b_eff + c_b) / m)
            if has_static and not soft and v * v_old < 0.0:
                v = 0.0
            if soft:
                e_stop += c_b * v * v * dt
        x_old = x
        x += v * dt
        if k_stop <= 0.0:  # inelastic clamp
            if x <= 0.0:
                x = 0.0
                if v < 0.0:
                    e_stop += 0.5 * m * v * v
                    v = 0.0
            elif x >= stroke:
                x = stroke
                if v > 0.0:
                    e_stop += 0.5 * m * v * v
                    v = 0.0
        moved = x - x_old  # the work terms on the displacement that happened (stops)
        e_fric -= f_eff * moved
        w_pist += p * area * moved
        if lugre:
            z_new = K.lugre_z(tm, z, v, dt)
            dz = (z_new - z) / dt
            e_fric += (tm[K.T_LG_S0] * z_new + tm[K.T_LG_S1] * dz + tm[K.T_LG_S2] * v) * moved
            z = z_new
        leak = k_gap * (p - p_side) + k_ext * max(p - p_amb, 0.0)
        vol = v0 + area * x
        be = K.bulk_modulus(tm, p, be0) if air else be0
        p, q, void = K.chamber_step(p, -area * v, leak, vol, be, dt, c, zc, connected, void,
                                    p_vap)
        e_port += p * q * dt
        e_leak += p * leak * dt
        v_in += q * dt
    st[R_X], st[R_V], st[R_P], st[R_Z], st[R_DZ], st[R_VOID] = x, v, p, z, dz, void
    st[R_EPORT] += e_port
    st[R_EFRIC] += e_fric
    st[R_ESTOP] += e_stop
    st[R_ELEAK] += e_leak
    st[R_WPIST] += w_pist
    st[R_VIN] += v_in
    return q


_EMPTY = np.zeros(0)
RAM_OUT = layout("RamOut", ("x", "v", "p", "q", "energy_port", "volume_in",
                            "energy_friction", "energy_stop"))
#: port signals :func:`ram_step` sets to an output, to the bit (recorded once)
RAM_PORT_OUT = {"A.e": "p", "A.f": "q"}


def ram_step(pt: np.ndarray, i: int, st: np.ndarray, g: np.ndarray, tm: np.ndarray,
             empty: np.ndarray, out: np.ndarray, t: float, h: float, n_sub: int,
             release_time: float) -> bool:
    """One exchange step of the cylinder on port row ``i`` of ``pt``: held by the latch
    until ``release_time`` (a closed end, p = c, no flow), else ``n_sub`` sub-steps of
    :func:`ram_substeps`; ``out`` gets ``RAM_OUT``. False when the state left the finite
    range (the port is then left as it was)."""
    if t + h <= release_time:
        if pt[i, PORT.connected] > 0.0:
            st[R_P] = pt[i, PORT.c]
        pt[i, PORT.f] = 0.0
    else:
        q = ram_substeps(st, g, tm, empty, pt[i, PORT.c], pt[i, PORT.zc],
                         pt[i, PORT.connected] > 0.0, n_sub, h / n_sub)
        if not (math.isfinite(st[R_P]) and math.isfinite(st[R_V])):
            return False
        pt[i, PORT.f] = q
    pt[i, PORT.e] = st[R_P]
    out[RAM_OUT.x], out[RAM_OUT.v], out[RAM_OUT.p] = st[R_X], st[R_V], st[R_P]
    out[RAM_OUT.q] = pt[i, PORT.f]
    out[RAM_OUT.energy_port], out[RAM_OUT.volume_in] = st[R_EPORT], st[R_VIN]
    out[RAM_OUT.energy_friction], out[RAM_OUT.energy_stop] = st[R_EFRIC], st[R_ESTOP]
    return True


if K.JIT:
    ram_substeps = K.jit(ram_substeps)
    ram_step = K.jit(ram_step)


class RamCylinder(Component):
    """C-type at its port (a compliant chamber), like :class:`physics.cylinder.Cylinder`."""

    kind = "ram_cylinder"
    Params = RamCylinderParams

    def __init__(self, name: str, params: RamCylinderParams, bulk_modulus: float = 2.2e9,
                 vapour_pressure: float = 2.3e3, viscosity: float = 1.0e-3) -> None:
        super().__init__(name)
        if params.initial_position > params.stroke:
            raise ConfigError(f"initial_position {params.initial_position} m exceeds the "
                              f"stroke {params.stroke} m", key=f"{name}.initial_position")
        if params.back_area >= params.area:
            raise ConfigError(f"back_area {params.back_area} m^2 must be less than the piston "
                              f"area {params.area:.4g} m^2", key=f"{name}.back_area")
        self.p = params
        self.viscosity = viscosity
        self.A = self.add_port("A", "hydraulic", "working chamber under the piston")
        self._geom = np.zeros(N_RGEOM)
        self._state = np.zeros(N_RSTATE)
        self.bulk_modulus = bulk_modulus
        self.vapour_pressure = vapour_pressure
        self.initial_pressure = params.initial_pressure or P_ATM
        self.back_pressure = params.back_pressure or self.initial_pressure
        self.terms = K.new_terms(params.ambient_pressure, params.stroke)
        self._n_sub = (0.0, 1)
        self._out = np.zeros(len(RAM_OUT))

    @classmethod
    def build(cls, name: str, params: RamCylinderParams, fluid) -> RamCylinder:
        return cls(name, params, fluid.bulk_modulus, fluid.vapour_pressure,
                   fluid.dynamic_viscosity)

    # -- read-only views -------------------------------------------------------------------
    x = property(lambda self: float(self._state[R_X]))
    v = property(lambda self: float(self._state[R_V]))
    pressure = property(lambda self: float(self._state[R_P]))
    energy_port = property(lambda self: float(self._state[R_EPORT]))
    energy_friction = property(lambda self: float(self._state[R_EFRIC]))
    energy_stop = property(lambda self: float(self._state[R_ESTOP]))
    energy_leak = property(lambda self: float(self._state[R_ELEAK]))
    work_piston = property(lambda self: float(self._state[R_WPIST]))
    cavity_volume = property(lambda self: float(self._state[R_VOID]))

    @property
    def weight(self) -> float:
        """m g sin(angle) [N]: the load's weight along the axis."""
        return self.p.mass * G * math.sin(math.radians(self.p.angle))

    @property
    def constant_force(self) -> float:
        """The constant pressure and load forces on the piston without gravity [N], +x up."""
        return float(self._geom[Q_FCONST]) + self.weight

    def potential_energy(self, x: float | None = None) -> float:
        """m g sin(angle) x [J] from the bottom of the stroke."""
        return self.weight * (self.x if x is None else x)

    def kinetic_energy(self) -> float:
        return 0.5 * self.p.mass * self.v ** 2

    def stop_energy(self) -> float:
        """Elastic energy in the end-stop bumper, k_stop depth^2 / 2 [J]."""
        x, s = self.x, self.p.stroke
        depth = -x if x < 0.0 else max(x - s, 0.0)
        return 0.5 * self.p.stop_stiffness * depth ** 2

    def _set_geometry(self) -> None:
        params, g = self.p, self._geom
        a = params.area
        vented = params.back_area <= 0.0
        p_back = params.ambient_pressure if vented else self.back_pressure
        g[Q_A], g[Q_S], g[Q_V0], g[Q_M] = a, params.stroke, params.dead_volume, params.mass
        g[Q_FCONST] = (-p_back * params.back_area
                       - params.ambient_pressure * (a - params.back_area)
                       - self.weight + params.load_force)
        g[Q_VSTICK], g[Q_PVAP], g[Q_BE] = (params.stick_velocity, self.vapour_pressure,
                                           self.bulk_modulus)
        g[Q_KGAP] = gap_conductance(params, self.viscosity)
        g[Q_PSIDE] = g[Q_PBACK] = p_back
        g[Q_KSTOP], g[Q_CSTOP] = params.stop_stiffness, params.stop_damping

    def initialize(self, t0: float) -> None:
        p = self.p
        if not p.initial_pressure and self.A.connected:
            self.initial_pressure = self.A.e  # the line's quiescent pressure: the pre-charge
        self.back_pressure = p.back_pressure or self.initial_pressure
        self._set_geometry()
        self._state[:] = 0.0
        self._state[R_X] = p.initial_position
        self._state[R_P] = self.initial_pressure
        self.terms = K.new_terms(p.ambient_pressure, p.stroke)
        t = self.terms
        t[K.T_FC] += p.seal_force
        t[K.T_FS] += max(p.static_force, p.seal_force) if (p.static_force or p.seal_force) \
            else 0.0
        t[K.T_SEAL_KP] += p.seal_pressure_coefficient
        t[K.T_B] += gap_shear(p, self.viscosity)
        if p.air_fraction > 0.0:
            t[K.T_AIR_X0], t[K.T_AIR_P0] = p.air_fraction, p.ambient_pressure
        for eff in self.effects:
            eff.configure_cylinder(self)
            if not eff.kernel_terms(t, self) or overrides(eff, "force"):
                raise ConfigError(f"effect {eff.name}: the ram cylinder takes built-in "
                                  "effects only (they fill the compiled terms vector)",
                                  key=f"effects.{eff.name}")
        if t[K.T_TC_ON] > 0.0:
            raise ConfigError("telescopic_coupling does not act on a ram cylinder",
                              key="effects.telescopic_coupling")
        self.A.e = self.pressure
        self._publish()

    def _publish(self) -> None:
        s = self._state.tolist()
        self.outputs.update(zip(RAM_OUT._fields, (s[R_X], s[R_V], s[R_P], self.A.f, s[R_EPORT],
                                                  s[R_VIN], s[R_EFRIC], s[R_ESTOP]),
                                strict=True))

    def substeps_for(self, h: float) -> int:
        """Sub-steps per exchange step: ``substeps`` at least, 20 per radian of the oil
        column's natural frequency at its stiffest (smallest volume)."""
        p = self.p
        be = self._geom[Q_BE]
        w = math.sqrt((be * p.area ** 2 / p.dead_volume + p.stop_stiffness) / p.mass)
        w = max(w, p.stop_damping / p.mass / 10.0)
        return max(int(p.substeps), math.ceil(h * w * 20.0))

    def step(self, t: float, h: float) -> None:
        if self._n_sub[0] != h:
            self._n_sub = (h, self.substeps_for(h))
        pt = self.ports_in()
        if not ram_step(pt, 0, self._state, self._geom, self.terms, _EMPTY, self._out, t, h,
                        self._n_sub[1], self.p.release_time):
            raise SimulationError(f"{self.name}: state left the finite range at t = {t:.6g} s "
                                  f"(p={self._state[R_P]}, v={self._state[R_V]})")
        self.ports_out()
        self.outputs.update(zip(RAM_OUT._fields, self._out.tolist(), strict=True))
