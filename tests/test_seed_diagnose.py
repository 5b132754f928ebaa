"""The seed 003 and 004 rigs in the diagnosis: a hidden effect found, nothing claimed without.

The data: tests/seed_rig_data.py (the model with the effect hidden, through the rigs'
sensors; for seed 003 also an independent rigid-column generator, held against the model
here and diagnosed in the bench). The diagnosis runs with small search
settings, the seed 004 case with the supply side's candidates only;
bringup_scripts/bench_seed_diagnose.py runs both with every candidate of the rig.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hydraulic_sim_pkg.analysis.compare import compare
from hydraulic_sim_pkg.analysis.diagnose import candidates, diagnose
from hydraulic_sim_pkg.cli import main
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac
from hydraulic_sim_pkg.physics.effects.pump_dead_time import PumpDeadTime, PumpDeadTimeParams
from hydraulic_sim_pkg.physics.variable_pump import VariablePump, VariablePumpParams
from hydraulic_sim_pkg.sim.config import RigConfig, load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import run
from seed_rig_data import (
    CONFIGS,
    HIL_COMPARE,
    HIL_OPTIONS,
    HIL_SETS,
    MS_COMPARE,
    MS_OPTIONS,
    P_ATM,
    hil_config,
    hil_measurement,
    master_slave_config,
    master_slave_independent,
    master_slave_measurement,
)


# -- seed 003: the master-slave transmission, a dry seal on the master ------------------------
@pytest.fixture(scope="module")
def master_slave() -> RigConfig:
    return master_slave_config()


def test_the_seed_rigs_have_their_effects_as_candidates(master_slave) -> None:
    ms = {c.effect for c in candidates(master_slave)}
    # the ram cylinders take the friction laws, leakage, air; not the telescopic coupling
    assert {"coulomb_friction", "seal_pressure_friction", "external_leakage",
            "entrained_air", "lugre_friction"} <= ms
    assert "telescopic_coupling" not in ms and "pump_dead_time" not in ms
    coulomb = next(c for c in candidates(master_slave) if c.effect == "coulomb_friction")
    assert coulomb.knobs[0].default == pytest.approx(0.2)  # the config's scale, not 400 N
    hil = {c.effect for c in candidates(load_config(CONFIGS / "hil_testbed.yaml"))}
    assert {"pump_dead_time", "pump_displacement_dynamics", "valve_time_constant",
            "coulomb_friction"} <= hil
    # the emulated cylinder has no chambers: no leakage, no air; lugre is enabled already
    assert not hil & {"external_leakage", "internal_leakage", "entrained_air",
                      "lugre_friction", "telescopic_coupling", "pump_volumetric_efficiency"}


def test_an_effect_on_a_component_it_does_not_act_on_is_refused() -> None:
    cfg = load_config(CONFIGS / "hil_testbed.yaml").with_effect(
        "external_leakage", True, component="emulated")
    with pytest.raises(ConfigError, match=r"external_leakage.*emulated"):
        build_rig(cfg)


def test_a_held_master_does_not_move_until_released(master_slave) -> None:
    res = run(master_slave, 0.2)
    held = res.t <= 0.15
    assert np.all(res["master.x"][held] == pytest.approx(0.70 * 0.0254))
    assert res["master.x"][-1] < 0.70 * 0.0254 - 1e-3  # falling 50 ms after the release


def test_master_slave_hidden_seal_friction_is_found(master_slave) -> None:
    hidden = 0.6  # N, Coulomb seal friction on the master (the config's scale: 0.2 N)
    truth = run(master_slave.with_effect("coulomb_friction", True, coulomb_force=hidden,
                                         static_force=hidden))
    out = diagnose(master_slave_measurement(truth), master_slave, MS_OPTIONS,
                   MS_COMPARE).as_dict()
    lead = out["ranking"][0]
    assert lead["effect"] == "coulomb_friction", [r["effect"] for r in out["ranking"][:4]]
    assert lead["params_applied"]["coulomb_force"] == pytest.approx(hidden, rel=0.02)
    assert out["verdict"] == "explained"
    assert [s["effect"] for s in out["selected"]] == ["coulomb_friction"]
    assert lead["error_after_applied"] < 1.5  # noise floors
    assert out["error_before"] > 10.0


def test_an_independent_rigid_column_generator_agrees_with_the_model(master_slave) -> None:
    """The rig from code that shares nothing with the model (one degree of freedom,
    incompressible water, Churchill's friction factor): the model with the same seal is
    within a few noise floors of it on the encoders, the model without it far off; the
    chamber pressure keeps the release transient of the model's compressible lines."""
    def errors(cfg, seal: float) -> dict[str, float]:
        ev = compare(master_slave_independent(seal), cfg, MS_COMPARE).evaluation
        m = ev.mask()
        return {n: float(np.sqrt(np.nanmean(ev.residual[n][m] ** 2)) / ev.target.noise[n])
                for n in ev.target.names}

    seal = 0.6
    with_seal = master_slave.with_effect("coulomb_friction", True, coulomb_force=seal,
                                         static_force=seal)
    matched, missing = errors(with_seal, seal), errors(master_slave, seal)
    for name in ("master/position", "slave/position"):
        assert matched[name] < 6.0 and missing[name] > 5.0 * matched[name], (matched, missing)
    assert matched["master/port_a"] < 25.0 < missing["master/port_a"]
    assert errors(master_slave, 0.0)["master/position"] < 6.0  # and with no seal in either


def test_master_slave_without_a_hidden_effect_claims_nothing(master_slave) -> None:
    out = diagnose(master_slave_measurement(run(master_slave), seed=4), master_slave,
                   MS_OPTIONS, MS_COMPARE).as_dict()
    assert out["verdict"] == "adequate" and not out["selected"]


# -- seed 004: the HIL testbed, a longer pump dead time ---------------------------------------
@pytest.fixture(scope="module")
def hil_testbed() -> RigConfig:
    return hil_config()


@pytest.mark.parametrize("effect, params, own", [
    ("pump_dead_time", {"dead_time": 0.1}, {"dead_time": 0.07}),
    ("pump_displacement_dynamics", {"natural_frequency": 12.0, "damping_ratio": 0.5},
     {"natural_frequency": 24.85, "damping_ratio": 0.815})])
def test_the_variable_pump_effects_replace_its_own_parameters(hil_testbed, effect, params,
                                                              own) -> None:
    base = run(hil_testbed, 1.0)
    same = run(hil_testbed.with_effect(effect, True, **own), 1.0)
    other = run(hil_testbed.with_effect(effect, True, **params), 1.0)
    np.testing.assert_array_equal(same["supply_pump.p"], base["supply_pump.p"])
    assert np.max(np.abs(other["supply_pump.p"] - base["supply_pump.p"])) > 1e5
    pump = other.rig.components["supply_pump"]
    assert all(getattr(pump, k) == v for k, v in params.items())
    assert all(getattr(other.rig.components["pump_b"], k) == v for k, v in own.items())


def test_a_fractional_dead_time_interpolates_between_whole_steps() -> None:
    """T_d = 70.25 steps: the command delayed by the linear interpolation of 70 and 71 steps,
    so (G_P being linear) the displacement is the same blend of the two whole-step ones: a
    fit of T_d sees a smooth response, not steps of one exchange interval."""
    def response(td: float) -> np.ndarray:
        pump = VariablePump("pump", VariablePumpParams(dead_time=td, max_displacement=1.0))
        pump.attach_effect(PumpDeadTime(PumpDeadTimeParams(dead_time=td)))
        pump.initialize(0.0)
        out = np.empty(300)
        for k in range(out.size):
            pump.inputs["displacement_command"] = 0.2 * min(k / 50.0, 1.0)  # a ramp, a hold
            pump.step(k * 1e-3, 1e-3)
            out[k] = pump.displacement
        return out

    whole, next_, frac = response(0.070), response(0.071), response(0.07025)
    np.testing.assert_allclose(frac, 0.75 * whole + 0.25 * next_, rtol=0, atol=1e-15)
    assert np.max(np.abs(frac - whole)) > 1e-4


def test_hil_hidden_pump_dead_time_is_found(hil_testbed) -> None:
    hidden = 0.1  # s; the config's (and the library's) 0.07 s
    truth = run(hil_testbed.with_effect("pump_dead_time", True, dead_time=hidden))
    out = diagnose(hil_measurement(truth), hil_testbed, HIL_OPTIONS, HIL_COMPARE).as_dict()
    lead = out["ranking"][0]
    assert lead["effect"] == "pump_dead_time", [r["effect"] for r in out["ranking"][:4]]
    assert lead["params_applied"]["dead_time"] == pytest.approx(hidden, abs=1e-3)
    assert out["verdict"] == "explained"
    assert [s["effect"] for s in out["selected"]] == ["pump_dead_time"]
    assert lead["error_after_applied"] < 1.5 < 10.0 < out["error_before"]


def test_hil_without_a_hidden_effect_claims_nothing(hil_testbed) -> None:
    out = diagnose(hil_measurement(run(hil_testbed), seed=2), hil_testbed, HIL_OPTIONS,
                   HIL_COMPARE).as_dict()
    assert out["verdict"] == "adequate" and not out["selected"]


def test_hydrig_compare_reads_a_logger_export_of_the_testbed(hil_testbed, tmp_path, capsys
                                                             ) -> None:
    """The command line on a real file: the testbed's signals come from its config
    (``measured_signals``), the logger file from the writer; the model that lacks the
    longer dead time is far off, the one with it within the noise."""
    truth = run(hil_testbed.with_effect("pump_dead_time", True, dead_time=0.1))
    meas = hil_measurement(truth)
    ps, u = meas.signals["supply/pressure"], meas.signals["valve/command"]
    export, cmap = tmp_path / "testbed.txt", tmp_path / "testbed_map.yaml"
    write_hydac(export, ps.t, [ChannelSpec("PS", "bar", ps.values - P_ATM, decimals=4),
                               ChannelSpec("U", "V", u.values, decimals=3)])
    cmap.write_text("channels:\n  PS: supply/pressure\n  U: valve/command\n")
    base = ["compare", "--measured", str(export), "--map", str(cmap), "--config",
            str(CONFIGS / "hil_testbed.yaml"), "--out", str(tmp_path), "--json"]
    base += [a for s in HIL_SETS for a in ("--set", s)]
    errors = []
    for extra in ([], ["--set", "pump_dead_time.enabled=true",
                       "--set", "pump_dead_time.dead_time=0.1"]):
        assert main(base + extra) == 0
        out = json.loads(capsys.readouterr().out)
        assert set(out["signals"]) == {"supply/pressure"}
        errors.append(out["error"])
    assert errors[1] < 2.0 < 20.0 < errors[0], errors
