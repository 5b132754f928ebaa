"""The compiled network loop against the Python components it transcribes.

The Python loop (``engine="python"``) is the reference, and what the ROS nodes step; the
compiled loop must give the same numbers: every exchange-rate signal and every 10 kHz sample,
for the rigs and effects it covers, and it must leave the components in the same end state.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.effects import registry
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

IDENT = CONFIG_DIR / "thesis_ident.yaml"
# every registered effect (built-in and from entry points); where a default would be too weak
# to show in the short identification run (IDENT_SHORT), a stronger value
STRONGER = {
    "internal_leakage": {"coefficient": 2e-12},
    "external_leakage": {"coefficient_a": 2e-12, "coefficient_b": 1e-12},
    "valve_overlap": {"overlap": 2.0},
    "pump_volumetric_efficiency": {"efficiency_at_rated": 0.85},
    "oil_temperature": {"temperature": 330.0},
    "hose_compliance": {"wall_modulus": 1e8},
    "line_friction": {"resistance_factor": 2.0},
    "entrained_air": {"air_fraction": 0.02},
    "chamber_air": {"air_fraction": 0.02},
    "end_cushion": {"damping": 1e5},
    "sensor_lag": {"time_constant": 0.01},
    "coulomb_friction": {"coulomb_force": 600.0, "static_force": 900.0},
}
#: every effect with a host in the thesis rig (the seed 004 variable pump's effects: on the
#: HIL testbed, below)
EFFECTS = sorted(n for n, c in registry.available().items() if c.target != "variable_pump")
#: the identification run's phases in 2.8 s instead of 6 (the Python loop's time): from
#: 0.25 m, the pump and the command at 0.1 s; the build-up, the extension, the end of
#: stroke at 1.5 s, the hold at the relief, the valve closed at 2.1 s, the retraction
#: from 2.5 s (``test_the_short_identification_run_has_every_phase``)
IDENT_SHORT = ["duration=2.8", "components.cylinder.initial_position=0.25",
               "components.pump.start_time=0.1", "components.command.times=[0.0, 0.1, 2.1, 2.5]"]


@pytest.fixture(scope="module")
def baseline():
    return run(load_config(IDENT, IDENT_SHORT), engine="compiled")


def test_the_short_identification_run_has_every_phase(baseline):
    t, x, v = baseline.t, baseline["cylinder.x"], baseline["cylinder.v"]
    p_relief = baseline.rig.components["pump"].p.relief_pressure
    assert x[0] == 0.25 and x.max() > 0.4 - 1e-3  # extended to the end of stroke
    at_end = t[np.argmax(x > 0.4 - 1e-3)]
    assert 1.0 < at_end < 2.0
    hold = (t > at_end + 0.2) & (t < 2.1)  # (as in the 6 s run: 0.13 s to the relief)
    assert np.all(baseline["pump.p"][hold] > 0.95 * p_relief)  # held at the relief
    assert baseline["pump.q_relief"][hold].min() > 0.0
    assert v[t > 2.6].max() < -1e-3  # retracting


def _same(a, b) -> None:
    assert a.info["engine"] == "python" and b.info["engine"] == "compiled"
    assert set(a.signals) == set(b.signals)
    assert set(a.samples) == set(b.samples)
    for key in a.signals:
        np.testing.assert_allclose(b.signals[key], a.signals[key], rtol=1e-12, atol=1e-12,
                                   err_msg=key)
    for key in a.samples:
        assert b.samples[key].shape == a.samples[key].shape, key
        np.testing.assert_allclose(b.samples[key], a.samples[key], rtol=1e-12, atol=1e-9,
                                   err_msg=key)


def test_the_registry_is_what_the_tests_cover():
    assert set(STRONGER) <= set(EFFECTS)
    assert len(EFFECTS) >= 19  # the built-ins


@pytest.mark.parametrize("effect", EFFECTS)
def test_compiled_loop_equals_the_python_components(effect, baseline):
    cfg = load_config(IDENT, IDENT_SHORT).with_effect(effect, True,
                                                      **STRONGER.get(effect, {}))
    auto = run(cfg)
    if effect not in registry.BUILTIN:  # a user's plug-in may still force the Python loop
        if auto.info["engine"] == "python":
            assert auto.info["python_because"]
            return
    assert auto.info["engine"] == "compiled", auto.info.get("python_because")
    _same(run(cfg, engine="python"), auto)
    # and it acts: some signal or sample differs from the run without it
    assert any(not np.array_equal(auto[k], baseline[k]) for k in baseline.signals) or any(
        not np.array_equal(auto[k], baseline[k]) for k in baseline.samples), effect


def test_thesis_rig_with_cavitation_and_relief_and_the_end_state():
    # retraction at full command after the relief hold: the meter-out side cavitates. From
    # 0.37 m (the last 30 mm of the extension, as from 0 in 11 s): the end of stroke at
    # 1.3 s, the relief from 1.7 s, 3.5 s of retraction from 2.3 s (the Python loop's time)
    cfg = load_config(CONFIG_DIR / "thesis_rig.yaml", [
        "duration=5.8", "components.command.profile=sequence",
        "components.command.times=[0.0, 0.5, 2.3]", "components.cylinder.initial_position=0.37",
        "components.command.values=[0.0, 10.0, -10.0]", "effects.coulomb_friction.enabled=false"])
    a, b = run(cfg, engine="python"), run(cfg, engine="compiled")
    _same(a, b)
    t = a.t
    assert a["pump.q_relief"][(t > 1.8) & (t < 2.3)].min() > 0.0  # held at the relief
    vapour = a.rig.components["cylinder"].vapour_pressure
    assert a["cylinder.p_a"][t > 2.3].min() == pytest.approx(vapour)  # cavitates
    for name, comp in a.rig.components.items():
        other = b.rig.components[name]
        assert other.outputs == pytest.approx(comp.outputs, rel=1e-12, abs=1e-12), name
        for pname, port in comp.ports.items():
            q = other.ports[pname]
            assert (q.c, q.e, q.f, q.void) == pytest.approx(
                (port.c, port.e, port.f, port.void), rel=1e-12, abs=1e-15), f"{name}.{pname}"
    cyl_a, cyl_b = a.rig.components["cylinder"], b.rig.components["cylinder"]
    assert cyl_b.energy_hydraulic_in == pytest.approx(cyl_a.energy_hydraulic_in, rel=1e-12)
    assert b.rig.components["pump"].energy_out == pytest.approx(
        a.rig.components["pump"].energy_out, rel=1e-12)


def test_a_rig_it_does_not_cover_runs_in_python_and_says_why():
    cfg = load_config(CONFIG_DIR / "thesis_rig.yaml", [
        "duration=0.2", "components.pump.variable_displacement=true"])
    res = run(cfg)
    assert res.info["engine"] == "python"
    assert "variable displacement" in res.info["python_because"]
    with pytest.raises(ConfigError, match="does not cover"):
        run(cfg, engine="compiled")


def test_the_impact_rig_runs_compiled_with_the_python_numbers_and_end_state():
    cfg = load_config(CONFIG_DIR / "thesis_impact.yaml", [  # the drop at 0.05 s, 0.4 s
        "duration=0.4", "components.impact.release_time=0.05",  # (the Python loop's time)
        "components.impact.drop_height=0.2"])
    a, b = run(cfg, engine="python"), run(cfg)
    _same(a, b)
    imp_a, imp_b = a.rig.components["impact"], b.rig.components["impact"]
    assert imp_b.contacts == imp_a.contacts >= 1
    np.testing.assert_allclose(imp_b.state_row, imp_a.state_row, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("profile", ["sequence", "step", "pwm", "ramp"])
def test_command_block_equals_its_steps(profile):
    from hydraulic_sim_pkg.physics.command import CommandParams, CommandSource

    kw = {"profile": profile, "start": 0.01234, "stop": 0.0377, "frequency": 70.0}
    if profile == "sequence":  # change points between exchange instants, and two at once
        kw = {"profile": "sequence", "times": (0.0, 0.00125, 0.0207, 0.0207, 0.03333),
              "values": (0.0, 10.0, -3.0, 4.0, 0.0)}
    h, n = 1e-3, 50
    a, b = CommandSource("a", CommandParams(**kw)), CommandSource("b", CommandParams(**kw))
    a.initialize(0.0)
    b.initialize(0.0)
    one = []
    for k in range(n):
        a.step(k * h, h)
        one.append(a.outputs["u"])
    block = b.steps(n, h)
    assert block.tolist() == one
    assert b.outputs == a.outputs


TELESCOPIC = CONFIG_DIR / "telescopic_rig.yaml"


def test_the_telescopic_rig_runs_compiled_with_the_python_numbers_and_end_state():
    cfg = load_config(TELESCOPIC, ["duration=12.5"])  # lift, hold, the start of the lowering
    a, b = run(cfg, engine="python"), run(cfg)
    _same(a, b)
    tele_a, tele_b = a.rig.components["tele"], b.rig.components["tele"]
    np.testing.assert_array_equal(tele_b.stages.x, tele_a.stages.x)
    np.testing.assert_allclose(tele_b.state_row, tele_a.state_row, rtol=1e-12, atol=1e-15)
    assert tele_b.outputs == pytest.approx(tele_a.outputs, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("effect", sorted(n for n, c in registry.available().items()
                                          if c.target == "cylinder"))
def test_every_cylinder_effect_on_the_telescopic_compiled_equals_python(effect):
    cfg = load_config(TELESCOPIC, [
        "duration=0.5", "components.pump.start_time=0.0",
        "components.command.times=[0.0, 0.0, 0.3, 0.35]",
        "components.tele.initial_extension=0.37"]).with_effect(effect, True,
                                                               **STRONGER.get(effect, {}))
    try:
        a = run(cfg, engine="python")
    except ConfigError as exc:  # refused (telescopic_coupling): by both engines alike
        assert effect in str(exc)
        with pytest.raises(ConfigError, match=effect):
            run(cfg)
        return
    _same(a, run(cfg))


MASTER_SLAVE = CONFIG_DIR / "master_slave.yaml"


def test_the_master_slave_rig_runs_compiled_with_the_python_numbers_and_end_state():
    cfg = load_config(MASTER_SLAVE)  # the master falls, the slave is lifted through the tube
    a, b = run(cfg, engine="python"), run(cfg)
    _same(a, b)
    for name in ("master", "slave", "tube"):
        comp_a, comp_b = a.rig.components[name], b.rig.components[name]
        assert comp_b.outputs == pytest.approx(comp_a.outputs, rel=1e-12, abs=1e-12), name
    for name in ("master", "slave"):
        np.testing.assert_allclose(b.rig.components[name]._state,
                                   a.rig.components[name]._state, rtol=1e-12, atol=1e-15)
    assert b.rig.components["tube"].energy_dissipated == pytest.approx(
        a.rig.components["tube"].energy_dissipated, rel=1e-12)
    assert b["slave.x"][-1] > 1e-3  # it moved


@pytest.mark.parametrize("effect", sorted(n for n, c in registry.available().items()
                                          if c.target == "cylinder"))
def test_every_cylinder_effect_on_the_ram_cylinder_compiled_equals_python(effect):
    cfg = load_config(MASTER_SLAVE, ["duration=0.15"]).with_effect(effect, True,
                                                                   **STRONGER.get(effect, {}))
    try:
        a = run(cfg, engine="python")
    except ConfigError as exc:  # refused (a plug-in, the telescopic coupling): by both alike
        assert effect in str(exc)
        with pytest.raises(ConfigError, match=effect):
            run(cfg)
        return
    b = run(cfg)
    assert b.info["engine"] == "compiled", b.info.get("python_because")
    _same(a, b)


HIL = CONFIG_DIR / "hil_testbed.yaml"


def _same_end_state(a, b) -> None:
    for name, comp in a.rig.components.items():
        other = b.rig.components[name]
        assert other.outputs == pytest.approx(comp.outputs, rel=1e-12, abs=1e-12), name
        assert other.inputs == pytest.approx(comp.inputs, rel=1e-12, abs=1e-12), name
        if hasattr(comp, "state_row"):
            np.testing.assert_allclose(other.state_row, comp.state_row, rtol=1e-12,
                                       atol=1e-15, err_msg=name)


def test_the_hil_testbed_runs_compiled_with_the_python_numbers_and_end_state():
    # seed 004: variable pumps with dead time, sampled sensors, the supply PID and the flow
    # controller, the emulated cylinder with LuGre, 13 scalar signals between them
    cfg = load_config(HIL)
    a, b = run(cfg, engine="python"), run(cfg)
    assert b.info["engine"] == "compiled", b.info.get("python_because")
    _same(a, b)
    _same_end_state(a, b)
    np.testing.assert_array_equal(b.rig.components["supply_pump"].ring,
                                  a.rig.components["supply_pump"].ring)
    assert b["supply_pump.p"][-1] > 100e5 and np.ptp(b["emulated.x"]) > 1e-3  # it ran
    assert np.ptp(b["emulated.friction"]) > 100.0  # LuGre acts


@pytest.mark.parametrize("effect", sorted(n for n, c in registry.available().items()
                                          if c.target in ("variable_pump", "cylinder")))
def test_every_effect_on_the_hil_testbed_compiled_equals_python(effect):
    # the pump's G_P effects (a dead time of a fraction of a step: interpolated) and every
    # cylinder effect on the emulated cylinder (built-in friction laws only, else refused)
    kw = dict(STRONGER.get(effect, {}))
    if effect == "pump_dead_time":
        kw["dead_time"] = 0.0735
    if registry.available()[effect].target == "cylinder":
        kw["component"] = "emulated"
    try:
        cfg = load_config(HIL, ["duration=1.5"]).with_effect(effect, True, **kw)
        a = run(cfg, engine="python")
    except ConfigError as exc:  # refused: by both engines alike
        assert effect in str(exc) or "emulated" in str(exc)
        return
    b = run(cfg)
    assert b.info["engine"] == "compiled", b.info.get("python_because")
    _same(a, b)
    _same_end_state(a, b)
