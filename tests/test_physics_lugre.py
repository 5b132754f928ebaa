"""LuGre friction (Canudas de Wit et al., 1995) as the kernels integrate it: the bristles carry
the rod at rest, it breaks away at F_s with a peak, slides on g(v) + sigma2 v, and the
integration converges; the same law on the cylinder kernel as on the emulated cylinder.

The drive is a force on a 30 kg mass: the emulated cylinder (pressures in, no chambers) with
the force as a cap-side pressure, and the double-acting cylinder with the force on its rod
port and both chambers open to the atmosphere. The reference of the convergence test is
this module's own integration of the LuGre ODE (scipy's Radau), not the kernels.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hydraulic_sim_pkg.physics.cylinder import Cylinder, CylinderParams
from hydraulic_sim_pkg.physics.effects.friction_coulomb import CoulombFriction
from hydraulic_sim_pkg.physics.effects.friction_lugre import LuGreFriction, LuGreParams
from hydraulic_sim_pkg.physics.emulated_cylinder import EmulatedCylinder, EmulatedCylinderParams
from hydraulic_sim_pkg.units import P_ATM
from scipy.integrate import solve_ivp

MASS = 30.0
X0 = 0.5


def emulated(force, duration: float, h: float = 2e-3, substeps: int = 20, coulomb=None,
             **lugre) -> np.ndarray:
    """Rows (t, applied force, x - x0, v, friction force) at the end of each exchange step
    ``h``; ``force(t)`` held over the step."""
    p = EmulatedCylinderParams(mass=MASS, initial_position=X0, stroke=20.0, substeps=substeps)
    cyl = EmulatedCylinder("emulated", p)
    cyl.attach_effect(LuGreFriction(LuGreParams(**lugre)))
    if coulomb:
        cyl.attach_effect(CoulombFriction(CoulombFriction.Params(**coulomb)))
    cyl.initialize(0.0)
    n = round(duration / h)
    out = np.empty((n, 5))
    for k in range(n):
        f = force(k * h)
        cyl.inputs["p_a"] = p.ambient_pressure + f / p.area_a
        cyl.inputs["p_b"] = p.ambient_pressure
        cyl.step(k * h, h)
        out[k] = ((k + 1) * h, f, cyl.x - X0, cyl.v, -cyl.outputs["friction"])
    return out


def cylinder(force, duration: float, h: float = 1e-3, **lugre) -> np.ndarray:
    """The same drive on the double-acting cylinder's kernel: rows (t, force, x - x0, v)."""
    p = CylinderParams(mass=MASS, stroke=20.0, initial_position=X0, sample_rate=1.0e4)
    cyl = Cylinder("cylinder", p)
    cyl.attach_effect(LuGreFriction(LuGreParams(**lugre)))
    for port in (cyl.A, cyl.B):  # open to the atmosphere through a negligible impedance
        port.c, port.zc, port.connected = P_ATM, 1.0e4, True
    cyl.rod.zc, cyl.rod.connected = 0.0, True  # a pure force on the rod: F = -c
    cyl.initialize(0.0)
    n = round(duration / h)
    out = np.empty((n, 4))
    for k in range(n):
        f = force(k * h)
        cyl.rod.c = -f
        cyl.step(k * h, h)
        out[k] = ((k + 1) * h, f, cyl.x - X0, cyl.v)
    return out


def g(v, fc: float, fs: float, vs: float):
    return fc + (fs - fc) * np.exp(-((np.asarray(v) / vs) ** 2))


@pytest.mark.parametrize("fs", [600.0, 1200.0])
def test_breaks_away_at_the_static_force_with_a_peak(fs):
    # quasi-static loading: the ramp (100 N/s past 0.9 F_s) is slow beside sigma0 v_s =
    # 1e5 N/s, so the bristles carry the rod up to g(0) = F_s; once it slides past v_s the
    # friction falls to F_c (sigma2 = 0: the force the bristles carry is all the friction)
    f0, rate = 0.9 * fs, 100.0

    def ramp(t):
        return min(1000.0 * t, f0) + max(t - f0 / 1000.0, 0.0) * rate

    o = emulated(ramp, f0 / 1000.0 + 0.12 * fs / rate, coulomb_force=300.0, static_force=fs,
                 bristle_stiffness=1.0e7, viscous_coefficient=0.0)
    _, f, x, v, fric = o.T
    assert np.all(np.abs(x[f < 0.8 * fs]) < fs / 1.0e7 * 3.0)  # presliding only, < 3 F_s/sigma0
    i_peak = int(np.argmax(fric))
    assert fs * 0.98 < fric[i_peak] <= fs * 1.001, fric[i_peak]
    i_away = int(np.argmax(v > 0.01))
    assert v[i_away] > 0.01 and f[i_away] == pytest.approx(fs, rel=0.02)
    assert fric[-1] == pytest.approx(300.0, rel=0.01)  # sliding far past v_s: F_c
    assert v[-1] > 0.2


@pytest.mark.parametrize("sigma0", [1.0e6, 4.0e6])
def test_presliding_displacement_is_the_bristle_spring(sigma0):
    # a slow ramp to a small force, then held: the rod sits on the bristles. Quasi-static
    # LuGre: dx = dz / (1 - sigma0 z / F_s) with sigma0 z = F, so
    # x = -(F_s / sigma0) ln(1 - F / F_s), which is F / sigma0 (1 + F / (2 F_s) + ...)
    fs, force = 600.0, 30.0
    o = emulated(lambda t: min(100.0 * t, force), 0.6, static_force=fs, coulomb_force=300.0,
                 bristle_stiffness=sigma0)
    x, v = o[-1, 2], o[-1, 3]
    assert abs(v) < 1e-6
    assert x == pytest.approx(-(fs / sigma0) * math.log(1.0 - force / fs), rel=0.01)
    assert x == pytest.approx(force / sigma0, rel=0.03)
    back = emulated(lambda t: -min(100.0 * t, force), 0.6, static_force=fs,
                    coulomb_force=300.0, bristle_stiffness=sigma0)
    assert back[-1, 2] == pytest.approx(-x, rel=1e-6)


@pytest.mark.parametrize("force", [650.0, 900.0, 1500.0, -900.0])
def test_steady_sliding_friction_is_the_stribeck_curve(force):
    # sigma2 = 8000 N s/m > max |g'(v)| (5.1e3): g(v) + sigma2 v rises with v, so each force
    # has one steady speed, from the Stribeck region (v ~ 0.15 v_s) to far past it
    fc, fs, vs, s2 = 300.0, 600.0, 0.05, 8000.0
    o = emulated(lambda t: force, 1.2, coulomb_force=fc, static_force=fs,
                 stribeck_velocity=vs, viscous_coefficient=s2)
    v = o[-1, 3]
    assert abs(o[-1, 3] - o[-10, 3]) < 1e-6  # steady
    assert np.sign(v) * (g(v, fc, fs, vs) + s2 * abs(v)) == pytest.approx(force, rel=2e-3)
    assert o[-1, 4] == pytest.approx(force, rel=2e-3)  # the friction balances the force


def _reference(fc, fs, vs, s0, s1, s2, ramp, t_end):
    def rhs(t, y):
        _, v, z = y
        dz = v - s0 * abs(v) * z / g(v, fc, fs, vs)
        return [v, (ramp(t) - (s0 * z + s1 * dz + s2 * v)) / MASS, dz]
    return solve_ivp(rhs, (0.0, t_end), [0.0, 0.0, 0.0], method="Radau", rtol=1e-9,
                     atol=[1e-12, 1e-10, 1e-13], dense_output=True, max_step=2e-4)


def test_converges_to_the_lugre_ode_under_a_halved_step():
    # presliding, break-away and sliding at the default bristles (sigma0 1e6, sigma1 1e3):
    # a ramp of 2000 N/s; the exchange step (the force held over it) and the sub-step halve
    fc, fs, vs, s0, s1, s2 = 300.0, 600.0, 0.01, 1.0e6, 1.0e3, 500.0
    t_end = 0.45

    def ramp(t):
        return 2000.0 * t

    ref = _reference(fc, fs, vs, s0, s1, s2, ramp, t_end)
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        o = emulated(ramp, t_end, h=h, substeps=2, coulomb_force=fc, static_force=fs,
                     stribeck_velocity=vs, bristle_stiffness=s0, bristle_damping=s1,
                     viscous_coefficient=s2)
        errors.append(np.max(np.abs(o[:, 2] - ref.sol(o[:, 0])[0])))
    travel = abs(ref.sol(t_end)[0])
    assert travel > 0.01  # it broke away and slid
    assert errors[0] < 0.05 * travel
    assert errors[1] < 0.6 * errors[0] and errors[2] < 0.6 * errors[1], errors


def test_cylinder_kernel_has_the_same_law_as_the_emulated_cylinder():
    # the double-acting cylinder with its chambers open: the same mass, drive and LuGre at
    # the same 1e-4 s sub-step, through presliding, break-away and sliding
    lugre = {"coulomb_force": 300.0, "static_force": 600.0, "bristle_stiffness": 1.0e6}

    def ramp(t):
        return 2000.0 * t

    em = emulated(ramp, 0.4, h=1e-3, substeps=10, **lugre)
    cy = cylinder(ramp, 0.4, h=1e-3, **lugre)
    assert np.max(np.abs(cy[:, 2])) > 0.01
    assert np.max(np.abs(cy[:, 2] - em[:, 2])) < 1e-3 * np.max(np.abs(em[:, 2]))


def test_coulomb_stiction_holds_the_rod_against_drive_and_bristles_together():
    # Coulomb (F_s 500 N, F_c 400 N) beside LuGre (F_s 600 N): below 500 N nothing moves;
    # above it the rod creeps in micro-slips (Coulomb's 100 N drop swings it onto the
    # bristles by up to twice that) until the bristles carry their F_s: gross sliding starts
    # between 400 + 600 - 2 * 100 and 500 + 600 N, far above the Coulomb stiction alone
    both = {"coulomb": {"coulomb_force": 400.0, "static_force": 500.0},
            "coulomb_force": 300.0, "static_force": 600.0, "bristle_stiffness": 1.0e7,
            "viscous_coefficient": 0.0}
    o = emulated(lambda t: min(2000.0 * t, 900.0) + max(t - 0.45, 0.0) * 200.0, 1.8, **both)
    f, x = o[:, 1], o[:, 2]
    assert np.all(x[f < 499.0] == 0.0)
    away = f[int(np.argmax(np.abs(x) > 0.01))]
    assert 880.0 < away < 1110.0, away
