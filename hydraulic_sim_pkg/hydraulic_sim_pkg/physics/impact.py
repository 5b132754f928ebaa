"""Impact load: a sphere dropped onto a plate carried by the cylinder's rod (seed 000).

Bodies (vertical axis z, up positive; gravity g):

    plate  (m_p = rho_s * a * b * t):  m_p dv_p/dt = F_rod - m_p g - F_c
    sphere (m_s, radius R):            m_s dv_s/dt = F_c - m_s g

``F_rod = c - Zc * v_p`` is the rod link's force on the plate (mechanical TLM, compression
positive), taken implicitly. Contact with penetration ``d = z_p - (z_s - R) > 0``:

- Hunt-Crossley (default): ``F_c = K d^1.5 (1 + 3(1 - e^2)/(4 v_in) * dd/dt)``, F_c >= 0, with
  the Hertz constant ``K = 4/3 E* sqrt(R)``, ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2``
  (sphere on a flat; E = 210 GPa, nu = 0.3 give E* = 115.38 GPa as in seed 000) and the
  Lankarani-Nikravesh damping for a coefficient of restitution ``e``; v_in is the approach
  speed of each contact;
- ``linear`` (the thesis' option): ``F_c = K_lin d + C_lin dd/dt``, F_c >= 0,
  K_lin = 1.07e11 N/m, C_lin = 1.07e9 N s/m (seed 000, Table 1).

Sub-stepping: ``free_step`` in flight; in an impact, ``0.05 / omega`` (``omega =
sqrt(k(d)/m)``, the contact linearised, ``k = 1.5 K sqrt(d)`` for Hertz) and no less than
``contact_step``, so a millisecond-long impact gets about a hundred steps; as the sphere settles
on the plate (the oscillation about the contact's equilibrium small beside the penetration)
longer steps, up to ``0.5 / omega``, for the same position error per step
(:func:`_contact_dt`): at rest one per 0.1 ms exchange; on approach, steps that land it
within half the remaining gap; velocities first (the rod impedance implicit), then
positions. Energy ledger (J): sphere kinetic +
potential, work done by the contact on the plate, energy dissipated in the contact and
elastic energy stored in it; their sum stays equal to the sphere's initial energy
(``energy_balance_error``).

The equations are :func:`impact_step`, compiled, called by :meth:`ImpactLoad.step` and by
the in-process compiled loop alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..units import G
from .component import PORT, Component
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class ImpactParams(ParamSet):
    section = "impact"
    sphere_mass: float = positive(261.0, "kg", "sphere mass (seed 000)")
    sphere_radius: float = positive(0.1, "m", "sphere radius (0.2 m diameter)")
    drop_height: float = nonneg(1.0, "m", "gap between sphere and plate at release")
    release_time: float = nonneg(1.0, "s", "time the sphere is released")
    plate_mass: float = positive(392.5, "kg", "plate mass (1 x 1 x 0.05 m steel, 7850 kg/m^3)")
    youngs_modulus: float = positive(210e9, "Pa", "E of sphere and plate (steel)")
    poisson_ratio: float = param(0.3, "1", "nu of sphere and plate", lo=0.0, hi=0.5,
                                 hi_open=True)
    restitution: float = param(0.6, "1", "coefficient of restitution (Hunt-Crossley)",
                               lo=0.05, hi=1.0)
    model: str = param("hunt_crossley", "-", "hunt_crossley or linear")
    linear_stiffness: float = positive(1.07e11, "N/m", "K of the linear option (seed 000)")
    linear_damping: float = nonneg(1.07e9, "N s/m", "C of the linear option (seed 000)")
    contact_step: float = positive(2e-7, "s", "smallest integration step in contact")
    free_step: float = positive(1e-4, "s", "integration step in free flight")
    plate_initial_position: float = param(0.0, "m", "plate height at t = 0")


IMPACT = param_layout("ImpactRow", ImpactParams, ("linear", "k_hertz"))
IMPACT_STATE = layout("ImpactState", (
    "zp", "vp", "zs", "vs", "released", "v_in", "in_contact", "contacts", "work_on_plate",
    "dissipated", "elastic", "initial_energy", "energy_balance_error", "peak_force"))
IMPACT_OUT = layout("ImpactOut", ("plate_z", "plate_v", "sphere_z", "sphere_v",
                                  "contact_force", "energy_error"))
#: port signals :func:`impact_step` sets to an output, to the bit (recorded once)
IMPACT_PORT_OUT = {"rod.f": "plate_v"}


def _sphere_energy(ms: float, vs: float, zs: float) -> float:
    """Kinetic plus potential energy of a sphere of mass ``ms`` at height ``zs`` moving at
    ``vs`` (potential from z = 0) [J]."""
    return 0.5 * ms * vs ** 2 + ms * G * zs


def sphere_energy(prm: np.ndarray, st: np.ndarray) -> float:
    """Kinetic plus potential energy of the sphere in state row ``st`` [J]."""
    return _sphere_energy(prm[IMPACT.sphere_mass], st[IMPACT_STATE.vs], st[IMPACT_STATE.zs])


def _contact_force(prm: np.ndarray, d: float, d15: float, dd: float, v_in: float
                   ) -> tuple[float, float]:
    """(total contact force, its elastic part) for penetration d (``d15 = d^1.5``) and
    its rate dd, approach speed ``v_in``."""
    if d <= 0.0:
        return 0.0, 0.0
    if prm[IMPACT.linear] > 0.0:
        fe = prm[IMPACT.linear_stiffness] * d
        return max(fe + prm[IMPACT.linear_damping] * dd, 0.0), fe
    fe = prm[IMPACT.k_hertz] * d15
    lam = 3.0 * (1.0 - prm[IMPACT.restitution] ** 2) / (4.0 * max(v_in, 1e-3))
    return max(fe * (1.0 + lam * dd), 0.0), fe


def _contact_dt(prm: np.ndarray, d: float, d15: float, dd: float, a_rel: float,
                dt_max: float, m_eff: float, v_in: float) -> float:
    """Sub-step in contact [s], at most ``dt_max``, for penetration ``d`` (``d15 = d^1.5``),
    its rate ``dd`` and acceleration ``a_rel``, approach speed ``v_in``.

    ``omega``: the contact linearised at ``d`` (``k = 1.5 K sqrt(d)`` for Hertz, ``d`` no
    less than 0.1 um), with the damping's rate limit folded in: ``max(sqrt(k / m_eff),
    0.1 C / m_eff)``, ``C`` the damping (Hunt-Crossley ``K d^1.5 3(1 - e^2)/(4 v_in)``).
    With ``A = sqrt((dd / omega)^2 + (a_rel / omega^2)^2)`` the amplitude of the oscillation
    about the contact's equilibrium and ``rho = A / d``, a step of the semi-implicit scheme
    errs in position by about ``A (omega dt)^2 / 2``, a fraction ``rho (omega dt)^2 / 2`` of
    the penetration. An impact (a Hertz contact from d = 0: rho >= 2/3 throughout, its least
    at the deepest point, where ``A = F / k = d / 1.5``) steps at ``omega dt = 0.05``; below
    ``rho = 0.5`` the step holds that error at its value for ``rho = 0.5``, ``omega dt =
    0.05 sqrt(0.5 / rho)``, up to 0.5 (reached at ``rho = 0.005``: a sphere settled on the
    plate takes one sub-step per 0.1 ms exchange instead of three), with ``C dt / m_eff <=
    0.5`` for the explicit damping (stable below 2). The settled case is tested on squares
    first (no root or division on the way)."""
    if prm[IMPACT.linear] > 0.0:
        k, c = prm[IMPACT.linear_stiffness], prm[IMPACT.linear_damping]
    else:
        if d < 1e-7:
            dk, dk15 = 1e-7, 1e-7 ** 1.5
        else:
            dk, dk15 = d, d15
        k_h = prm[IMPACT.k_hertz]
        k = 1.5 * k_h * math.sqrt(dk)
        c = k_h * dk15 * 3.0 * (1.0 - prm[IMPACT.restitution] ** 2) / (
            4.0 * max(v_in, 1e-3))
    w2 = max(k / m_eff, (0.1 * c / m_eff) ** 2)  # omega^2
    wd2 = w2 * d * d
    amp2 = dd * dd * w2 + a_rel * a_rel  # (A omega^2)^2 = rho^2 omega^4 d^2
    if (d > 0.0 and amp2 <= 2.5e-5 * w2 * wd2 and dt_max * dt_max * w2 <= 0.25
            and c * dt_max <= 0.5 * m_eff):
        return dt_max  # settled, rho <= 0.005
    omega = math.sqrt(w2)
    if d <= 0.0 or amp2 >= 0.25 * w2 * wd2:  # rho >= 0.5: an impact
        return min(dt_max, max(prm[IMPACT.contact_step], 0.05 / omega))
    rho2 = amp2 / (w2 * wd2)
    fac = 0.5 if rho2 <= 2.5e-5 else 0.05 / math.sqrt(math.sqrt(4.0 * rho2))
    dt = min(fac / omega, 0.5 * m_eff / c) if c > 0.0 else fac / omega
    return min(dt_max, max(prm[IMPACT.contact_step], dt))


def impact_step(pt: np.ndarray, ir: int, prm: np.ndarray, st: np.ndarray, out: np.ndarray,
                t: float, h: float) -> None:
    """One exchange step of the sphere and plate on port row ``ir`` (the rod), with the
    adaptive sub-steps of the module docstring; ``st`` in ``IMPACT_STATE``, ``out`` gets
    ``IMPACT_OUT``. The sub-steps run on local copies of the state (written back once)."""
    S = IMPACT_STATE
    ms, mp, r = prm[IMPACT.sphere_mass], prm[IMPACT.plate_mass], prm[IMPACT.sphere_radius]
    free_step, contact_step = prm[IMPACT.free_step], prm[IMPACT.contact_step]
    drop, t_release = prm[IMPACT.drop_height], prm[IMPACT.release_time]
    hertz = prm[IMPACT.linear] <= 0.0
    if pt[ir, PORT.connected] > 0.0:
        c, z = pt[ir, PORT.c], pt[ir, PORT.zc]
    else:
        c, z = mp * G, 0.0
    zp, vp, zs, vs = st[S.zp], st[S.vp], st[S.zs], st[S.vs]
    released, v_in, in_contact = st[S.released] > 0.0, st[S.v_in], st[S.in_contact] > 0.0
    contacts, work, dissipated, elastic = (st[S.contacts], st[S.work_on_plate],
                                           st[S.dissipated], st[S.elastic])
    initial_energy = st[S.initial_energy]
    tau = 0.0
    f_c = 0.0
    f_max = 0.0
    m_eff = ms * mp / (ms + mp)
    while tau < h - 1e-15:
        if not released and t + tau >= t_release:
            released = True
        gap = (zs - r) - zp
        closing = vp - vs  # > 0 when approaching
        d = -gap
        # d^1.5 as d sqrt(d): the same power to round-off (within one unit in the last
        # place), a square root instead of a call of pow (impact_step alone, a sphere
        # bouncing on a free plate at 0.1 ms: 250 -> 150 ns an exchange step)
        d15 = d * math.sqrt(d) if (d > 0.0 and hertz) else 0.0
        dt = min(free_step, h - tau)
        touching = released and gap <= 0.0  # the step from the contact (below)
        if released and not touching and closing > 0.0 and \
                gap < closing * free_step * 2.0 + 1e-6:
            # about to touch: land within a small fraction of the step
            dt = min(dt, max(contact_step, 0.5 * gap / closing))
        if d > 0.0 and not in_contact:
            in_contact = True
            contacts += 1.0
            v_in = max(closing, 1e-3)
        elif d <= 0.0:
            in_contact = False
        f_c, f_el = _contact_force(prm, d, d15, closing, v_in)
        if touching:
            a_rel = (c - mp * G - f_c - z * vp) / mp - (f_c / ms - G)  # d(closing)/dt
            dt = _contact_dt(prm, d, d15, closing, a_rel, dt, m_eff, v_in)
        # velocities: rod impedance implicit; sphere held until release
        vp_new = (vp + dt / mp * (c - mp * G - f_c)) / (1.0 + dt * z / mp)
        if released:
            vs_new = vs + dt / ms * (f_c - ms * G)
        else:
            vs_new = vp_new if d > 0.0 else 0.0
        # ledger: power of the contact force on each body, midpoint velocities
        vp_mid, vs_mid = 0.5 * (vp + vp_new), 0.5 * (vs + vs_new)
        work += -f_c * vp_mid * dt  # the plate receives -F_c
        elastic_power = f_el * (vp_mid - vs_mid)
        dissipated += (f_c - f_el) * (vp_mid - vs_mid) * dt
        elastic += elastic_power * dt
        vp, vs = vp_new, vs_new
        zp += vp_new * dt
        if released:
            zs += vs_new * dt
        else:
            zs = zp + r + drop
            initial_energy = _sphere_energy(ms, vs, zs)
            work = dissipated = elastic = 0.0
        f_max = max(f_max, f_c)
        tau += dt
    st[S.zp], st[S.vp], st[S.zs], st[S.vs] = zp, vp, zs, vs
    st[S.released] = 1.0 if released else 0.0
    st[S.v_in] = v_in
    st[S.in_contact] = 1.0 if in_contact else 0.0
    st[S.contacts], st[S.work_on_plate] = contacts, work
    st[S.dissipated], st[S.elastic] = dissipated, elastic
    st[S.initial_energy] = initial_energy
    st[S.peak_force] = max(st[S.peak_force], f_max)
    if released:
        total = _sphere_energy(ms, vs, zs) + work + dissipated + elastic
        scale = max(initial_energy - ms * G * (zp + r), 1.0)
        st[S.energy_balance_error] = (total - initial_energy) / scale
    pt[ir, PORT.f] = vp
    pt[ir, PORT.e] = c - z * vp
    out[IMPACT_OUT.plate_z], out[IMPACT_OUT.plate_v] = zp, vp
    out[IMPACT_OUT.sphere_z], out[IMPACT_OUT.sphere_v] = zs, vs
    out[IMPACT_OUT.contact_force] = f_c
    out[IMPACT_OUT.energy_error] = st[S.energy_balance_error]


if JIT:
    _sphere_energy = kernel(_sphere_energy)
    sphere_energy = kernel(sphere_energy, native=True)  # (called at set-up)
    _contact_force = kernel(_contact_force)
    _contact_dt = kernel(_contact_dt)
    impact_step = kernel(impact_step)


def _state_property(name: str, kind: type = float) -> property:
    i = getattr(IMPACT_STATE, name)
    return property(lambda self: kind(self.state_row[i]))


class ImpactLoad(Component):
    kind = "impact"
    Params = ImpactParams

    def __init__(self, name: str, params: ImpactParams) -> None:
        super().__init__(name)
        if params.model not in ("hunt_crossley", "linear"):
            raise ConfigError(f"model must be hunt_crossley or linear, got {params.model!r}",
                              key=f"{name}.model")
        self.p = params
        self.rod = self.add_port("rod", "mechanical", "plate on the rod: force in the link "
                                 "[N], velocity of the plate (up) [m/s]")
        nu, e_mod = params.poisson_ratio, params.youngs_modulus
        self.e_star = 1.0 / (2.0 * (1.0 - nu * nu) / e_mod)
        self.k_hertz = 4.0 / 3.0 * self.e_star * math.sqrt(params.sphere_radius)
        self.param_row = pack(IMPACT, params, linear=params.model == "linear",
                              k_hertz=self.k_hertz)
        zp = params.plate_initial_position
        self.state_row = np.zeros(len(IMPACT_STATE))
        st = self.state_row
        st[IMPACT_STATE.zp] = zp
        st[IMPACT_STATE.zs] = zp + params.sphere_radius + params.drop_height  # sphere centre
        st[IMPACT_STATE.initial_energy] = self.sphere_energy()
        self._out = np.zeros(len(IMPACT_OUT))

    # the state, read-only views [m, m/s, J, N]
    zp, vp, zs, vs = (_state_property(n) for n in ("zp", "vp", "zs", "vs"))
    released = _state_property("released", bool)
    contacts = _state_property("contacts", int)
    work_on_plate, dissipated, elastic = (_state_property(n) for n in (
        "work_on_plate", "dissipated", "elastic"))
    initial_energy = _state_property("initial_energy")
    energy_balance_error = _state_property("energy_balance_error")
    peak_force = _state_property("peak_force")

    def sphere_energy(self) -> float:
        """Kinetic plus potential energy of the sphere (potential from z = 0) [J]."""
        return float(sphere_energy(self.param_row, self.state_row))

    def initialize(self, t0: float) -> None:
        self.rod.f = self.vp
        o = self.outputs
        o["plate_z"], o["plate_v"] = self.zp, self.vp
        o["sphere_z"], o["sphere_v"] = self.zs, self.vs
        o["contact_force"] = 0.0
        o["energy_error"] = self.energy_balance_error

    def step(self, t: float, h: float) -> None:
        pt = self.ports_in()
        impact_step(pt, 0, self.param_row, self.state_row, self._out, t, h)
        self.ports_out()
        self.outputs.update(zip(IMPACT_OUT._fields, self._out.tolist(), strict=True))
