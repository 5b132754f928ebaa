"""The lockstep plan and the params file, read off the rig (ROS-free parts of nodes/)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hydraulic_sim_pkg.errors import GraphError
from hydraulic_sim_pkg.nodes.params import coupled_groups, plan_processes
from hydraulic_sim_pkg.nodes.params import main as params_main
from hydraulic_sim_pkg.nodes.plan import (
    is_pure_sink,
    make_plan,
    progress_topic,
    read_remotely,
    waited_on_remotely,
)
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.rig import build_rig

pytestmark = pytest.mark.ros  # imports the node package (rclpy-free parts only)

CONFIG = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"


@pytest.fixture(scope="module")
def rig():
    return build_rig(load_config(CONFIG))


def test_plan_offsets_follow_the_runner_rules(rig) -> None:
    valve = make_plan(rig, ["valve", "tank"], window=100)
    # the pump line is 1.95 steps long: 1 whole step in the ring and 0.95 interpolated with
    # the wave before it (physics.line), so the valve needs the pump's step j = k, as for the
    # 1.46-step cylinder lines; the command scalar j = k
    assert valve.ports_offsets == {"pump": 0, "cylinder": 0, "command": 0}
    assert len(valve.internal_lines) == 1 and len(valve.remote_ports) == 3
    cyl = make_plan(rig, ["cylinder"], window=100)
    assert cyl.ports_offsets == {"valve": 0, "sensor": -100}  # the sensor: window only
    assert cyl.sample_outputs == [("cylinder", "p_a")]
    sensor = make_plan(rig, ["sensor"], window=100)
    assert sensor.sample_sources == [("cylinder", "p_a")]
    assert is_pure_sink(rig, "sensor") and progress_topic(rig, "sensor") == "sensor/step"
    command = make_plan(rig, ["command"], window=100)
    assert command.ports_offsets == {"valve": -100}
    assert command.scalar_outputs == [("command", "u", "valve", "command")]


def test_a_hosted_cylinder_is_waited_on_by_its_transducer(rig) -> None:
    group = {"command", "pump", "valve", "tank", "cylinder"}
    # nobody outside reads the cylinder's ports, but the transducer node follows its step
    assert not read_remotely(rig, "cylinder", group)
    assert waited_on_remotely(rig, "cylinder", group)
    assert not waited_on_remotely(rig, "tank", group)  # the tank: nothing outside at all
    assert not waited_on_remotely(rig, "cylinder", group | {"sensor"})
    assert waited_on_remotely(rig, "valve", {"command", "pump", "valve", "tank"})


def test_absent_sensor_and_needed_absent(rig) -> None:
    cyl = make_plan(rig, ["cylinder"], window=100, absent=frozenset({"sensor"}))
    assert "sensor" not in cyl.ports_offsets  # not waited for, but its input is published
    assert cyl.sample_outputs == [("cylinder", "p_a")]  # (the monitor models the sensor)
    with pytest.raises(GraphError, match="valve"):
        make_plan(rig, ["cylinder"], window=100, absent=frozenset({"valve"}))


def test_processes_and_params_file(rig, tmp_path: Path) -> None:
    procs = plan_processes(rig)
    assert [(p.name, p.executable, p.components) for p in procs] == [
        ("command", "command_node", ["command"]), ("pump", "pump_node", ["pump"]),
        ("valve", "valve_node", ["valve", "tank"]),
        ("cylinder", "actuator_node", ["cylinder"]),
        ("sensor", "pressure_sensor_node", ["sensor"])]
    out = tmp_path / "params.yaml"
    assert params_main([str(CONFIG), "-o", str(out), "--namespace", "rig2", "--realtime"]) == 0
    doc = yaml.safe_load(out.read_text())
    assert set(doc) == {"/rig2/command", "/rig2/pump", "/rig2/valve", "/rig2/cylinder",
                        "/rig2/sensor"}
    p = doc["/rig2/valve"]["ros__parameters"]
    assert p["components"] == "valve,tank" and p["realtime"] is True
    assert Path(p["config"]) == CONFIG.resolve()


def test_coupled_layout_joins_the_components_of_one_step_lines(rig, tmp_path: Path) -> None:
    """At 1 ms the thesis rig's hoses are 1.46-1.95 steps long: pump, valve and cylinder
    would exchange every step, so ``--layout coupled`` hosts them (and the tank) in one
    process; the command (a scalar, sent ahead) and the transducer (a sink) stay apart. At
    0.1 ms every hose is 14 steps or more: one process each, as separate."""
    assert coupled_groups(rig) == [["pump", "valve", "cylinder"]]
    procs = plan_processes(rig, groups=coupled_groups(rig))
    assert sorted((p.name, p.executable, tuple(p.components)) for p in procs) == [
        ("command", "command_node", ("command",)),
        ("pump", "lockstep_node", ("pump", "valve", "cylinder", "tank")),
        ("sensor", "pressure_sensor_node", ("sensor",))]
    assert coupled_groups(rig, absent=["valve"]) == []  # the lines to it: not there
    fine = build_rig(load_config(CONFIG, ["exchange_step=1e-4"]))
    assert coupled_groups(fine) == []
    out = tmp_path / "params.yaml"
    assert params_main([str(CONFIG), "-o", str(out), "--layout", "coupled"]) == 0
    doc = yaml.safe_load(out.read_text())
    assert doc["/pump"]["ros__parameters"]["components"] == "pump,valve,cylinder,tank"
    assert doc["/pump"]["ros__parameters"]["wait_for_nodes"] == "pump,command,sensor"


def test_coupled_layout_joins_the_components_of_scalar_signals() -> None:
    """The seed 004 testbed's components trade 12 scalar signals (one step late: every
    consumer waits for its source every step): with the valve and pump B (one-step hoses)
    they make one process; the valve command (sent ahead) stays apart. 9 processes, with
    lines alone (0.41-0.46x real time as fast as possible, against 37-49x)."""
    hil = build_rig(load_config(CONFIG.parent / "hil_testbed.yaml"))
    rest = [n for n, c in hil.components.items() if c.kind not in ("command", "tank")]
    assert coupled_groups(hil) == [rest]
    procs = plan_processes(hil, groups=coupled_groups(hil))
    assert sorted((p.name, p.executable, len(p.components)) for p in procs) == [
        ("valve", "lockstep_node", len(hil.components) - 1),
        ("valve_command", "command_node", 1)]
    # the same rig at 0.1 ms: the lines no longer couple (the valve, fed only by the
    # command, runs apart), the signals still do
    fine = build_rig(load_config(CONFIG.parent / "hil_testbed.yaml", ["exchange_step=1e-4"]))
    assert coupled_groups(fine) == [[n for n in rest if n != "valve"]]


def test_lookahead_is_the_whole_delay_of_the_lines() -> None:
    from hydraulic_sim_pkg.nodes.plan import lookahead

    fine = build_rig(load_config(CONFIG, ["exchange_step=1e-4"]))
    lines = {c.line.name: c.line.delay_steps for c in fine.connections}
    # the 1.5 m cylinder hoses: 14.6 steps of 0.1 ms (14 whole, 0.6 interpolated), the
    # 2 m pump hose 19.5: a node steps that many before it needs the far end's waves
    assert sorted(lines.values()) == [9, 14, 14, 19]
    assert lookahead(make_plan(fine, ["valve", "tank"], window=100), 100) == 14
    assert lookahead(make_plan(fine, ["cylinder"], window=100), 100) == 14
    assert lookahead(make_plan(fine, ["pump"], window=100), 100) == 19
    # the command source and the transducer sink wait on windows only: half of what the
    # window leaves beyond the progress topic's 10 steps
    assert lookahead(make_plan(fine, ["command"], window=100), 100) == 45
    assert lookahead(make_plan(fine, ["sensor"], window=100), 100) == 45
    coarse = build_rig(load_config(CONFIG))  # 1 ms: 1.46 and 1.95 steps, one whole each
    assert lookahead(make_plan(coarse, ["valve", "tank"], window=100), 100) == 1
    hil = build_rig(load_config(CONFIG.parent / "hil_testbed.yaml"))
    hw = [n for n in hil.components if n != "emulated"]
    # scalar signals both ways (sensed pressure in, flow demand out): step by step
    assert lookahead(make_plan(hil, ["emulated"], window=100), 100) == 1
    assert lookahead(make_plan(hil, hw, window=100), 100) == 1
