#!/usr/bin/env python3
"""Benchmark the rig's node graph: real-time factor as fast as possible, lag in real time.

    bringup_scripts/bench_graph.py [CONFIG] [--duration 20] [--mode fast|realtime|both]

Runs ``run_rig.sh`` (each node its own process, real DDS on loopback, no recorder) and reads
every node's summary. Real-time factor = simulated time / wall time from the clock master's
first step to the last node's last step. Real-time lag of a node = wall time at which it
published step k minus (start + k h); jitter = its standard deviation. Targets (issue 3):
fast >= 2x real time, real-time p99 lag < 5 ms.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))


def run_graph(config: str, duration: float, realtime: bool) -> dict[str, dict]:
    from hydraulic_sim_pkg.nodes.launcher import summaries

    log_dir = Path(tempfile.mkdtemp(prefix="bench_graph_"))
    cmd = [str(ROOT / "bringup_scripts" / "run_rig.sh"), config, "--duration", str(duration),
           "--log-dir", str(log_dir)] + (["--realtime"] if realtime else [])
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(1 + os.getpid() % 100)))
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True,
                          timeout=duration * 10 + 120)
    if proc.returncode != 0:
        sys.exit(f"bench_graph: the graph failed:\n{proc.stderr[-2000:]}")
    return {k: v for k, v in summaries(log_dir).items() if "steps" in v}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?",
                    default=str(ROOT / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"))
    ap.add_argument("--duration", type=float, default=20.0, help="simulated s (default 20)")
    ap.add_argument("--mode", choices=("fast", "realtime", "both"), default="both")
    a = ap.parse_args()
    print(f"bench_graph: {a.config}, {a.duration:g} s simulated, {os.cpu_count()} cores")
    ok = True
    if a.mode in ("fast", "both"):
        s = run_graph(a.config, a.duration, realtime=False)
        master = next(v for v in s.values() if v.get("clock_master"))
        wall = max(v["t_end"] for v in s.values()) - master["t_start"]
        steps = master["steps"]
        rtf = a.duration / wall
        print(f"  as fast as possible: {len(s)} lockstep processes, {steps} exchange steps "
              f"in {wall:.2f} s wall: {steps / wall:.0f} steps/s, real-time factor "
              f"{rtf:.2f}x (target >= 2x: {'met' if rtf >= 2 else 'NOT met'})")
        ok &= rtf >= 2
    if a.mode in ("realtime", "both"):
        s = run_graph(a.config, a.duration, realtime=True)
        print("  real time: lag of each node's step k behind start + k h [ms]")
        worst = 0.0
        for name, v in sorted(s.items()):
            print(f"    {name:10s} p50 {v['lag_p50_ms']:6.3f}  p99 {v['lag_p99_ms']:6.3f}  "
                  f"max {v['lag_max_ms']:7.3f}  jitter (std) {v['lag_std_ms']:6.3f}")
            worst = max(worst, v["lag_p99_ms"])
        print(f"  worst p99 lag {worst:.3f} ms (target < 5 ms: "
              f"{'met' if worst < 5 else 'NOT met'})")
        ok &= worst < 5
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
