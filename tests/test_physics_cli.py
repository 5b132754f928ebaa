"""``hydrig simulate`` and ``hydrig effects`` as a user runs them (subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.cli import main

RIG = CONFIG_DIR / "thesis_rig.yaml"


def _hydrig_inproc(capsys, *args: str) -> tuple[int, str, str]:
    """The same entry point in-process (no interpreter start-up): rc, stdout, stderr."""
    rc = main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


def _hydrig(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hydraulic_sim_pkg.cli", *args],
                          capture_output=True, text=True, timeout=120, cwd=REPO)


@pytest.fixture(scope="module")
def simulate_json():
    proc = _hydrig("simulate", str(RIG.relative_to(REPO)), "--json", "--duration", "3")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_simulate_json_has_the_metrics(simulate_json):
    m = simulate_json
    assert m["rig"] == "thesis_rig"
    assert m["duration_s"] == pytest.approx(3.0)
    assert "extension_time_s" in m
    assert m["extension_time_s"] is None  # 3 s is not enough for the 11 s stroke
    ext = m["pressure_extremes_bar"]
    assert {"cylinder.A", "cylinder.B", "pump.P", "valve.A"} <= set(ext)
    for port in ext.values():
        assert port["min"] <= port["max"]
        assert port["min"] >= -1.01325
    # Q/A = 36.2 mm/s; the start-up may overshoot it a little
    assert 0.036 < m["velocity_extremes_m_s"]["max"] < 0.045
    assert m["enabled_effects"] == ["coulomb_friction"]


def test_simulate_with_set_applies_the_override(capsys):
    rc, out, err = _hydrig_inproc(capsys, "simulate", str(RIG), "--json", "--duration", "1",
                                  "--set", "valve_dead_time.enabled=true")
    assert rc == 0, err
    assert "valve_dead_time" in json.loads(out)["enabled_effects"]


def test_set_of_an_unknown_key_fails_with_exit_1_naming_it():
    proc = _hydrig("simulate", str(RIG), "--json", "--duration", "1",
                   "--set", "warp_core.enabled=true")
    assert proc.returncode == 1
    assert "warp_core" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_set_of_an_unknown_component_parameter_fails_naming_it(capsys):
    rc, _, err = _hydrig_inproc(capsys, "simulate", str(RIG), "--duration", "1",
                                "--set", "pump.sped=100")
    assert rc == 1
    assert "sped" in err and "components.pump" in err


def test_set_of_an_out_of_range_value_fails(capsys):
    rc, _, err = _hydrig_inproc(capsys, "simulate", str(RIG), "--duration", "1",
                                "--set", "cylinder.area_a=-1")
    assert rc == 1
    assert "components.cylinder.area_a" in err and "out of range" in err
    # the override is blamed, not the file (which holds a valid area)
    assert "--set cylinder.area_a=-1 (over" in err, err


def test_effects_json_lists_the_library(capsys):
    rc, out, err = _hydrig_inproc(capsys, "effects", "--json")
    assert rc == 0, err
    rows = json.loads(out)
    names = {r["name"] for r in rows}
    assert {"coulomb_friction", "telescopic_coupling", "sensor_lag"} <= names
    for r in rows:
        assert r["explanation"] and r["signature"] and r["params"]
        for p in r["params"]:
            assert p["unit"] and p["range"]


def test_landing_gear_config_runs_from_the_command_line(capsys):
    rc, out, err = _hydrig_inproc(capsys, "simulate", str(CONFIG_DIR / "landing_gear.yaml"),
                                  "--json", "--duration", "2")
    assert rc == 0, err
    m = json.loads(out)
    assert m["rig"] == "landing_gear"
    assert m["enabled_effects"] == ["coulomb_friction"]
    # 0.6 L/min over the 40 mm bore is 7.96 mm/s, from 0.5 s (pump ramp 0.05 s)
    assert m["final_position_m"] == pytest.approx(1e-5 / 1.2566e-3 * (2.0 - 0.525), rel=0.03)
