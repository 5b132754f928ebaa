"""``hydrig simulate --json`` says which engine ran, why not the compiled one, and how long
the simulation and the whole process took; every config in config/ gives valid JSON."""

from __future__ import annotations

import json

import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.cli import main
from hydraulic_sim_pkg.sim.config import load_config

CONFIGS = sorted(c for c in CONFIG_DIR.glob("*.yaml") if not c.stem.endswith("_map"))
# networks with a component that has no compiled kernel yet: the Python loop, and why (none:
# the seed 004 testbed's variable pumps, sensors, controllers and emulated cylinder have theirs)
PYTHON_NETWORKS: dict[str, str] = {}


def _simulate(capsys, *args: str) -> dict:
    rc = main(["simulate", *args, "--json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out)  # strict JSON: no complex numbers, no tracebacks


def test_the_thesis_rig_runs_compiled_and_reports_its_own_speed(capsys):
    m = _simulate(capsys, str(CONFIG_DIR / "thesis_rig.yaml"), "--duration", "2")
    assert m["engine"] == "compiled"
    assert "python_because" not in m
    # the simulation's own time: the whole process (imports, config, rig) takes longer
    assert 0.0 < m["wall_time_s"] < m["process_time_s"]
    assert m["real_time_factor"] == pytest.approx(2.0 / m["wall_time_s"], rel=0.02)


def test_forcing_python_says_why(capsys, monkeypatch):
    monkeypatch.setenv("HYDRIG_ENGINE", "python")
    m = _simulate(capsys, str(CONFIG_DIR / "thesis_rig.yaml"), "--duration", "0.2")
    assert m["engine"] == "python"
    assert m["python_because"] == "python asked for"


@pytest.mark.parametrize("config", CONFIGS, ids=[c.stem for c in CONFIGS])
def test_every_config_reports_its_engine(capsys, config):
    m = _simulate(capsys, str(config), "--duration", "0.2")
    if config.stem in PYTHON_NETWORKS:  # a component the compiled loop does not cover
        assert m["engine"] == "python"
        assert PYTHON_NETWORKS[config.stem] in m["python_because"]
    elif load_config(config).model == "network":  # impact, telescopic, seed 000, 003, 004
        assert m["engine"] == "compiled", m.get("python_because")
    else:  # the servo lever: a linear ODE, solved with scipy
        assert m["engine"] == "python"
        assert isinstance(m["python_because"], str) and m["python_because"]
    assert m["process_time_s"] > 0.0
    # the seed rigs' own figures (issue 12): the flow loop's -3 dB bandwidth, eq. 21
    if config.stem == "hil_testbed":
        assert 2.5 < m["bandwidth_hz"] < 4.5 and m["hil"]["phase_at_bandwidth_deg"] < -150
    if config.stem == "master_slave":
        assert 0.0 < m["efficiency"] < 1.0 and set(m["efficiency_components"]) == {
            "master", "conduit", "slave"}


def test_servo_lever_poles_are_json(capsys):
    m = _simulate(capsys, str(CONFIG_DIR / "servo_lever.yaml"))
    poles = m["characteristics"]["poles"]
    assert all(set(p) == {"re", "im"} for p in poles)
    assert any(p["im"] != 0.0 for p in poles)  # the complex pair


def test_a_reader_that_stops_early_ends_no_traceback():
    """``hydrig simulate --json | head -c 20``: the pipe closes under the writer."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from hydraulic_sim_pkg.cli import main; "
         "sys.exit(main())", "simulate", str(CONFIG_DIR / "thesis_rig.yaml"),
         "--duration", "0.2", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before a byte is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=600) == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err
