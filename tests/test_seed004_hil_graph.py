"""Seed 004 as a two-node graph (emulated cylinder | hardware) against the in-process run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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


def test_two_node_hil_graph_equals_in_process(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(1 + os.getpid() % 100))
    bag = tmp_path / "hil"
    proc = subprocess.run(
        [sys.executable, str(REPO / "bringup_scripts" / "run_hil_graph.py"), str(CONFIG),
         "--duration", str(DURATION), "--record", str(bag), "--log-dir", str(tmp_path / "logs")],
        env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ref = run(load_config(CONFIG), DURATION)
    n = round(DURATION / 1e-3)
    emu = joint_series(bag, "/emulated/ports")
    assert len(emu["stamp"]) == n
    sensed = joint_series(bag, "/supply_sensor/ports")
    for key, series in (("emulated.x", emu["x"]), ("emulated.q_b", emu["q_b"]),
                        ("supply_sensor.value", sensed["value"])):
        want = ref[key][1:]
        np.testing.assert_allclose(series, want, rtol=1e-6,
                                   atol=1e-6 * max(float(np.max(np.abs(want))), 1e-12))
    assert np.ptp(sensed["value"]) > 1e6 and np.ptp(emu["x"]) > 1e-4  # it ran
