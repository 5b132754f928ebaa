"""Seed 004 HIL testbed: pump dynamics against the analytic response, the ZN supply-pressure
loop on the rig, sensing, flow-loop bandwidth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hydraulic_sim_pkg.physics.pressure_controller import (
    PressureController,
    PressureControllerParams,
)
from hydraulic_sim_pkg.physics.sampled_sensor import SampledSensor, SampledSensorParams
from hydraulic_sim_pkg.physics.variable_pump import VariablePump, VariablePumpParams
from hydraulic_sim_pkg.sim import hil
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.metrics import summarize
from hydraulic_sim_pkg.sim.runner import run

CONFIGS = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config"


def analytic_step(t: np.ndarray, wn: float, zeta: float, td: float) -> np.ndarray:
    """Unit step response of exp(-Td s) / ((s/wn)^2 + 2 zeta s/wn + 1), zeta < 1."""
    tau = np.clip(t - td, 0.0, None)
    wd = wn * math.sqrt(1.0 - zeta ** 2)
    y = 1.0 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau)
                                          + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * tau))
    return np.where(t >= td, y, 0.0)


@pytest.mark.parametrize("td", [0.06, 0.07, 0.08])
def test_pump_displacement_step_matches_second_order_plus_dead_time(td: float) -> None:
    p = VariablePumpParams(dead_time=td, max_displacement=1.0)
    pump = VariablePump("pump", p)
    pump.initialize(0.0)
    h = 1e-3
    n = 1000
    d = np.empty(n)
    for k in range(n):
        pump.inputs["displacement_command"] = 0.2  # from t = 0
        pump.step(k * h, h)
        d[k] = pump.displacement
    t_end = (np.arange(n) + 1) * h
    ref = 0.2 * analytic_step(t_end, 24.85, 1.63 / 2, td)
    assert np.max(np.abs(d - ref)) < 0.01 * 0.2  # within 1 % of the step
    assert np.max(np.abs(d - ref)) < 1e-9  # exact zero-order hold
    # seed 004, eq. 1: 2 zeta = 1.63, overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 1.2 %
    assert d.max() / 0.2 - 1.0 == pytest.approx(math.exp(-math.pi * 0.815 / math.sqrt(
        1 - 0.815 ** 2)), abs=1e-3)


def test_ziegler_nichols_gains_from_the_seed() -> None:
    c = PressureController("c", PressureControllerParams())
    kp, ki, kd = c.gains(2.0e-12)
    assert kp == pytest.approx(1.2e-12)  # 0.6 Kc
    assert ki == pytest.approx(1.2 * 1.2e-12 / 0.385)
    assert kd == pytest.approx(1.2e-12 * 0.385 / 8)


def test_sampled_sensor_holds_100_hz_samples_through_a_40_hz_prefilter() -> None:
    s = SampledSensor("s", SampledSensorParams(sample_rate=100.0, prefilter_hz=40.0))
    s.initialize(0.0)
    out = []
    for k in range(50):
        s.inputs["value"] = 1.0
        s.step(k * 1e-3, 1e-3)
        out.append(s.outputs["value"])
    a = math.exp(-2 * math.pi * 40 / 100)
    assert len(set(out[:10])) == 1 and out[0] == pytest.approx(1 - a)
    assert out[10] == pytest.approx(1 - a * a) and out[49] == pytest.approx(1 - a ** 5)


@pytest.fixture(scope="module")
def testbed():
    res = run(load_config(CONFIGS / "hil_testbed.yaml"))
    return res, summarize(res)


def test_zn_supply_pressure_loop_is_stable_and_reported(testbed) -> None:
    res, out = testbed
    step = out["hil"]["supply_controller"]["step"]
    assert out["hil"]["supply_controller"]["stable"]
    assert 0.05 < step["rise_time_s"] < 2.0
    assert step["settling_time_s"] < 4.0
    assert abs(step["final_error_pct"]) < 0.5
    p = res["supply_pump.p"]
    assert abs(p[-1] - 15.101325e6) < 0.02 * 15e6  # at the set point at the end
    for dist in out["hil"]["supply_controller"]["disturbances"]:
        assert dist["recovery_time_s"] is not None and dist["recovery_time_s"] < 4.0
    closing, opening = out["hil"]["supply_controller"]["disturbances"]
    assert closing["peak_deviation_MPa"] > 0.0 > opening["peak_deviation_MPa"]
    assert res.info["engine"] == "compiled", res.info.get("python_because")


def test_a_decimated_record_windows_up_to_the_runs_end(testbed) -> None:
    # record_every = 3 does not divide the 14,000 steps: the record ends at 13.998 s; the
    # last disturbance's window still ends at the run's end, and the figures are those of
    # the whole record (its every third row)
    res, out = testbed
    dec = run(load_config(CONFIGS / "hil_testbed.yaml"), record_every=3)
    assert dec.t[-1] < dec.duration == res.duration == pytest.approx(14.0)
    whole = out["hil"]["supply_controller"]["disturbances"]
    part = hil.summarize(dec)["supply_controller"]["disturbances"]
    assert whole[-1]["until_s"] == part[-1]["until_s"] == 14.0  # not 13.998
    assert part[0]["until_s"] == pytest.approx(whole[0]["until_s"], abs=3e-3)  # ~10 s
    for a, b in zip(whole, part, strict=True):
        assert b["peak_deviation_MPa"] == pytest.approx(a["peak_deviation_MPa"], rel=0.05)
        assert b["recovery_time_s"] == pytest.approx(a["recovery_time_s"], abs=3e-3)


def test_flow_loop_bandwidth_near_the_seeds_3_hz(testbed) -> None:
    _, out = testbed
    bw = out["bandwidth_hz"]
    # the pump's G_P alone falls to -3 dB at 3.4 Hz; the seed: usable to about 3 Hz
    assert 2.5 < bw < 4.5
    assert out["hil"]["phase_at_bandwidth_deg"] < -150.0  # the 70 ms dead time
    assert out["hil"]["flow_loops"]["flow_b"]["seed_G_Q_bandwidth_hz"] == pytest.approx(
        8.58, abs=0.05)


def test_seed_g_q_is_unity_at_dc() -> None:
    assert abs(hil.seed_flow_response(np.array([1e-6]))[0]) == pytest.approx(1.0, abs=1e-6)


def test_emulated_cylinder_with_lugre_holds_below_breakaway_and_flows_above() -> None:
    from hydraulic_sim_pkg.physics.effects.friction_lugre import LuGreFriction, LuGreParams
    from hydraulic_sim_pkg.physics.emulated_cylinder import (
        EmulatedCylinder,
        EmulatedCylinderParams,
    )

    def drive(force: float, steps: int) -> EmulatedCylinder:
        p = EmulatedCylinderParams(mass=200.0, initial_position=0.5)
        cyl = EmulatedCylinder("emulated", p)
        cyl.attach_effect(LuGreFriction(LuGreParams(coulomb_force=1500.0, static_force=2500.0,
                                                    viscous_coefficient=5000.0)))
        cyl.initialize(0.0)
        for k in range(steps):
            cyl.inputs["p_a"] = p.ambient_pressure + force / p.area_a
            cyl.inputs["p_b"] = p.ambient_pressure
            cyl.step(k * 1e-3, 1e-3)
        return cyl

    held = drive(1000.0, 2000)  # below the Coulomb level: presliding (z ~ F/sigma0) and creep
    assert abs(held.x - 0.5) < 5e-3 and abs(held.v) < 1e-2
    moving = drive(6500.0, 400)  # steady sliding, F = F_c + sigma2 v: v = 1 m/s
    assert moving.v == pytest.approx((6500.0 - 1500.0) / 5000.0, rel=0.02)
    assert moving.outputs["q_a"] == pytest.approx(moving.p.area_a * moving.v)
    assert moving.outputs["q_b"] == pytest.approx(moving.p.area_b * moving.v)
