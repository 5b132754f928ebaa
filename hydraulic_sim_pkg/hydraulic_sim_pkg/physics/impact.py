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

Sub-stepping: ``free_step`` in flight; in contact, 1/20 of the contact's linearised period
(``sqrt(k(d)/m)``, ``k = 1.5 K sqrt(d)`` for Hertz) and no less than ``contact_step``, so a
millisecond-long impact gets thousands of steps and a sphere at rest on the plate a few per
exchange; on approach, steps that land it within half the remaining gap; velocities first
(damping and the rod impedance implicit), then positions. Energy ledger (J): sphere kinetic +
potential, work done by the contact on the plate, energy dissipated in the contact and
elastic energy stored in it; their sum stays equal to the sphere's initial energy
(``energy_balance_error``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from ..units import G
from .component import Component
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
        self.zp = params.plate_initial_position
        self.vp = 0.0
        self.zs = self.zp + params.sphere_radius + params.drop_height  # sphere centre
        self.vs = 0.0
        self.released = False
        self.v_in = 0.0  # approach speed of the current contact
        self.in_contact = False
        self.contacts = 0
        # energy ledger [J]
        self.work_on_plate = 0.0
        self.dissipated = 0.0
        self.elastic = 0.0
        self.initial_energy = self.sphere_energy()
        self.energy_balance_error = 0.0
        self.peak_force = 0.0

    def sphere_energy(self) -> float:
        """Kinetic plus potential energy of the sphere (potential from z = 0) [J]."""
        return 0.5 * self.p.sphere_mass * self.vs ** 2 + self.p.sphere_mass * G * self.zs

    def initialize(self, t0: float) -> None:
        self.rod.f = self.vp
        self._publish(0.0)

    def _publish(self, force: float) -> None:
        o = self.outputs
        o["plate_z"], o["plate_v"] = self.zp, self.vp
        o["sphere_z"], o["sphere_v"] = self.zs, self.vs
        o["contact_force"] = force
        o["energy_error"] = self.energy_balance_error

    def _contact_force(self, d: float, dd: float) -> tuple[float, float]:
        """(total contact force, its elastic part) for penetration d and its rate dd."""
        p = self.p
        if d <= 0.0:
            return 0.0, 0.0
        if p.model == "linear":
            fe = p.linear_stiffness * d
            return max(fe + p.linear_damping * dd, 0.0), fe
        fe = self.k_hertz * d ** 1.5
        v_in = max(self.v_in, 1e-3)
        lam = 3.0 * (1.0 - p.restitution ** 2) / (4.0 * v_in)
        return max(fe * (1.0 + lam * dd), 0.0), fe

    def _omega(self, d: float, m_eff: float) -> float:
        """Angular frequency of the contact linearised at penetration ``d`` [rad/s], with the
        damping's rate limit folded in (an explicit damper needs dt < 2 m/C)."""
        p = self.p
        if p.model == "linear":
            k, c = p.linear_stiffness, p.linear_damping
        else:
            d = max(d, 1e-7)
            k = 1.5 * self.k_hertz * math.sqrt(d)
            c = self.k_hertz * d ** 1.5 * 3.0 * (1.0 - p.restitution ** 2) / (
                4.0 * max(self.v_in, 1e-3))
        return max(math.sqrt(k / m_eff), 0.1 * c / m_eff)

    def step(self, t: float, h: float) -> None:
        p = self.p
        c, z = (self.rod.c, self.rod.zc) if self.rod.connected else (
            p.plate_mass * G, 0.0)
        ms, mp, r = p.sphere_mass, p.plate_mass, p.sphere_radius
        tau = 0.0
        f_c = 0.0
        f_max = 0.0
        m_eff = ms * mp / (ms + mp)
        while tau < h - 1e-15:
            if not self.released and t + tau >= p.release_time:
                self.released = True
            gap = (self.zs - r) - self.zp
            closing = self.vp - self.vs  # > 0 when approaching
            dt = min(p.free_step, h - tau)
            if self.released:
                if gap <= 0.0:  # in contact: resolve the contact's own period
                    dt = min(dt, max(p.contact_step, 0.05 / self._omega(-gap, m_eff)))
                elif closing > 0.0 and gap < closing * p.free_step * 2.0 + 1e-6:
                    # about to touch: land within a small fraction of the step
                    dt = min(dt, max(p.contact_step, 0.5 * gap / closing))
            d = -gap
            if d > 0.0 and not self.in_contact:
                self.in_contact = True
                self.contacts += 1
                self.v_in = max(closing, 1e-3)
            elif d <= 0.0:
                self.in_contact = False
            f_c, f_el = self._contact_force(d, closing)
            # velocities: rod impedance implicit; sphere held until release
            vp_new = (self.vp + dt / mp * (c - mp * G - f_c)) / (1.0 + dt * z / mp)
            if self.released:
                vs_new = self.vs + dt / ms * (f_c - ms * G)
            else:
                vs_new = vp_new if d > 0.0 else 0.0
            # ledger: power of the contact force on each body, midpoint velocities
            vp_mid, vs_mid = 0.5 * (self.vp + vp_new), 0.5 * (self.vs + vs_new)
            self.work_on_plate += -f_c * vp_mid * dt  # the plate receives -F_c
            elastic_power = f_el * (vp_mid - vs_mid)
            self.dissipated += (f_c - f_el) * (vp_mid - vs_mid) * dt
            self.elastic += elastic_power * dt
            self.vp, self.vs = vp_new, vs_new
            self.zp += vp_new * dt
            if self.released:
                self.zs += vs_new * dt
            else:
                self.zs = self.zp + r + p.drop_height
                self.initial_energy = self.sphere_energy()
                self.work_on_plate = self.dissipated = self.elastic = 0.0
            f_max = max(f_max, f_c)
            tau += dt
        self.peak_force = max(self.peak_force, f_max)
        if self.released:
            total = self.sphere_energy() + self.work_on_plate + self.dissipated + self.elastic
            scale = max(self.initial_energy - ms * G * (self.zp + r), 1.0)
            self.energy_balance_error = (total - self.initial_energy) / scale
        self.rod.f = self.vp
        self.rod.e = c - z * self.vp
        self._publish(f_c)
