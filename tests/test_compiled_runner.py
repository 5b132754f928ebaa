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
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

IDENT = CONFIG_DIR / "thesis_ident.yaml"
EFFECTS = [
    (None, {}),
    ("internal_leakage", {"coefficient": 2e-12}),
    ("external_leakage", {"coefficient_a": 2e-12}),
    ("valve_dead_time", {"dead_time": 0.05}),
    ("valve_overlap", {"overlap": 2.0}),
    ("valve_time_constant", {"time_constant": 0.03}),
    ("pump_volumetric_efficiency", {"efficiency_at_rated": 0.85}),
    ("telescopic_coupling", {}),
    ("oil_temperature", {"temperature": 330.0}),
    ("hose_compliance", {"wall_modulus": 1e8}),
    ("line_friction", {"resistance_factor": 2.0}),
    ("entrained_air", {"air_fraction": 0.02}),
    ("lugre_friction", {}),
    ("stribeck_friction", {}),
    ("end_cushion", {"damping": 1e5}),
    ("sensor_lag", {"time_constant": 0.01}),
]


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


@pytest.mark.parametrize(("effect", "params"), EFFECTS, ids=[e or "baseline" for e, _ in EFFECTS])
def test_compiled_loop_equals_the_python_components(effect, params):
    cfg = load_config(IDENT, ["duration=6.0"])
    if effect:
        cfg = cfg.with_effect(effect, True, **params)
    _same(run(cfg, engine="python"), run(cfg, engine="compiled"))


def test_thesis_rig_with_cavitation_and_relief_and_the_end_state():
    # retraction at full command after the relief hold: the meter-out side cavitates
    cfg = load_config(CONFIG_DIR / "thesis_rig.yaml", [
        "duration=16.0", "components.command.profile=sequence",
        "components.command.times=[0.0, 0.5, 12.5]",
        "components.command.values=[0.0, 10.0, -10.0]", "effects.coulomb_friction.enabled=false"])
    a, b = run(cfg, engine="python"), run(cfg, engine="compiled")
    _same(a, b)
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
    cfg = load_config(CONFIG_DIR / "thesis_impact.yaml", ["duration=0.2"])
    res = run(cfg)
    assert res.info["engine"] == "python"
    assert "impact" in res.info["python_because"]
    with pytest.raises(ConfigError, match="does not cover"):
        run(cfg, engine="compiled")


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
