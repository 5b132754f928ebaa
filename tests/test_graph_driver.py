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
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
    return out


def test_a_wall_clock_driver_is_compared_and_recorded(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.io.bagfile import read_bag
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    # the "hardware": the rig's own transducer reading of this run, played by the driver
    ref = run(load_config(CONFIG), DURATION, stream=True)
    csv = tmp_path / "rig.csv"
    np.savetxt(csv, np.column_stack([ref.sample_time("sensor.out"), ref["sensor.out"]]),
               delimiter=",")
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    env = ros_env()  # the graph's and the driver's
    graph = subprocess.Popen(
        [sys.executable, "-m", "hydraulic_sim_pkg.nodes.launcher", str(CONFIG), "--realtime",
         "--absent", "sensor", "--monitor", "--record", str(bag), "--duration", str(DURATION),
         "--log-dir", str(logs)], env=env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    driver = subprocess.Popen(
        [sys.executable, str(DRIVER), "--follow", str(csv), "--sync", "--offset-bar",
         str(OFFSET_BAR), "--noise-bar", "0.02", "--duration", str(DURATION)], env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = finish(graph, 240)
    dout = finish(driver, 60)
    assert graph.returncode == 0, out
    assert driver.returncode == 0 and "sent 2000" in dout, dout

    mon = summary(logs / "residual_monitor.log")
    assert mon["samples"] > 0.9 * DURATION * 1000
    assert mon["stamps"]["wall"] == mon["samples"] and mon["stamps"]["neither"] == 0
    assert abs(mon["rms_pa"] - OFFSET_BAR * 1e5) < 0.1 * OFFSET_BAR * 1e5, mon
    assert mon["worst_level"] == "pressure error alarm"  # 3 bar is ~190 noise floors
    text = (logs / "residual_monitor.log").read_text()
    assert "wall-clock time: mapped to sim time" in text

    rec = summary(logs / "bag_recorder.log")
    msgs = read_bag(bag, ["/sensor/pressure"])["/sensor/pressure"]
    assert len(msgs) == rec["messages"]["/sensor/pressure"] == 2000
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
