"""A real driver beside the graph: real rclpy processes, real DDS.

The driver is ``bringup_scripts/example_driver.py`` (plain rclpy, wall-clock stamps), the
graph runs in real time with the transducer emulator absent; the residual monitor compares
the driver with the modelled transducer, the recorder keeps its messages, and a driver whose
QoS the recorder cannot match is reported by topic name.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ros_env

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"
DRIVER = REPO / "bringup_scripts" / "example_driver.py"
DURATION = 2.0
# the driver-beside-the-graph run: long enough that a driver whose DDS discovery of the graph's
# lockstep/start took 1.6 s (seen on a busy machine) still catches up within the run
RUN_S = 4.0
OFFSET_BAR = 3.0

pytestmark = pytest.mark.ros


def summary(log: Path) -> dict:
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith("HYDRIG_SUMMARY "):
            return json.loads(line.split(" ", 1)[1])
    raise AssertionError(f"no summary in {log}: {log.read_text()[-2000:]}")


def finish(proc: subprocess.Popen, timeout: float) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout)
    finally:
        stop(proc)
    return out


def stop(proc: subprocess.Popen) -> None:
    """SIGINT if still running; killed if that does not end it within 20 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def test_a_wall_clock_driver_is_compared_and_recorded(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.io.bagfile import read_bag
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    n_run = round(RUN_S * 1000)  # the driver's samples at 1 kHz
    # the "hardware": the rig's own transducer reading of this run, played by the driver
    ref = run(load_config(CONFIG), RUN_S, stream=True)
    csv = tmp_path / "rig.csv"
    np.savetxt(csv, np.column_stack([ref.sample_time("sensor.out"), ref["sensor.out"]]),
               delimiter=",")
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    env = ros_env()  # the graph's and the driver's
    # the hardware's driver runs before the twin starts, as on a rig (started together, a
    # driver slower to start than the graph bursts its backlog late: seen in CI)
    dlog = tmp_path / "driver.log"
    with dlog.open("w") as fh:
        driver = subprocess.Popen(
            [sys.executable, str(DRIVER), "--follow", str(csv), "--sync", "--offset-bar",
             str(OFFSET_BAR), "--noise-bar", "0.02", "--duration", str(RUN_S),
             "--wait-subscribers", "2"], env=env,  # the recorder and the monitor
            stdout=fh, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while "waiting for" not in dlog.read_text() and time.monotonic() < deadline:
            assert driver.poll() is None, dlog.read_text()
            time.sleep(0.05)
        graph = subprocess.Popen(
            [sys.executable, "-m", "hydraulic_sim_pkg.nodes.launcher", str(CONFIG),
             "--realtime", "--absent", "sensor", "--monitor", "--record", str(bag),
             "--duration", str(RUN_S), "--log-dir", str(logs)], env=env,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        out = finish(graph, 240)
    finally:
        finish(driver, 60)
    dout = dlog.read_text()
    assert graph.returncode == 0, out
    assert driver.returncode == 0 and f"sent {n_run}" in dout, dout

    mon = summary(logs / "residual_monitor.log")
    assert mon["samples"] > 0.9 * RUN_S * 1000
    assert mon["stamps"]["wall"] == mon["samples"] and mon["stamps"]["neither"] == 0
    assert abs(mon["rms_pa"] - OFFSET_BAR * 1e5) < 0.1 * OFFSET_BAR * 1e5, mon
    assert mon["worst_level"] == "pressure error alarm"  # 3 bar is ~190 noise floors
    text = (logs / "residual_monitor.log").read_text()
    assert "wall-clock time: mapped to sim time" in text

    rec = summary(logs / "bag_recorder.log")
    msgs = read_bag(bag, ["/sensor/pressure"])["/sensor/pressure"]
    assert len(msgs) == rec["messages"]["/sensor/pressure"] == n_run
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in msgs]
    assert [t for t, _ in msgs] == stamps  # a wall-clock stamp is its own log time
    origin = rec["origin_ns"]
    assert abs((stamps[0] - origin) * 1e-9 - 1e-3) < 1e-6  # sample 1 at sim time 1 ms


def test_a_driver_with_mismatched_qos_is_reported_by_topic(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.io.bagfile import read_bag

    bag = tmp_path / "bag"
    rec_log = tmp_path / "rec.log"
    env = ros_env()  # the recorder's and the driver's
    with rec_log.open("w") as fh:
        rec = subprocess.Popen(
            [sys.executable, "-c", "from hydraulic_sim_pkg.nodes.entry import bag_recorder; "
             "bag_recorder()", "--ros-args", "-p", f"bag:={bag}", "-p",
             "topics:=sensor/pressure:sensor_msgs/msg/FluidPressure:sensor_publish"],
            env=env, stdout=fh, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 60
            while "HYDRIG_READY" not in rec_log.read_text() and time.monotonic() < deadline:
                time.sleep(0.1)
            driver = subprocess.Popen(
                [sys.executable, str(DRIVER), "--qos", "best_effort", "--constant-bar", "5",
                 "--duration", "4"], env=env, stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT, text=True)
            dout = finish(driver, 90)
            assert driver.returncode == 0, dout
        finally:
            rec.send_signal(signal.SIGINT)
            rec.wait(timeout=30)
    text = rec_log.read_text()
    assert "QoS incompatible on topic /sensor/pressure" in text, text
    assert "RELIABILITY policy" in text and "best_effort" in text, text
    assert "recording it best effort" in text, text
    got = summary(rec_log)
    assert any("/sensor/pressure" in e for e in got["qos_events"])
    msgs = read_bag(bag, ["/sensor/pressure"])["/sensor/pressure"]
    assert len(msgs) > 0 and msgs[0][1].fluid_pressure == pytest.approx(101325 + 5e5)


def test_the_driver_reads_a_csv_with_a_header_and_names_a_bad_row(tmp_path: Path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("example_driver", DRIVER)
    drv = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(drv)
    good = tmp_path / "run.csv"
    good.write_text("t,p\n0.0,101325\n0.001,2.0e5\n")  # as numpy.savetxt(header=...) writes
    t, p = drv.read_rows(str(good))
    assert t.tolist() == [0.0, 0.001] and p.tolist() == [101325.0, 2.0e5]
    bad = tmp_path / "bad.csv"
    bad.write_text("t,p\n0.0,101325\n0.001,n/a\n")
    with pytest.raises(SystemExit, match=r"bad\.csv, line 3: expected 't, p' numbers"):
        drv.read_rows(str(bad))



START_PUBLISHER = """
import sys, time, rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node("fake_clock_master")
pub = node.create_publisher(Float64, "lockstep/start", QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL))
pub.publish(Float64(data=time.time() - float(sys.argv[1])))
print("started", flush=True)
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def test_a_driver_behind_the_stop_is_recorded_whole(tmp_path: Path) -> None:
    """A driver that joins a run late bursts its backlog (wall-clock stamps); the recorder,
    stopped while that backlog and the rest of the run are still on their way, waits for
    what the driver acquired before the stop (``stop_drain_s``) instead of closing on the
    first empty take (in CI a recorder lost 946 of 2000 samples of a late driver)."""
    from hydraulic_sim_pkg.io.bagfile import read_bag

    csv = tmp_path / "rig.csv"
    t = np.arange(1, 2001) * 1e-3
    np.savetxt(csv, np.column_stack([t, 101325 + 1e5 * t]), delimiter=",")
    bag, rec_log, dlog = tmp_path / "bag", tmp_path / "rec.log", tmp_path / "driver.log"
    env = ros_env()
    procs: list[subprocess.Popen] = []

    def start(args: list[str], log: Path) -> subprocess.Popen:
        with log.open("w") as fh:
            procs.append(subprocess.Popen([sys.executable, *args], env=env, stdout=fh,
                                          stderr=subprocess.STDOUT, text=True))
        return procs[-1]

    def wait_for(log: Path, text: str, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while text not in log.read_text():
            assert time.monotonic() < end, f"no {text!r} in {log}: {log.read_text()}"
            time.sleep(0.005)

    try:
        rec = start(["-c", "from hydraulic_sim_pkg.nodes.entry import bag_recorder; "
                     "bag_recorder()", "--ros-args", "-p", f"bag:={bag}", "-p",
                     "topics:=sensor/pressure:sensor_msgs/msg/FluidPressure:sensor_publish"],
                    rec_log)
        wait_for(rec_log, "HYDRIG_READY")
        driver = start([str(DRIVER), "--follow", str(csv), "--sync", "--duration", "2",
                        "--wait-subscribers", "1"], dlog)
        wait_for(dlog, "waiting for")
        # the run began 1 s ago: the driver catches up on 1000 samples, then plays 1000
        start(["-c", START_PUBLISHER, "1.0"], tmp_path / "start.log")
        wait_for(dlog, "publishing")
        stopped_at = time.time()
        rec.send_signal(signal.SIGINT)  # the stop, with the backlog on its way
        rec.wait(timeout=30)
        driver.wait(timeout=30)
    finally:
        for p in procs:
            stop(p)
    assert "sent 2000" in dlog.read_text(), dlog.read_text()
    got = summary(rec_log)
    msgs = read_bag(bag, ["/sensor/pressure"])["/sensor/pressure"]
    assert len(msgs) == got["messages"]["/sensor/pressure"], rec_log.read_text()
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in msgs])
    values = np.array([m.fluid_pressure for _, m in msgs])
    # every sample acquired before the stop, none missing: samples 1, 2, ..., past the stop
    np.testing.assert_allclose(values, 101325 + 1e5 * t[:len(values)])
    assert len(msgs) == 2000 or stamps[-1] >= stopped_at, (len(msgs), stamps[-1] - stopped_at)
