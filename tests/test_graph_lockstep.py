"""The node graph (separate processes, real DDS) against the in-process runner, to 1e-9."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from graph_helpers import launch, launch_to_end

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"
DURATION = 1.5

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def graph_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    tmp = tmp_path_factory.mktemp("graph")
    bag = tmp / "run"
    out = launch_to_end(CONFIG, tmp / "logs", "--duration", str(DURATION), "--record", str(bag),
                        "--layout", "separate")  # one process per component
    return bag, tmp / "logs", out


@pytest.fixture(scope="module")
def reference():
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    return run(load_config(CONFIG), DURATION, stream=True)


def joint_series(bag: Path, topic: str) -> dict[str, np.ndarray]:
    from hydraulic_sim_pkg.io.bagfile import read_bag

    msgs = [m for _, m in read_bag(bag, [topic])[topic]]
    names = list(msgs[0].name)
    out: dict[str, np.ndarray] = {"stamp": np.array(
        [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])}
    for i, n in enumerate(names):
        out[f"{n}.e"] = np.array([m.effort[i] for m in msgs])
        out[f"{n}.f"] = np.array([m.velocity[i] for m in msgs])
        out[n] = np.array([m.position[i] for m in msgs])
    return out


def close(a: np.ndarray, b: np.ndarray) -> None:
    scale = max(float(np.max(np.abs(b))), 1e-12)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale)


def test_graph_equals_in_process(graph_run, reference) -> None:
    bag, _, _ = graph_run
    n = round(DURATION / 1e-3)
    cyl = joint_series(bag, "/cylinder/ports")
    assert len(cyl["stamp"]) == n
    np.testing.assert_allclose(cyl["stamp"], np.arange(1, n + 1) * 1e-3, atol=1e-9)
    for key in ("x", "v", "p_a", "p_b", "A.e", "A.f", "B.e"):
        close(cyl[key], reference[f"cylinder.{key}"][1:])
    assert np.ptp(cyl["x"]) > 1e-3 and np.ptp(cyl["p_a"]) > 1e5  # it moved
    pump = joint_series(bag, "/pump/ports")
    close(pump["P.e"], reference["pump.P.e"][1:])
    valve = joint_series(bag, "/valve/ports")
    for key in ("P.e", "A.f", "spool"):
        close(valve[key], reference[f"valve.{key}"][1:])


def test_transducer_emulator_equals_in_process(graph_run, reference) -> None:
    from hydraulic_sim_pkg.io.bagfile import read_fluid_pressure

    bag, _, _ = graph_run
    t, p = read_fluid_pressure(bag, ["/sensor/pressure"])["/sensor/pressure"]
    ref = reference["sensor.out"]
    assert len(p) == len(ref) == round(DURATION * 1000)
    close(p, ref)
    np.testing.assert_allclose(t, reference.sample_time("sensor.out"), atol=1e-9)


def test_bag_holds_published_values(graph_run) -> None:
    from hydraulic_sim_pkg.io.bagfile import bag_topics, read_bag

    bag, logs, _ = graph_run
    types = bag_topics(bag)
    assert types["/cylinder/ports"] == "sensor_msgs/msg/JointState"
    assert types["/sensor/pressure"] == "sensor_msgs/msg/FluidPressure"
    assert types["/clock"] == "rosgraph_msgs/msg/Clock"
    assert types["/valve/command"] == "std_msgs/msg/Float64"
    data = read_bag(bag, ["/valve/command", "/command/ports", "/cylinder/samples/p_a"])
    cmd = [m.data for _, m in data["/valve/command"]]
    u = [m.position[0] for _, m in data["/command/ports"]]
    assert cmd == u and max(u) == 10.0  # the step command, as published
    batches = [m for _, m in data["/cylinder/samples/p_a"]]  # blocks of 10 steps
    assert all(m.layout.data_offset == 2 and m.data[1] == 1e4 for m in batches)
    sizes = [len(m.data) - 2 for m in batches]
    assert sum(sizes) == 10 * round(DURATION / 1e-3) and all(n % 10 == 0 for n in sizes)
    starts = np.array([m.data[0] for m in batches])  # contiguous: each starts where the last
    np.testing.assert_allclose(starts[1:], starts[:-1] + np.array(sizes[:-1]) / 1e4,
                               atol=1e-12)  # ended
    summary = {}
    for line in (logs / "bag_recorder.log").read_text().splitlines():
        if line.startswith("HYDRIG_SUMMARY "):
            summary = json.loads(line.split(" ", 1)[1])
    for topic, count in summary["messages"].items():
        if topic != "/diagnostics":
            assert len(read_bag(bag, [topic])[topic]) == count


def test_a_group_hosting_the_cylinder_feeds_the_transducer_node(tmp_path: Path) -> None:
    """The cylinder hosted (not first) in the command's group: nobody reads its ports, but
    the transducer node waits on its step topic, which the group must publish (it hung 60 s
    waiting for a publisher on cylinder/step); the samples are the in-process run's."""
    from hydraulic_sim_pkg.io.bagfile import read_fluid_pressure
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    duration = 0.3
    bag = tmp_path / "grouped"
    out = launch_to_end(CONFIG, tmp_path / "logs", "--duration", str(duration), "--record",
                        str(bag), "--group", "command,pump,valve,tank,cylinder")
    assert "cylinder/step" not in out
    t, p = read_fluid_pressure(bag, ["/sensor/pressure"])["/sensor/pressure"]
    ref = run(load_config(CONFIG), duration, stream=True)
    assert len(p) == round(duration * 1000)
    close(p, ref["sensor.out"])
    np.testing.assert_allclose(t, ref.sample_time("sensor.out"), atol=1e-9)


def test_the_default_coupled_layout_equals_in_process(tmp_path: Path) -> None:
    """run_rig's default layout at 1 ms: pump, valve, cylinder and tank (1-step hoses) in
    one process beside the command and the transducer nodes; every component's ports topic
    is still published and recorded (publish_hosted), with the in-process numbers."""
    from hydraulic_sim_pkg.io.bagfile import read_fluid_pressure
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    duration = 0.3
    bag = tmp_path / "coupled"
    launch_to_end(CONFIG, tmp_path / "logs", "--duration", str(duration), "--record", str(bag))
    logs = {p.stem for p in (tmp_path / "logs").glob("*.log")}
    assert {"command", "pump", "sensor"} <= logs and not {"valve", "cylinder"} & logs
    ref = run(load_config(CONFIG), duration, stream=True)
    n = round(duration / 1e-3)
    cyl = joint_series(bag, "/cylinder/ports")
    assert len(cyl["stamp"]) == n
    for key in ("x", "v", "p_a", "A.e", "A.f"):
        close(cyl[key], ref[f"cylinder.{key}"][1:])
    close(joint_series(bag, "/valve/ports")["spool"], ref["valve.spool"][1:])
    close(joint_series(bag, "/pump/ports")["P.e"], ref["pump.P.e"][1:])
    t, p = read_fluid_pressure(bag, ["/sensor/pressure"])["/sensor/pressure"]
    assert len(p) == n
    close(p, ref["sensor.out"])
    np.testing.assert_allclose(t, ref.sample_time("sensor.out"), atol=1e-9)


def test_killed_node_stops_its_neighbours(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.io.bagfile import read_bag

    bag = tmp_path / "killed"
    proc = launch(CONFIG, tmp_path / "logs", "--duration", "60", "--record", str(bag),
                  "--grace", "20", "--layout", "separate")
    logs = tmp_path / "logs"
    try:
        deadline = time.monotonic() + 60
        started = logs / "command.log"  # the clock master says when every node was ready
        while time.monotonic() < deadline and not (
                started.exists() and "the run starts" in started.read_text()):
            time.sleep(0.2)
        time.sleep(3.0)  # the nodes are stepping
        pid = json.loads((logs / "pids.json").read_text())["cylinder"]
        os.kill(pid, signal.SIGKILL)
        killed_at = time.monotonic()
        out, _ = proc.communicate(timeout=60)
        took = time.monotonic() - killed_at
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
    assert proc.returncode == 1, out
    assert took < 20.0
    for neighbour in ("valve", "sensor"):
        text = (logs / f"{neighbour}.log").read_text()
        assert "GraphError" in text and "cylinder" in text, text
        assert "gone" in text or "sent nothing" in text, text
    msgs = read_bag(bag, ["/valve/ports"])["/valve/ports"]
    assert len(msgs) > 0  # what was written before the failure is readable
    stamps = [s for s, _ in msgs]
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    origin = int(meta["custom_data"]["hydrig.sim_time_origin_ns"])  # log time - sim time
    assert stamps == sorted(stamps) and stamps[0] - origin == 1_000_000


def test_installed_layout_resolves_like_ros2_run() -> None:
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    prefix = Path(get_package_prefix("hydraulic_sim_pkg"))
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" /
            "hydraulic_sim_pkg").exists()
    assert (Path(get_package_share_directory("hydraulic_sim_pkg")) / "package.xml").exists()
    for exe in ("pump_node", "valve_node", "actuator_node", "pressure_sensor_node",
                "impact_node", "command_node", "residual_monitor_node", "bag_recorder",
                "bag_player", "lockstep_node", "pressure_replay_driver"):
        path = prefix / "lib" / "hydraulic_sim_pkg" / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    from hydraulic_sim_pkg.nodes.launcher import executable

    assert executable("pump_node") == str(prefix / "lib" / "hydraulic_sim_pkg" / "pump_node")
    msgs_prefix = Path(get_package_prefix("hydraulic_msgs_py"))
    assert (msgs_prefix / "share" / "hydraulic_msgs_py" / "README.md").exists()
