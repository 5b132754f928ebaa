"""Seed 004 as a two-node graph (emulated cylinder | hardware) in real time, against the
in-process run to 1e-9 (every entry of every recorded JointState), both nodes stepping
their components in compiled blocks (``sim.node_loop``), with its overruns reported (the
count, whatever it is on a loaded machine)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ros_env
from graph_helpers import joint_signals

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "hil_testbed.yaml"
DURATION = 1.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # ~40 s, most of it node start-up


def joint_series(bag: Path, topic: str) -> dict[str, np.ndarray]:
    from hydraulic_sim_pkg.io.bagfile import read_bag

    msgs = [m for _, m in read_bag(bag, [topic])[topic]]
    out = {"stamp": np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                              for m in msgs])}
    for i, n in enumerate(msgs[0].name):
        out[n] = np.array([m.position[i] for m in msgs])
    return out


def test_two_node_hil_graph_in_real_time_equals_in_process(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.io.bagfile import bag_topics, read_bag
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    bag = tmp_path / "hil"
    proc = subprocess.run(
        [sys.executable, str(REPO / "bringup_scripts" / "run_hil_graph.py"), str(CONFIG),
         "--realtime", "--duration", str(DURATION), "--record", str(bag),
         "--log-dir", str(tmp_path / "logs")],
        env=ros_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # the overruns are reported: by each node's summary, in one line at exit, in the bag's
    # custom_data and on diagnostics (how many there are depends on the machine's load)
    summaries = {line.split(":", 1)[0]: json.loads(line.split(": ", 1)[1])
                 for line in proc.stdout.splitlines() if line.startswith("hil_")}
    assert set(summaries) == {"hil_software", "hil_hardware"}, proc.stdout
    counts = {name: s["overruns"] for name, s in summaries.items()}
    assert all(isinstance(c, int) and 0 <= c <= DURATION / 1e-3 for c in counts.values())
    assert all(s["realtime"] and s["overrun_threshold_ms"] == 1.0 for s in summaries.values())
    total = re.search(r"^run_hil_graph: overruns: (\d+) step\(s\) in all", proc.stdout, re.M)
    assert total and int(total.group(1)) == sum(counts.values()), proc.stdout
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    in_bag = json.loads(meta["custom_data"]["hydrig.overruns"])
    assert in_bag == {f"/{name}": c for name, c in counts.items()}
    final = {}
    for _, msg in read_bag(bag, ["/diagnostics"])["/diagnostics"]:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.message.startswith("done"):
                final[st.name] = (int(values["overruns"]), st.level)
    assert {name.split(":")[0]: c for name, (c, _) in final.items()} == {
        f"/{name}": c for name, c in counts.items()}
    assert all((lvl == b"\x01" or lvl == 1) == (c > 0) for c, lvl in final.values())
    ref = run(load_config(CONFIG), DURATION)
    n = round(DURATION / 1e-3)
    emu = joint_series(bag, "/emulated/ports")
    assert len(emu["stamp"]) == n
    # every entry of every recorded JointState (the components a node across reads: the
    # emulated cylinder, the command, the sensors, the flow controller) equals the
    # in-process run to 1e-9
    compared = 0
    for topic in sorted(t for t in bag_topics(bag) if t.endswith("/ports")):
        comp = topic.split("/")[-2]
        msgs = [m for _, m in read_bag(bag, [topic])[topic]]
        assert len(msgs) == n, topic
        for key, series in joint_signals(comp, msgs):
            want = ref[key][1:]
            np.testing.assert_allclose(
                series, want, rtol=1e-9, atol=1e-9 * max(float(np.max(np.abs(want))), 1e-12),
                err_msg=f"{topic} {key}")
            compared += 1
    assert compared >= 9
    sensed = joint_series(bag, "/supply_sensor/ports")
    assert np.ptp(sensed["value"]) > 1e6 and np.ptp(emu["x"]) > 1e-4  # it ran
    # both nodes stepped their components in compiled blocks (sim.node_loop)
    logs = {log.stem: log.read_text() for log in (tmp_path / "logs").glob("*.log")}
    for name in ("hil_software", "hil_hardware"):
        text = next(t for stem, t in logs.items() if name in stem)
        assert "in compiled blocks (sim.node_loop)" in text, text[-2000:]
