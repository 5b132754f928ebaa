"""The seed 003 and 004 rigs in the diagnosis: a hidden effect found, nothing claimed without.

Both datasets are made by the model itself (``sim.runner.run`` with the effect enabled),
then put through what the rigs measure: seed 003's drawstring encoders (0.002 in counts,
half a count of jitter) and a chamber pressure transducer (200 Pa of noise), seed 004's
supply pressure transducer (0.2 bar of noise) and the logged valve command. They are no
test of the model's form (the thesis rig has an independent generator, tests/truthgen;
these rigs do not yet): they test that the seed rigs' components join the effect library,
the candidate selection and the search, and that the search finds a hidden value away
from the library's (or the config's) default.

The diagnosis runs with small search settings (scan, refine, polish) so that both cases
take well under a minute; bringup_scripts/bench_seed_diagnose.py runs them with every
candidate of the rig and prints the figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydraulic_sim_pkg.analysis.compare import CompareOptions
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, candidates, diagnose
from hydraulic_sim_pkg.analysis.measurement import MeasuredRun, Series
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.effects.pump_dead_time import PumpDeadTime, PumpDeadTimeParams
from hydraulic_sim_pkg.physics.variable_pump import VariablePump, VariablePumpParams
from hydraulic_sim_pkg.sim.config import RigConfig, load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import Result, run

CONFIGS = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config"

# -- seed 003: the master-slave transmission, a dry seal on the master ------------------------
#: the master mass is let go at 0.15 s (the runs of seed 003 start at rest); the record ends
#: before the master reaches its bottom stop (the actuation the seed's efficiency is taken
#: over; the stop's impact is a line transient that the phases of compare do not yet mark
#: on a ram cylinder)
MS_SETS = ["duration=0.45", "master.release_time=0.15"]
MS_END = 0.315  # s
MS_SIGNALS = {"master/port_a": "master.p", "master/position": "master.x",
              "slave/position": "slave.x"}
ENCODER_COUNT = 0.002 * 0.0254  # m, seed 003: 2048 CPR on a 1.39 in pulley


def master_slave_measurement(res: Result, seed: int = 3) -> MeasuredRun:
    rng = np.random.default_rng(seed)
    t = res.t[1:]
    keep = t < MS_END

    def encoder(x: np.ndarray) -> np.ndarray:
        return np.round(x / ENCODER_COUNT + rng.normal(0.0, 0.5, x.size)) * ENCODER_COUNT

    return MeasuredRun("synthetic: master_slave.yaml through encoders and a transducer", {
        "master/port_a": Series(t[keep], res["master.p"][1:][keep]
                                + rng.normal(0.0, 200.0, keep.sum()), "Pa"),
        "master/position": Series(t[keep], encoder(res["master.x"][1:][keep]), "m"),
        "slave/position": Series(t[keep], encoder(res["slave.x"][1:][keep]), "m")})


MS_COMPARE = CompareOptions(model_signals=MS_SIGNALS, check_step=False, skip_start=0.0)
MS_OPTIONS = DiagnoseOptions(scan=7, local_scan=3, refine=3, steps=2, polish=3,
                             polish_rounds=1, max_nfev=6, simplex=0, lhs=4, block=0.02,
                             event_window=0.03, second=2, max_effects=2, bootstrap=500)


@pytest.fixture(scope="module")
def master_slave() -> RigConfig:
    return load_config(CONFIGS / "master_slave.yaml", MS_SETS)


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


def test_master_slave_without_a_hidden_effect_claims_nothing(master_slave) -> None:
    out = diagnose(master_slave_measurement(run(master_slave), seed=4), master_slave,
                   MS_OPTIONS, MS_COMPARE).as_dict()
    assert out["verdict"] == "adequate" and not out["selected"]


# -- seed 004: the HIL testbed, a longer pump dead time ---------------------------------------
#: the valve opens at 0.2 s and the supply set point steps to 15 MPa at 0.5 s; 1.2 s of it
HIL_SETS = ["valve_command.times=[0.2]", "valve_command.values=[4.0]", "duration=1.2"]
HIL_COMPARE = CompareOptions(model_signals={"supply/pressure": "supply_pump.p",
                                            "valve/command": "valve_command.u"},
                             check_step=False)
#: CI: the candidates on the supply side (the pump's dynamics and the valve's timing); the
#: full list of the rig (the emulated cylinder's friction laws, the valve's overlap, the
#: hoses, the fluid) is bringup_scripts/bench_seed_diagnose.py's
HIL_OPTIONS = DiagnoseOptions(scan=5, local_scan=3, refine=2, steps=2, polish=3,
                              polish_rounds=1, max_nfev=6, simplex=0, lhs=3, block=0.25,
                              event_window=0.1, second=2, max_effects=2, bootstrap=500,
                              candidates=("pump_dead_time", "pump_displacement_dynamics",
                                          "valve_time_constant", "valve_dead_time"))


def hil_measurement(res: Result, seed: int = 1) -> MeasuredRun:
    rng = np.random.default_rng(seed)
    t = res.t[1:]
    return MeasuredRun("synthetic: hil_testbed.yaml, supply pressure and valve command", {
        "supply/pressure": Series(t, res["supply_pump.p"][1:] + rng.normal(0, 2e4, t.size),
                                  "Pa"),
        "valve/command": Series(t, res["valve_command.u"][:-1], "V")})


@pytest.fixture(scope="module")
def hil_testbed() -> RigConfig:
    return load_config(CONFIGS / "hil_testbed.yaml", HIL_SETS)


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
