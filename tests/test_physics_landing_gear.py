"""Seed 001 landing-gear actuator (landing_gear.yaml): stroke times against A*X/Q and Table 4.

Design (eq. 2a/2b): T_ext = A_p X / Q = 12.57 s, T_ret = (A_p - A_r) X / Q = 8.38 s at
0.6 L/min. Measured (Table 4): 13.9 s and 9.5 s at 50-51 bar, blamed on packing drag.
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

LG = CONFIG_DIR / "landing_gear.yaml"
MEASURED = {"ext": 13.9, "ret": 9.5}
# shortened: retract as soon as the (friction-free) extension is done
SHORT = ["command.times=[0.5, 13.5]"]
DURATION = 24.0


def _design(cfg_path=LG):
    rig = load_config(cfg_path).raw["components"]
    cyl, pump = rig["cylinder"], rig["pump"]
    q = pump["displacement"] * 2200.0 / 60.0
    return cyl["area_a"] * cyl["stroke"] / q, cyl["area_b"] * cyl["stroke"] / q, q


def _times(res) -> tuple[float, float]:
    """Stroke times from the valve switching to the piston crossing 99.9 % of the travel
    (the metric's 1 mm end tolerance is 1 % of this short stroke, so it is not used)."""
    t, x = res.t, res.signals["cylinder.x"]
    u = res.signals["command.u"]
    stroke = res.rig.components["cylinder"].p.stroke
    t_ext0 = t[np.flatnonzero(u > 0)[0] - 1]
    t_ret0 = t[np.flatnonzero(u < 0)[0] - 1]
    t_out = t[np.flatnonzero((x >= 0.999 * stroke) & (t > t_ext0))[0]]
    back = np.flatnonzero((x <= 0.001 * stroke) & (t > t_ret0))
    t_in = t[back[0]] if back.size else math.inf
    return float(t_out - t_ext0), float(t_in - t_ret0)


@pytest.fixture(scope="module")
def no_friction():
    return run(load_config(LG, SHORT), duration=DURATION)


@pytest.fixture(scope="module")
def with_friction():
    return run(load_config(LG, [*SHORT, "seal_pressure_friction.enabled=true"]),
               duration=DURATION)


def test_design_areas_and_flow():
    t_ext, t_ret, q = _design()
    assert q == pytest.approx(0.6e-3 / 60, rel=1e-4)
    assert t_ext == pytest.approx(12.57, abs=0.01)
    assert t_ret == pytest.approx(8.38, abs=0.01)
    raw = load_config(LG).raw["components"]["cylinder"]
    assert raw["area_a"] == pytest.approx(math.pi / 4 * 0.040 ** 2, rel=1e-4)
    assert raw["area_b"] == pytest.approx(math.pi / 4 * (0.040 ** 2 - 0.023094 ** 2), rel=1e-4)


def test_times_equal_a_x_over_q_without_friction(no_friction):
    t_ext, t_ret = _times(no_friction)
    d_ext, d_ret, _ = _design()
    print(f"\nlanding gear, drag only: extension {t_ext:.3f} s (A X/Q {d_ext:.3f}), "
          f"retraction {t_ret:.3f} s ({d_ret:.3f})")
    assert t_ext == pytest.approx(d_ext, rel=0.02)
    assert t_ret == pytest.approx(d_ret, rel=0.02)
    # the whole pump flow reaches the cylinder: no relief flow while moving
    _t, x = no_friction.t, no_friction.signals["cylinder.x"]
    moving = (x > 0.01) & (x < 0.09)
    assert no_friction.signals["pump.q_relief"][moving].max() == 0.0


def test_metric_times_agree(no_friction):
    m = summarize(no_friction)
    d_ext, d_ret, _ = _design()
    assert m["extension_time_s"] == pytest.approx(d_ext, rel=0.02)
    assert m["retraction_time_s"] == pytest.approx(d_ret, rel=0.02)


def test_friction_setting_brings_the_retraction_to_the_measurement(no_friction, with_friction):
    _, r0 = _times(no_friction)
    e1, r1 = _times(with_friction)
    print(f"\nlanding gear, with packing friction: extension {e1:.3f} s, retraction {r1:.3f} s "
          f"(measured {MEASURED['ext']} / {MEASURED['ret']} s)")
    assert r1 > r0
    assert abs(r1 - MEASURED["ret"]) < abs(r0 - MEASURED["ret"])
    assert r1 == pytest.approx(MEASURED["ret"], abs=0.3)
    # mechanism: the retraction runs on the relief valve (cracking 50 bar gauge)
    res = with_friction
    _t, x, p = res.t, res.signals["cylinder.x"], res.signals["pump.p"]
    retracting = (res.signals["command.u"] < 0) & (x > 0.01) & (x < 0.09)
    relief = res.rig.components["pump"].p.relief_pressure
    assert np.median(p[retracting]) > relief
    q_rel = np.median(res.signals["pump.q_relief"][retracting])
    _, _, q = _design()
    assert 0.05 * q < q_rel < 0.2 * q


def test_friction_setting_leaves_the_extension_below_the_relief(with_friction):
    """A symmetric friction needs 1.5x the pressure on the annulus: the extension stays at
    2/3 of the retraction pressure, below the relief, and keeps its ideal time."""
    res = with_friction
    x, p = res.signals["cylinder.x"], res.signals["pump.p"]
    extending = (res.signals["command.u"] > 0) & (x > 0.01) & (x < 0.09)
    retracting = (res.signals["command.u"] < 0) & (x > 0.01) & (x < 0.09)
    p_ext = np.median(p[extending]) - P_ATM
    p_ret = np.median(p[retracting]) - P_ATM
    cyl = res.rig.components["cylinder"].p
    assert p_ext / p_ret == pytest.approx(cyl.area_b / cyl.area_a, rel=0.05)
    assert p_ext + P_ATM < res.rig.components["pump"].p.relief_pressure


@pytest.mark.xfail(strict=True, reason="model limitation, not a code bug: with a symmetric "
                   "seal friction and one relief valve the retraction (2/3 of the area) reaches "
                   "the relief first; the setting that gives 9.46 s retraction leaves the "
                   "extension at 12.48 s (34 bar), unchanged from 12.48 s without friction")
def test_friction_setting_slows_both_strokes_toward_table_4(no_friction, with_friction):
    e0, r0 = _times(no_friction)
    e1, r1 = _times(with_friction)
    assert e1 > e0 + 0.1 and r1 > r0 + 0.1
    assert abs(e1 - MEASURED["ext"]) < abs(e0 - MEASURED["ext"]) - 0.1
    assert abs(r1 - MEASURED["ret"]) < abs(r0 - MEASURED["ret"]) - 0.1
