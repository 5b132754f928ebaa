"""Lossless bags: a recorded run with both cores kept busy by other processes holds every
message of every stream, with log time = the run's wall-clock origin + the message's sim time.

CI runs 1.5 s of the thesis rig (1,500 exchange steps, more than the 800-step record window)
beside two busy-loop processes;
``bringup_scripts/bench_record.py --duration 14`` runs the full 14 s case the same way.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from graph_helpers import launch_to_end

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"
DURATION = 1.5
H_NS = 1_000_000

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def loaded_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("record")
    bag, logs = tmp / "bag", tmp / "logs"
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        launch_to_end(CONFIG, logs, "--duration", str(DURATION), "--record", str(bag),
                      timeout=300)
    finally:
        for p in busy:
            p.kill()
            p.wait()
    summary = {}
    for line in (logs / "bag_recorder.log").read_text().splitlines():
        if line.startswith("HYDRIG_SUMMARY "):
            summary = json.loads(line.split(" ", 1)[1])
    return bag, summary


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_every_message_is_in_the_bag_with_log_time_origin_plus_sim_time(loaded_run) -> None:
    from hydraulic_sim_pkg.io.bagfile import read_bag

    bag, summary = loaded_run
    origin = summary["origin_ns"]
    n = round(DURATION * 1e9 / H_NS)
    steps = np.arange(1, n + 1, dtype=np.int64) * H_NS
    data = read_bag(bag)
    assert summary["gaps"] == {} and summary["lost_in_transit"] == {}
    assert summary["not_written"] == 0 and summary["unmatched_stamps"] == 0
    for topic in ("/command/ports", "/pump/ports", "/valve/ports", "/cylinder/ports"):
        msgs = data[topic]
        assert len(msgs) == n, topic  # steps x 1 per step
        log = np.array([t for t, _ in msgs], dtype=np.int64)
        np.testing.assert_array_equal([stamp_ns(m) for _, m in msgs], steps)
        np.testing.assert_array_equal(log - origin, steps)  # monotonic, = the stamps
    pressure = data["/sensor/pressure"]
    assert len(pressure) == round(DURATION * 1000)  # the transducer's 1 kHz x duration
    np.testing.assert_array_equal([t - origin for t, _ in pressure],
                                  [stamp_ns(m) for _, m in pressure])
    cmd = data["/valve/command"]  # headerless: the sim time of its step
    assert len(cmd) == n
    np.testing.assert_array_equal([t - origin for t, _ in cmd], steps)
    batches = data["/cylinder/samples/p_a"]  # blocks of steps: every sample once
    assert sum(len(m.data) - 2 for _, m in batches) == 10 * n
    np.testing.assert_allclose([(t - origin) * 1e-9 for t, _ in batches],
                               [m.data[0] + (len(m.data) - 2) / m.data[1] for _, m in batches],
                               atol=1e-9)  # log time = the end of the batch
    clock = data["/clock"]
    assert len(clock) == n // 10
    np.testing.assert_array_equal([t - origin for t, _ in clock],
                                  [m.clock.sec * 10**9 + m.clock.nanosec for _, m in clock])


def test_bag_metadata_says_when_and_how(loaded_run) -> None:
    bag, summary = loaded_run
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    origin = summary["origin_ns"]
    assert int(meta["custom_data"]["hydrig.sim_time_origin_ns"]) == origin
    assert origin > 1.7e18  # the wall-clock start of the run, not 1970
    assert meta["starting_time"]["nanoseconds_since_epoch"] >= origin
    for entry in meta["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        if entry["message_count"]:
            assert tm["offered_qos_profiles"], tm["name"]
    by = {e["topic_metadata"]["name"]: e["topic_metadata"]
          for e in meta["topics_with_message_count"]}
    ports = by["/cylinder/ports"]["offered_qos_profiles"]
    assert ports[0]["reliability"] == "reliable" and ports[0]["durability"] == "transient_local"
