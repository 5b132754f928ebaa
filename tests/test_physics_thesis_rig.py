"""The seed 000 reference rig (thesis_rig.yaml): timing, pressures, conservation, limits.

Numbers checked against (SEED_FACTS 000): the thesis model extends the 0.4 m stroke in 11 s
at dead load with a few bar at port A; the measured rig takes 13 s and shows a sharp rise at
about 9.3 s when the telescopic cylinder's largest stage starts to move (the coupling).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.metrics import summarize
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM

RIG = CONFIG_DIR / "thesis_rig.yaml"
BAR = 1e5


@pytest.fixture(scope="module")
def plain():
    res = run(load_config(RIG))
    return res, summarize(res)


@pytest.fixture(scope="module")
def coupled():
    res = run(load_config(RIG, ["telescopic_coupling.enabled=true"]))
    return res, summarize(res)


@pytest.fixture(scope="module")
def frictionless_mid():
    """8 s without friction: the piston is mid-stroke, nothing cavitates, no relief flow."""
    res = run(load_config(RIG, ["coulomb_friction.enabled=false"]), duration=8.0)
    return res


@pytest.fixture(scope="module")
def loaded_mid():
    """8 s against a 10 kN load (20 bar at port A): the compression term is 0.35 % of the
    inflow, so a 0.1 % check sees it. Viscous friction damps the breakaway lurch, which
    without any damping drops chamber B to the vapour pressure for a moment; so does the
    water hammer in the 1.5 m B hose at its true transit time (1.46 ms; it cavitated at
    h = 1e-4 and only the delay rounded to 1 ms at h = 1 ms hid it), so the hoses have their
    wall friction (line_friction), which keeps B above 0.45 bar."""
    res = run(load_config(RIG, ["coulomb_friction.enabled=false",
                                "viscous_friction.enabled=true",
                                "line_friction.enabled=true",
                                "cylinder.load_force=-10000"]), duration=8.0)
    return res


def _flow(res) -> float:
    p = res.rig.components["pump"].p
    return p.displacement * p.speed / (2 * math.pi) * p.volumetric_efficiency


def test_full_extension_in_11_s(plain):
    _, m = plain
    assert m["extension_time_s"] == pytest.approx(11.0, abs=0.5)
    assert m["final_position_m"] == pytest.approx(0.4, abs=1e-6)


def test_port_a_pressure_a_few_bar_while_extending(plain):
    res, _ = plain
    x, pa = res.signals["cylinder.x"], res.signals["cylinder.p_a"]
    mid = (x > 0.15) & (x < 0.25)
    gauge = (pa[mid] - P_ATM) / BAR
    # dead load: 400 N Coulomb over 5.03e-3 m^2 is 0.8 bar, plus the rod side's back pressure
    assert mid.sum() > 1000
    assert 0.3 < np.median(gauge) < 8.0
    assert gauge.max() < 8.0


def _steps_while_moving(res, rise_pa: float, window: float) -> np.ndarray:
    """Times at which port A rises by more than ``rise_pa`` within ``window`` seconds while
    the piston keeps moving (v > 1 mm/s over the whole window) and after the start-up."""
    t, pa, v = res.t, res.signals["cylinder.p_a"], res.signals["cylinder.v"]
    n = round(window / res.rig.exchange_step)
    rise = pa[n:] - pa[:-n]
    v_min = np.lib.stride_tricks.sliding_window_view(v, n + 1).min(axis=1)
    ok = (rise > rise_pa) & (v_min > 1e-3) & (t[:-n] > 1.5)
    return t[:-n][ok]


def test_coupling_slows_extension_and_shows_the_stage_step(plain, coupled):
    res, m = coupled
    assert m["extension_time_s"] >= plain[1]["extension_time_s"] + 1.0
    steps = _steps_while_moving(res, 20 * BAR, 0.5)
    print(f"coupled: extension {m['extension_time_s']:.3f} s (plain "
          f"{plain[1]['extension_time_s']:.3f} s); first 20 bar rise within 0.5 s at "
          f"{steps[0] if steps.size else None} s")
    assert steps.size
    t, pa = res.t, res.signals["cylinder.p_a"]
    i0 = int(np.searchsorted(t, steps[0]))
    t_step = float(t[i0 + int(np.argmax(pa[i0:] > pa[i0] + 20 * BAR))])
    print(f"  pressure {pa[i0] / BAR - 1.013:.1f} bar g at {t[i0]:.3f} s, +20 bar at "
          f"{t_step:.3f} s")
    assert t_step == pytest.approx(9.3, abs=0.7)
    # the thesis rig without the coupling has no such step while it moves
    assert _steps_while_moving(plain[0], 20 * BAR, 0.5).size == 0


def test_steady_speed_is_pump_flow_over_area(frictionless_mid, plain):
    q = _flow(frictionless_mid)
    area = frictionless_mid.rig.components["cylinder"].p.area_a
    for res in (frictionless_mid, plain[0]):
        x, v = res.signals["cylinder.x"], res.signals["cylinder.v"]
        mid = (x > 0.1) & (x < 0.25)
        assert np.median(v[mid]) == pytest.approx(q / area, rel=5e-3)
    assert plain[1]["steady_speed_m_s"] == pytest.approx(q / area, rel=5e-3)


def test_relief_holds_its_setting_at_dead_head(plain):
    res, _ = plain
    pump = res.rig.components["pump"].p
    expected = pump.relief_pressure + _flow(res) / pump.relief_gradient
    t, p = res.t, res.signals["pump.p"]
    hold = t > 13.0  # piston on the end stop since 11.5 s
    assert res.signals["cylinder.x"][hold].min() == pytest.approx(0.4)
    assert np.all(np.abs(p[hold] - expected) < 5e-3 * (expected - P_ATM))
    # all of the pump flow goes over the relief, none to the cylinder
    assert res.signals["pump.q_relief"][-1] == pytest.approx(_flow(res), rel=5e-3)


def test_end_stops_hold(plain):
    res, _ = plain
    x, v = res.signals["cylinder.x"], res.signals["cylinder.v"]
    stroke = res.rig.components["cylinder"].p.stroke
    assert x.min() >= 0.0
    assert x.max() <= stroke
    at_end = x >= stroke - 1e-12
    assert at_end.sum() > 1000
    assert np.all(v[at_end] <= 0.0)
    assert np.all(v[at_end][1:] == 0.0)
    at_start = x <= 0.0
    assert np.all(v[at_start] >= 0.0)


def _compression_term(x, p, v0, area, be):
    """sum(V/Be * dp) with V taken at the end of each interval (as the kernel does)."""
    vol = v0 + area * x
    return float(np.sum(vol[1:] / be * np.diff(p)))


def test_mass_conservation_chamber_a(loaded_mid):
    res = loaded_mid
    cyl = res.rig.components["cylinder"]
    prm, be = cyl.p, res.rig.fluid.bulk_modulus
    x, pa = res.signals["cylinder.x"], res.signals["cylinder.p_a"]
    assert cyl.cavity_volume == 0.0
    assert pa.min() > res.rig.fluid.vapour_pressure
    inflow = res.signals["cylinder.volume_in_a"][-1]
    stored = prm.area_a * (x[-1] - x[0]) + _compression_term(x, pa, prm.dead_volume_a,
                                                             prm.area_a, be)
    assert inflow > 0.5 * prm.area_a * prm.stroke
    assert stored == pytest.approx(inflow, rel=1e-3)
    # the compression term is not negligible at this tolerance
    assert abs(stored - prm.area_a * (x[-1] - x[0])) > 1e-3 * inflow


def test_mass_conservation_chamber_b(loaded_mid):
    res = loaded_mid
    cyl = res.rig.components["cylinder"]
    prm, be = cyl.p, res.rig.fluid.bulk_modulus
    x, pb = res.signals["cylinder.x"], res.signals["cylinder.p_b"]
    assert pb.min() > res.rig.fluid.vapour_pressure
    outflow = -res.signals["cylinder.volume_in_b"][-1]
    vol = prm.dead_volume_b + prm.area_b * (prm.stroke - x)
    compression = float(np.sum(vol[1:] / be * np.diff(pb)))
    # oil leaving B = what the annulus swept minus what decompression released
    expected = prm.area_b * (x[-1] - x[0]) - compression
    assert outflow > 0.5 * prm.area_b * prm.stroke
    assert outflow == pytest.approx(expected, rel=1e-3)
