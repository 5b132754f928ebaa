"""Seed 000 impact case (thesis_impact.yaml): a 261 kg sphere dropped 1 m on the rod's plate.

The thesis reports port-A pressure swinging to about -237 bar and then +416 bar, and rod
velocities between +1.09 and -1.45 m/s. The -237 bar cannot be an absolute pressure, nor a
gauge pressure against the atmosphere: absolute pressure in a liquid cannot go below zero in
practice (mineral oil releases air and then vapour at a few kPa absolute, long before it
would carry tension), so a gauge reading is bounded below by -1.013 bar. A reading of -237 bar
must therefore be a *difference* of two pressures (their sensor reads port A minus tank/
the other side), i.e. a sign of flow reversal, not a pressure in the oil. The model below is
held to the physical facts instead: absolute chamber pressure never below the vapour
pressure, gauge readings never below -1.013 bar, energy conserved through the contact, and
the sphere ends at rest on the plate.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.metrics import summarize
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM, G

IMPACT = CONFIG_DIR / "thesis_impact.yaml"
THESIS = {"p_min_bar": -237.0, "p_max_bar": 416.0, "v_max": 1.09, "v_min": -1.45}


@pytest.fixture(scope="module")
def impact_run():
    res = run(load_config(IMPACT))
    return res, summarize(res)


def test_report_beside_the_thesis(impact_run):
    _res, m = impact_run
    imp, ch = m["impact"], m["chamber_pressure_bar"]
    v = m["velocity_extremes_m_s"]
    print("\nimpact (model vs thesis):")
    print(f"  port A pressure min {ch['a_min']:8.2f} bar g   thesis {THESIS['p_min_bar']}")
    print(f"  port A pressure max {ch['a_max']:8.2f} bar g   thesis {THESIS['p_max_bar']}")
    print(f"  piston velocity max {v['max']:8.3f} m/s     thesis {THESIS['v_max']}")
    print(f"  piston velocity min {v['min']:8.3f} m/s     thesis {THESIS['v_min']}")
    print(f"  plate velocity      {imp['plate_velocity_m_s']}")
    print(f"  peak contact force  {imp['peak_contact_force_N']:.4g} N, contacts "
          f"{imp['contacts']}, energy balance error {imp['energy_balance_error']:.2e}")
    print(f"  sensor (1 kHz) {m['sensor_bar']}")
    for key in ("a_min", "a_max", "b_min", "b_max"):
        assert np.isfinite(ch[key])
    assert imp["contacts"] >= 1
    # the impact drives the chamber pressure far above the 8 bar that holds the plate
    assert ch["a_max"] > 100.0
    # the plate is knocked down, then rebounds
    assert imp["plate_velocity_m_s"]["min"] < -0.5
    assert imp["plate_velocity_m_s"]["max"] > 0.5


def test_energy_balance_over_the_contact_closes(impact_run):
    res, m = impact_run
    assert m["impact"]["energy_balance_error"] < 0.01
    comp = res.rig.components["impact"]
    assert comp.released and comp.contacts >= 1
    assert comp.dissipated > 0.0  # restitution 0.6: the contact loses energy
    # the sphere's 1 m drop (2.56 kJ) went into the plate and the contact's losses
    drop = comp.p.sphere_mass * G * comp.p.drop_height
    assert comp.work_on_plate + comp.dissipated > 0.5 * drop


def test_absolute_pressure_never_below_vapour_pressure(impact_run):
    res, _ = impact_run
    p_vap = res.rig.fluid.vapour_pressure
    for key in ("cylinder.p_a", "cylinder.p_b"):
        assert res.samples[key].min() >= p_vap - 1e-9
        assert res.signals[key].min() >= p_vap - 1e-9
    for key, arr in res.signals.items():
        if key.endswith(".e") and key.split(".")[0] != "impact" and \
                res.rig.components[key.split(".")[0]].ports[key.split(".")[1]].domain == \
                "hydraulic":
            assert arr.min() >= p_vap - 1e-9, key
    # and it does reach it: the rebound tears the oil column in chamber A
    assert res.samples["cylinder.p_a"].min() == pytest.approx(p_vap)


def test_gauge_readings_never_below_vacuum_raw(impact_run):
    res, m = impact_run
    for port in m["pressure_extremes_bar"].values():
        assert port["min"] >= -P_ATM / 1e5 - 1e-9
    assert (res.samples["sensor.raw"].min() - P_ATM) / 1e5 >= -P_ATM / 1e5


def test_gauge_reading_never_below_vacuum_decimated(impact_run):
    _res, m = impact_run
    assert m["sensor_bar"]["min"] >= -P_ATM / 1e5


def test_sphere_comes_to_rest_on_the_plate(impact_run):
    res, _ = impact_run
    comp = res.rig.components["impact"]
    prm = comp.p
    t = res.t
    late = t > t[-1] - 0.5
    zs, zp = res.signals["impact.sphere_z"][late], res.signals["impact.plate_z"][late]
    vs, vp = res.signals["impact.sphere_v"][late], res.signals["impact.plate_v"][late]
    gap = zs - prm.sphere_radius - zp
    # static Hertz penetration under the sphere's weight: d = (m g / K)^(2/3)
    d_static = (prm.sphere_mass * G / comp.k_hertz) ** (2.0 / 3.0)
    assert np.all(gap <= 0.0)  # in contact
    assert -gap.mean() == pytest.approx(d_static, rel=0.05)
    assert np.max(np.abs(vs - vp)) < 1e-3  # no relative motion
    force = res.signals["impact.contact_force"][late]
    assert force.mean() == pytest.approx(prm.sphere_mass * G, rel=0.02)
    # sphere and plate ride the extending rod together at pump flow over area
    cyl = res.rig.components["cylinder"]
    pump = res.rig.components["pump"].p
    q = pump.displacement * pump.speed / (2 * np.pi)
    assert np.median(vs) == pytest.approx(q / cyl.p.area_a, rel=0.02)


def test_contact_sub_step_resolves_an_impact_and_lengthens_once_settled():
    from hydraulic_sim_pkg.physics.impact import IMPACT, ImpactLoad, ImpactParams, _contact_dt
    comp = ImpactLoad("impact", ImpactParams())
    prm, k_h = comp.param_row, comp.k_hertz
    ms, mp = prm[IMPACT.sphere_mass], prm[IMPACT.plate_mass]
    m = ms * mp / (ms + mp)
    v_in = 4.4  # m/s, the 1 m drop

    def omega(d):
        return math.sqrt(1.5 * k_h * math.sqrt(d) / m)

    # an impact: at its deepest point (dd = 0, a_rel = -F/m) the step stays 0.05 / omega
    d = 1.4e-3
    a_rel = -k_h * d**1.5 / m
    assert _contact_dt(prm, d, d**1.5, 0.0, a_rel, 1e-4, m, v_in) == pytest.approx(
        0.05 / omega(d), rel=1e-12)
    assert _contact_dt(prm, 1e-5, 1e-5**1.5, v_in, 0.0, 1e-4, m, v_in) == pytest.approx(
        0.05 / omega(1e-5), rel=1e-12)  # the approach
    # settled under its weight, no relative motion: the whole exchange step (0.1 ms) ...
    d = (ms * G / k_h) ** (2.0 / 3.0)
    assert _contact_dt(prm, d, d**1.5, 0.0, 0.0, 1e-4, m, 0.02) == 1e-4
    # ... and at 1 ms at most omega dt = 0.5
    assert _contact_dt(prm, d, d**1.5, 0.0, 0.0, 1e-3, m, 0.02) == pytest.approx(
        0.5 / omega(d), rel=1e-12)
    # in between, the step grows as the oscillation (rho = A / d) shrinks
    steps = [_contact_dt(prm, d, d**1.5, rho * omega(d) * d, 0.0, 1e-3, m, 0.02)
             for rho in (1.0, 0.5, 0.2, 0.05, 0.01, 0.005)]
    assert steps[0] == pytest.approx(0.05 / omega(d), rel=1e-12)
    assert steps[1] == pytest.approx(0.05 / omega(d), rel=1e-12)  # continuous at 0.5
    assert all(b > a for a, b in itertools.pairwise(steps[1:]))
    assert steps[2] == pytest.approx(0.05 * math.sqrt(0.5 / 0.2) / omega(d), rel=1e-9)
    assert steps[-1] == pytest.approx(0.5 / omega(d), rel=1e-9)
