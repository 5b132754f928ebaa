"""Seed 003 master-slave transmission: energy balance, efficiency trends, the seed's numbers."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.ram_cylinder import RamCylinderParams, gap_conductance
from hydraulic_sim_pkg.physics.tube import pressure_drop
from hydraulic_sim_pkg.sim import transmission as T
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.metrics import summarize
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import run


def _run(config_dir: Path, *sets: str, duration: float = 0.3):
    cfg = load_config(config_dir / "master_slave.yaml", list(sets))
    return run(cfg, duration)


CONFIGS = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config"


@pytest.fixture(scope="module")
def base():
    return _run(CONFIGS, duration=0.5)


def test_energy_balance_closes_within_one_percent(base) -> None:
    bal = T.energy_balance(base)
    # input potential = output potential + kinetic + dissipated (+ the water's compression)
    assert bal["input"] == pytest.approx(1.45 * 9.80665 * 0.70 * 0.0254, rel=2e-3)
    assert abs(bal["relative_residual"]) < 0.01
    assert bal["kinetic"] < 1e-3 * bal["input"]  # at rest at the end
    for key in ("friction", "stops", "tube", "potential_gain"):
        assert bal[key] > 0.0
    # the conduit, not the cylinders, takes most of it (turbulent 1/8 in tube)
    eff = T.efficiencies(base)
    comp = eff["efficiency_components"]
    assert comp["master"] > 0.99 and comp["slave"] > 0.99 and comp["conduit"] < 0.6
    assert comp["master"] * comp["conduit"] * comp["slave"] == pytest.approx(
        eff["efficiency_work"], rel=1e-9)


def test_energy_balance_converges_with_the_exchange_step(config_dir: Path) -> None:
    # 21:1 is the fastest case (water column ~1.2 m/s in the tube): the TLM coupling's
    # error at the end-stop impacts halves with the step
    sets = ("master.load_mass=1.0", "slave.load_mass=0.0")
    coarse = T.energy_balance(_run(config_dir, *sets, duration=0.4))["relative_residual"]
    fine = T.energy_balance(_run(config_dir, *sets, "exchange_step=5e-5", duration=0.4))
    assert abs(fine["relative_residual"]) < 0.01
    assert abs(fine["relative_residual"]) < 0.5 * abs(coarse)


def test_simulate_json_reports_efficiency(base) -> None:
    out = summarize(base)
    assert out["input"] == "master" and out["output"] == "slave"
    assert 0.0 < out["efficiency_work"] <= out["efficiency"] < 1.0
    assert out["efficiency_final"] == pytest.approx(0.55 / 1.45, rel=1e-3)  # full strokes
    assert set(out["efficiency_components"]) == {"master", "conduit", "slave"}
    assert out["mass_ratio"] == pytest.approx(1.45 / 0.55)


def test_efficiency_rises_as_the_loads_match(config_dir: Path) -> None:
    # seed 003, 4.3.a: 0.168 at 20:1, 0.371 at 2.5:1 (rolling diaphragm); with the 50 g
    # carriages Table 6's [1000, 0] g is 21:1 and [1400, 500] g 2.6:1
    etas = []
    for m1, m2 in ((1.0, 0.0), (1.0, 0.2), (1.4, 0.5)):
        res = _run(config_dir, f"master.load_mass={m1}", f"slave.load_mass={m2}")
        etas.append(T.efficiencies(res)["efficiency_work"])
    assert etas[0] < etas[1] < etas[2]
    assert etas[0] < 0.2 and etas[2] > 0.3


def test_efficiency_rises_with_precharge_through_the_air_it_compresses(config_dir: Path
                                                                      ) -> None:
    air = ("master.air_fraction=0.01", "slave.air_fraction=0.01")
    etas = [T.efficiencies(_run(config_dir, f"initial_pressure={pc} psi gauge", *air))
            ["efficiency"] for pc in (0, 20, 40)]
    assert etas[0] < etas[1] < etas[2]


def test_gap_seal_laws_against_hand_values() -> None:
    # Durfee-Xia eq. 17: pi D delta^3 / (12 mu l)
    p = RamCylinderParams(bore=0.016, clearance=10e-6, land_length=0.01)
    assert gap_conductance(p, 1e-3) == pytest.approx(math.pi * 0.016 * 1e-15 / 12e-5)
    # Hagen-Poiseuille below Re ~ 1187: dp = 128 mu L q / (pi d^4)
    q = 1e-8
    dp, _ = pressure_drop(q, 0.254, 3.175e-3, 998.0, 1e-6, 0.0)
    assert dp == pytest.approx(128 * 998e-6 * 0.254 * q / (math.pi * 3.175e-3 ** 4))
    # Blasius above: f = 0.3164 Re^-0.25
    q = 3e-5
    u = q / (math.pi * 3.175e-3 ** 2 / 4)
    re = u * 3.175e-3 / 1e-6
    dp, _ = pressure_drop(q, 0.254, 3.175e-3, 998.0, 1e-6, 0.0)
    assert dp == pytest.approx(0.3164 * re ** -0.25 * 0.254 / 3.175e-3 * 499.0 * u * u)


def test_bad_geometry_is_refused(config_dir: Path) -> None:
    cfg = load_config(config_dir / "master_slave.yaml", ["master.back_area=1.0"])
    with pytest.raises(ConfigError, match="back_area"):
        build_rig(cfg)
