"""Components on their own: orifice, 4/3 valve, telescopic cylinder, variable pump."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics.orifice import orifice_flow
from hydraulic_sim_pkg.physics.pump import FixedPump, PumpParams
from hydraulic_sim_pkg.physics.telescopic import StagePack
from hydraulic_sim_pkg.physics.valve import DirectionalValve43, ValveParams
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM, G
from hypothesis import given, settings
from hypothesis import strategies as st

# -- orifice ----------------------------------------------------------------------------


def _law(k: float, dp: float, dp_t: float) -> float:
    """Q(dp) of seed 000 eq. 2 with the laminar piece below dp_t."""
    if abs(dp) < dp_t:
        return k * dp / math.sqrt(dp_t)
    return k * math.copysign(math.sqrt(abs(dp)), dp)


@settings(max_examples=400, deadline=None)
@given(k=st.floats(1e-10, 1e-5), dc=st.floats(-5e7, 5e7), zs=st.floats(0.0, 1e12),
       dp_t=st.floats(10.0, 1e5))
def test_orifice_closed_form_satisfies_its_equation(k, dc, zs, dp_t):
    q = orifice_flow(k, dc, zs, dp_t)
    dp = dc - zs * q  # the pressure drop the two line ends then see
    expected = _law(k, dp, dp_t)
    scale = max(abs(q), k * math.sqrt(dp_t), 1e-300)
    assert abs(q - expected) <= 1e-9 * scale
    # flow runs from the higher wave to the lower one, never beyond equalising them
    assert q * dc >= 0.0
    assert abs(zs * q) <= abs(dc) * (1 + 1e-12) + 1e-300


def test_orifice_known_values():
    # zero line impedance: the plain orifice law
    assert orifice_flow(7e-7, 1e6, 0.0, 2e3) == pytest.approx(7e-7 * 1e3)
    assert orifice_flow(7e-7, -1e6, 0.0, 2e3) == pytest.approx(-7e-7 * 1e3)
    assert orifice_flow(0.0, 1e6, 1e10, 2e3) == 0.0


def test_orifice_with_a_vanishing_opening_gives_no_flow():
    q = orifice_flow(1e-170, 1e5, 7.7e10, 2e3)
    assert math.isfinite(q) and abs(q) < 1e-150


def test_valve_back_to_centre_under_pressure_runs_on():
    res = run(load_config(CONFIG_DIR / "thesis_rig.yaml", ["command.stop=3.0"]), duration=3.5)
    x = res.signals["cylinder.x"]
    assert x[-1] == pytest.approx(x[-300], abs=1e-6)  # stopped and held by the closed valve


# -- 4/3 valve ----------------------------------------------------------------------------


def _valve_steady(command: float, c: dict[str, float], zc: float = 1e10, steps: int = 50):
    v = DirectionalValve43("valve", ValveParams())
    for name, port in v.ports.items():
        port.zc, port.c, port.connected = zc, c[name], True
    v.initialize(0.0)
    v.inputs["command"] = command
    for k in range(steps):
        v.step(k * 1e-3, 1e-3)
    return v


WAVES = {"P": 100e5 + P_ATM, "T": P_ATM, "A": 30e5 + P_ATM, "B": 20e5 + P_ATM}


def test_valve_negative_command_routes_p_to_b_and_a_to_t():
    v = _valve_steady(-10.0, WAVES)
    o = v.outputs
    assert o["q_pa"] == 0.0 and o["q_bt"] == 0.0
    assert o["q_pb"] > 0.0 and o["q_at"] > 0.0
    assert v.P.f == pytest.approx(o["q_pb"]) and v.B.f == pytest.approx(-o["q_pb"])
    assert v.A.f == pytest.approx(o["q_at"]) and v.T.f == pytest.approx(-o["q_at"])
    # each path obeys its orifice law against the ends' pressures (e = c - zc f)
    k = v.p.flow_coefficient * 10.0
    assert o["q_pb"] == pytest.approx(k * math.sqrt(v.P.e - v.B.e), rel=1e-9)
    assert o["q_at"] == pytest.approx(k * math.sqrt(v.A.e - v.T.e), rel=1e-9)


def test_valve_positive_command_routes_p_to_a_and_b_to_t():
    v = _valve_steady(10.0, WAVES)
    o = v.outputs
    assert o["q_pb"] == 0.0 and o["q_at"] == 0.0
    assert o["q_pa"] > 0.0 and o["q_bt"] > 0.0
    assert v.A.f == pytest.approx(-o["q_pa"]) and v.B.f == pytest.approx(o["q_bt"])


def test_valve_centre_closes_every_port():
    v = _valve_steady(0.0, WAVES)
    for port in v.ports.values():
        assert port.f == 0.0
        assert port.e == pytest.approx(port.c)  # a closed end reflects


def test_valve_spool_first_order():
    v = DirectionalValve43("valve", ValveParams(time_constant=0.01))
    for port in v.ports.values():
        port.zc, port.c, port.connected = 1e10, P_ATM, True
    v.initialize(0.0)
    v.inputs["command"] = 5.0
    for k in range(10):
        v.step(k * 1e-3, 1e-3)
    assert v.spool == pytest.approx(5.0 * (1 - math.exp(-0.01 / 0.01)), rel=1e-12)


# -- telescopic cylinder ------------------------------------------------------------------

TELE_AREAS = (2.0e-3, 9.5e-3, 5.0e-3)  # deliberately not in order
TELE_MASS = 500.0


def _telescopic_net(tmp_path):
    net = {
        "name": "telescopic_net",
        "exchange_step": 1.0e-3,
        "duration": 2.4,
        "initial_pressure": "0 bar gauge",
        "components": {
            "command": {"type": "command", "profile": "step", "amplitude": 10.0, "start": 0.1},
            "pump": {"type": "fixed_pump", "displacement": 6.9444e-6, "speed": "1440 rpm",
                     "relief_pressure": "200 bar gauge", "start_time": 0.1},
            "valve": {"type": "valve_4_3", "flow_coefficient": 2.0e-7},
            "tank": {"type": "tank", "pressure": "0 bar gauge"},
            "tele": {"type": "telescopic_cylinder", "stage_areas": list(TELE_AREAS),
                     "stage_strokes": [0.02, 0.02, 0.02], "dead_volume": 1.0e-4,
                     "mass": TELE_MASS, "angle": 90.0},
        },
        "lines": [
            {"from": "pump.P", "to": "valve.P", "length": 0.5, "bore": "12 mm"},
            {"from": "valve.T", "to": "tank.T", "length": 0.5, "bore": "12 mm"},
            {"from": "valve.A", "to": "tele.A", "length": 0.5, "bore": "12 mm"},
        ],
        "effects": {"viscous_friction": {"enabled": True, "coefficient": 1.0e5}},
        "signals": [{"from": "command.u", "to": "valve.command"}],
    }
    path = tmp_path / "tele.yaml"
    path.write_text(yaml.safe_dump(net, sort_keys=False))
    return run(load_config(path))


def test_stage_pack_order():
    pack = StagePack(TELE_AREAS, (0.05, 0.05, 0.05))
    assert pack.areas == [9.5e-3, 5.0e-3, 2.0e-3]
    pack.extend_by(0.07)
    assert pack.x == pytest.approx([0.05, 0.02, 0.0])
    pack.extend_by(-0.03)  # pushed in: the smallest moving stage gives way first
    assert pack.x == pytest.approx([0.04, 0.0, 0.0])
    assert pack.extend_by(1.0) == pytest.approx(0.11)  # to the end of the whole stroke


def test_telescopic_extends_largest_stage_first_with_pressure_steps(tmp_path):
    res = _telescopic_net(tmp_path)
    t = res.t
    area = res.signals["tele.active_area"]
    x = res.signals["tele.x"]
    pa = res.signals["tele.p_a"]
    v = res.signals["tele.v"]
    assert x[-1] == pytest.approx(0.06, abs=1e-6)
    # order of the active stage while extending: largest, middle, smallest
    moving = v > 1e-3
    seq = [a for i, a in enumerate(area[moving]) if i == 0 or a != area[moving][i - 1]]
    assert seq == [9.5e-3, 5.0e-3, 2.0e-3]
    # each stage runs at the pump flow over its area, and its pressure carries the load and
    # the viscous force: p_k = (m g + c Q/A_k) / A_k
    pump = res.rig.components["pump"].p
    q = pump.displacement * pump.speed / (2 * math.pi)
    c_visc = 1.0e5
    changes, levels = [], []
    for a_k in (9.5e-3, 5.0e-3, 2.0e-3):
        idx = np.flatnonzero(moving & (area == a_k))
        core = idx[len(idx) // 4: 3 * len(idx) // 4]
        assert np.median(v[core]) == pytest.approx(q / a_k, rel=0.02)
        p_k = (TELE_MASS * G + c_visc * q / a_k) / a_k
        assert np.median(pa[core] - P_ATM) == pytest.approx(p_k, rel=0.02)
        changes.append(idx[0])
        levels.append(np.median(pa[core] - P_ATM))
    # the pressure steps up at each stage change, within 50 ms
    for i_change, before, after in zip(changes[1:], levels[:-1], levels[1:], strict=True):
        window = pa[i_change - 5:i_change + 50] - P_ATM
        print(f"stage change at {t[i_change]:.3f} s: {before / 1e5:.2f} -> {after / 1e5:.2f} "
              f"bar g")
        assert after > before * 1.5
        assert window.max() > before + 0.8 * (after - before)


# -- variable-displacement pump (seed 004) -------------------------------------------------


def test_pump_variable_displacement_second_order_with_dead_time():
    prm = PumpParams(variable_displacement=True, displacement_command=1.0)
    assert prm.natural_frequency == pytest.approx(24.85)
    assert 2 * prm.damping_ratio == pytest.approx(1.63)
    assert prm.dead_time == pytest.approx(0.07)
    pump = FixedPump("pump", prm)
    pump.port.zc, pump.port.c, pump.port.connected = 1e10, P_ATM, True
    pump.initialize(0.0)
    h = 1e-3
    n = 1000
    frac = np.empty(n)
    for k in range(n):
        pump.step(k * h, h)
        frac[k] = pump.outputs["fraction"]
    t = (np.arange(n) + 1) * h
    wn, z, td = prm.natural_frequency, prm.damping_ratio, prm.dead_time
    tau = np.clip(t - td, 0.0, None)
    wd = wn * math.sqrt(1 - z * z)
    y = 1 - np.exp(-z * wn * tau) / math.sqrt(1 - z * z) * np.sin(wd * tau + math.acos(z))
    # dead time: nothing moves before Td
    assert np.all(frac[t <= td - h] == 0.0)
    assert frac[t >= td + 0.01].min() > 0.0
    assert np.max(np.abs(frac - y)) < 0.02
    # overshoot of zeta = 0.815: exp(-pi z / sqrt(1 - z^2)) = 1.2 %
    assert frac.max() - 1.0 == pytest.approx(math.exp(-math.pi * z / math.sqrt(1 - z * z)),
                                             abs=0.005)
    # the delivered flow follows the displacement
    q_full = prm.displacement * prm.speed / (2 * math.pi)
    assert pump.outputs["q"] == pytest.approx(q_full * frac[-1], rel=1e-6)
