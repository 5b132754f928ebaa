#!/usr/bin/env python3
"""Lossless recording under load: a recorded run of the thesis rig beside busy-loop processes.

    python bringup_scripts/bench_record.py [--duration 14] [--busy 2] [--config FILE]

Runs ``run_rig.sh``'s launcher with ``--record`` while ``--busy`` processes spin on the
cores, then checks the bag: every expected message (steps x 1 on each per-step stream, the
transducer's rate x duration), log times monotonic and equal to origin + stamp. Prints the
counts, the run's wall time and the recorder's summary. Not part of the tests (CI runs a
2 s version: tests/test_graph_record.py).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=14.0)
    ap.add_argument("--busy", type=int, default=2, help="busy-loop processes beside the graph")
    ap.add_argument("--config", default=str(REPO / "hydraulic_sim_pkg/config/thesis_rig.yaml"))
    a = ap.parse_args()
    from hydraulic_sim_pkg.io.bagfile import read_bag
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.rig import build_rig

    h_ns = round(build_rig(load_config(a.config)).exchange_step * 1e9)
    tmp = Path(tempfile.mkdtemp(prefix="bench_record_"))
    bag, logs = tmp / "bag", tmp / "logs"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(1 + os.getpid() % 100)))
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(a.busy)]
    t0 = time.monotonic()
    try:
        rc = subprocess.run([sys.executable, "-m", "hydraulic_sim_pkg.nodes.launcher", a.config,
                             "--duration", str(a.duration), "--record", str(bag), "--log-dir",
                             str(logs)], env=env, timeout=3600).returncode
    finally:
        for p in busy:
            p.kill()
            p.wait()
    wall = time.monotonic() - t0
    summary = {}
    for line in (logs / "bag_recorder.log").read_text().splitlines():
        if line.startswith("HYDRIG_SUMMARY "):
            summary = json.loads(line.split(" ", 1)[1])
    origin = summary["origin_ns"]
    n = round(a.duration * 1e9 / h_ns)
    data = read_bag(bag)
    ok = rc == 0
    print(f"run: {a.duration:g} s sim, {n} steps, {wall:.1f} s wall beside {a.busy} busy "
          f"processes, launcher exit {rc}")
    for topic, msgs in sorted(data.items()):
        log = np.array([t for t, _ in msgs], dtype=np.int64)
        mono = bool(np.all(np.diff(log) >= 0))
        if topic.endswith("/ports") or topic.endswith("/command") or "/samples/" in topic:
            want = n
        elif topic.endswith("/pressure"):
            want = round(a.duration * 1000)
        elif topic == "/clock":
            want = n // 10
        else:
            want = None
        if hasattr(msgs[0][1], "header") and not topic.endswith("diagnostics"):
            stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                               for _, m in msgs], dtype=np.int64)
            equal = bool(np.array_equal(log - origin, stamps))
        else:
            equal = None
        good = (want is None or len(msgs) == want) and mono and equal is not False
        ok &= good
        print(f"  {topic:28s} {len(msgs):7d} (expected {want if want is not None else '-'})"
              f"  monotonic {mono}  log = origin + stamp: {equal}")
    print("recorder: gaps", summary["gaps"], "lost", summary["lost_in_transit"],
          "not written", summary["not_written"])
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
