#!/usr/bin/env python3
"""Seed 004 as a ROS 2 graph: the emulated cylinder in one node, the "hardware" in another.

    python bringup_scripts/run_hil_graph.py [CONFIG] [--realtime] [--duration S] [--record BAG]
                                            [--log-dir D]

The HIL testbed's split (seed 004, Fig. 8): the software that emulates the machine's
cylinder (``emulated``) runs as one lockstep node; the hardware side (supply pump and its
controller, the test valve, the workport pump and its flow controller, the sensors, the
tanks) as the other, so that the hardware node can later be replaced by the real testbed
publishing the same topics. Both are the package's generic ``lockstep_node`` with a
``components`` list (``rig_launch`` starts one process per component instead, too many for
a real-time run on a small machine); parameters, start-up, shutdown and the per-node
summaries (real-time factor, publish lag p50/p99/max against the wall clock) are those of
``nodes.launcher``. Prints each node's summary and, in real time, the overruns: every step a
node published more than ``--overrun-ms`` (default one exchange step) after its wall-clock
target, counted by the node itself (``nodes.lockstep``; also warned about in its log as it
happens, on ``diagnostics`` and, with ``--record``, in the bag's ``custom_data``
``hydrig.overruns``). The last line is ``run_hil_graph: overruns: N step(s) in all ...``.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
import time
from pathlib import Path

from hydraulic_sim_pkg.nodes.launcher import (
    Launcher,
    executable,
    overrun_report,
    recorder_topics,
    summaries,
    wait_ready,
)
from hydraulic_sim_pkg.nodes.params import ProcessSpec, params_document, write_params
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.rig import build_rig

CONFIG = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config" / "hil_testbed.yaml"


def processes(rig, software: tuple[str, ...] = ("emulated",)) -> list[ProcessSpec]:
    sw = [n for n in rig.components if n in software]
    hw = [n for n in rig.components if n not in software]
    return [ProcessSpec("hil_software", "lockstep_node", sw),
            ProcessSpec("hil_hardware", "lockstep_node", hw)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config", nargs="?", default=str(CONFIG))
    ap.add_argument("--realtime", action="store_true", help="pace to the wall clock")
    ap.add_argument("--duration", type=float, default=0.0, help="s (default: the config's)")
    ap.add_argument("--record", metavar="BAG", help="record every topic to this rosbag2 (MCAP)")
    ap.add_argument("--log-dir", help="node logs (default: a new temporary directory)")
    ap.add_argument("--overrun-ms", type=float, default=0.0,
                    help="real time: ms after its target past which a step is an overrun "
                         "(default: one exchange step)")
    a = ap.parse_args()
    rig = build_rig(load_config(a.config))
    procs = processes(rig)
    log_dir = Path(a.log_dir) if a.log_dir else Path(tempfile.mkdtemp(prefix="hydrig_hil_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    extra = {"wait_for_nodes": ",".join(p.name for p in procs)}
    if a.overrun_ms:
        extra["overrun_ms"] = a.overrun_ms
    if a.record:
        extra["recorder"] = "bag_recorder"
    doc = params_document(a.config, procs, duration=a.duration, realtime=a.realtime,
                          extra=extra)
    params_file = log_dir / "params.yaml"
    write_params(params_file, doc)
    launcher = Launcher(log_dir)
    signal.signal(signal.SIGINT, lambda *_: setattr(launcher, "stop_signal", 1))
    signal.signal(signal.SIGTERM, lambda *_: setattr(launcher, "stop_signal", 1))
    try:
        if a.record:
            rec = launcher.start("bag_recorder", "observer", [
                executable("bag_recorder"), "--ros-args", "-p",
                f"bag:={Path(a.record).resolve()}", "-p",
                f"topics:={','.join(recorder_topics(procs, rig))}"])
            wait_ready(rec, 30.0)
        for spec in procs:
            launcher.start(spec.name, "lockstep", [
                executable(spec.executable), "--ros-args", "-r", f"__node:={spec.name}",
                "--params-file", str(params_file)])
        print(f"run_hil_graph: {', '.join(f'{p.name}={p.components}' for p in procs)}; "
              f"logs in {log_dir}", file=sys.stderr, flush=True)
        while not launcher.stop_signal and any(c.proc.poll() is None
                                                for c in launcher.children
                                                if c.role == "lockstep"):
            time.sleep(0.05)
        launcher.stop_role("lockstep")
        launcher.stop_role("observer", timeout=20.0)
    finally:
        launcher.close()
    ok = all(c.proc.returncode == 0 for c in launcher.children)
    found = summaries(log_dir)
    for name, s in found.items():
        print(f"{name}: {json.dumps(s)}")
    for c in launcher.children:
        if c.proc.returncode != 0:
            print(f"{c.name} exited with {c.proc.returncode}: see {c.log}", file=sys.stderr)
    if (line := overrun_report(found)) is not None:
        print(f"run_hil_graph: {line}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
