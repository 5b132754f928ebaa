#!/usr/bin/env python3
"""Benchmark the rig's node graph: real-time factor as fast as possible, lag and overruns in
real time.

    bringup_scripts/bench_graph.py [CONFIG] [--duration 20] [--mode fast|realtime|both]
                                   [--step 1e-3 --step 1e-4] [--load N] [--compare]
                                   [--baseline] [--repeat N] [--group A,B,...]
                                   [--layout separate|coupled]

Runs ``run_rig.sh`` (real DDS on loopback, no recorder; its default layout hosts the
components joined by lines shorter than two exchange steps in one process, ``--layout
separate`` one process per component) and reads every node's summary. Real-time factor =
simulated time / wall time from the clock master's first step to the last node's last step.
Real-time lag of a node = wall time at which it published step k minus (start + k h); an
*overrun* is a step published more than one exchange step after its target (each node
counts them, ``nodes.lockstep``).

``--baseline`` also runs the nodes stepping their Python components step by step
(``run_rig --python-steps``, the graph before ``sim.node_loop``) and prints the ratio;
``--repeat N`` runs each case N times, alternating, and keeps the best of each.
``--step`` (repeatable) sets the exchange step (default: 1 ms and 0.1 ms as fast as
possible, the config's in real time); ``--compare`` also runs the fast mode step by step
(``--lookahead 1``: a wait per step, the graph before the lookahead) for the ratio in the
same run; ``--load N`` starts N busy-loop processes beside the graph (a loaded machine:
the real-time run then prints how many steps overran). Targets (issue 10): as fast as
possible >= 3x real time at 1 ms and >= 1x at 0.1 ms on 2 cores; real-time p99 lag < 2 ms
on a quiet machine. Run it with ``nice -n 10`` on a shared machine.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))

TARGET_FAST = {1e-3: 3.0, 1e-4: 1.0}
TARGET_P99_MS = 2.0


def run_graph(config: str, duration: float, realtime: bool, step: float | None,
              lookahead: int = 0, groups: list[str] | None = None,
              python_steps: bool = False, extra: list[str] | None = None,
              layout: str = "") -> dict[str, dict]:
    from hydraulic_sim_pkg.nodes.launcher import summaries

    log_dir = Path(tempfile.mkdtemp(prefix="bench_graph_"))
    cmd = [str(ROOT / "bringup_scripts" / "run_rig.sh"), config, "--duration", str(duration),
           "--log-dir", str(log_dir)] + (["--realtime"] if realtime else [])
    cmd += ["--set", f"exchange_step={step!r}"] if step else []
    cmd += ["--lookahead", str(lookahead)] if lookahead else []
    cmd += [a for g in groups or [] for a in ("--group", g)]
    cmd += ["--layout", layout] if layout else []
    cmd += ["--python-steps"] if python_steps else []
    cmd += extra or []
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", str(1 + os.getpid() % 100)))
    # (a cold numba cache: the launcher compiles the block loop first, minutes under load)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        _, err = proc.communicate(timeout=duration * 60 + 600)
    except subprocess.TimeoutExpired:
        # SIGINT, as Ctrl-C: the launcher stops its nodes (a SIGKILL left them orphaned)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        sys.exit(f"bench_graph: the graph did not end in time:\n{err[-2000:]}")
    if proc.returncode != 0:
        sys.exit(f"bench_graph: the graph failed:\n{err[-2000:]}")
    return {k: v for k, v in summaries(log_dir).items() if "steps" in v}


def fast_factor(s: dict[str, dict], duration: float) -> tuple[float, int, float]:
    master = next(v for v in s.values() if v.get("clock_master"))
    wall = max(v["t_end"] for v in s.values()) - master["t_start"]
    return duration / wall, master["steps"], wall


def cpu_bound(s: dict[str, dict], duration: float, cores: int) -> tuple[float, float]:
    """(CPU s of all nodes per simulated s, the real-time factor that CPU allows on
    ``cores`` idle cores): what the run would reach if nothing else ran on the machine and
    no node waited for another (a bound, not a measurement of the wall time)."""
    cpu = sum(v["cpu_s"] for v in s.values())
    busiest = max(v["cpu_s"] for v in s.values())
    return cpu / duration, duration / max(cpu / cores, busiest)


def _busy() -> None:
    while True:
        pass


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config", nargs="?",
                    default=str(ROOT / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"))
    ap.add_argument("--duration", type=float, default=20.0, help="simulated s (default 20)")
    ap.add_argument("--mode", choices=("fast", "realtime", "both"), default="both")
    ap.add_argument("--step", type=float, action="append",
                    help="exchange step [s] (repeatable; default: 1e-3 and 1e-4 as fast as "
                         "possible, the config's in real time)")
    ap.add_argument("--compare", action="store_true",
                    help="also run as fast as possible step by step (--lookahead 1)")
    ap.add_argument("--baseline", action="store_true",
                    help="also run as fast as possible with the nodes stepping their Python "
                         "components step by step (--python-steps: the graph before the "
                         "compiled node blocks), alternating with the compiled runs, for the "
                         "ratio in the same run")
    ap.add_argument("--repeat", type=int, default=1, metavar="N",
                    help="run each fast case N times (alternating with --baseline) and report "
                         "the best (a shared machine's load varies from run to run)")
    ap.add_argument("--load", type=int, default=0, metavar="N",
                    help="N busy-loop processes beside the graph")
    ap.add_argument("--group", action="append", default=[], metavar="A,B,...",
                    help="host these components in one process (run_rig --group; "
                         "repeatable), e.g. --group command,pump,valve,tank")
    ap.add_argument("--layout", choices=("separate", "coupled"), default="",
                    help="run_rig --layout: coupled hosts the components joined by lines "
                         "shorter than two exchange steps or by scalar signals in one "
                         "process")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="P",
                    help="real time: the nodes under SCHED_FIFO priority P (run_rig "
                         "--rt-priority)")
    ap.add_argument("--input-delay", type=float, default=None, metavar="STEPS",
                    help="real time: the nodes' input_delay (run_rig --input-delay)")
    a = ap.parse_args()
    rt_extra = (["--rt-priority", str(a.rt_priority)] if a.rt_priority else []) + (
        ["--input-delay", str(a.input_delay)] if a.input_delay is not None else [])
    print(f"bench_graph: {a.config}, {a.duration:g} s simulated, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} at the start"
          + (f", {a.load} busy process(es) beside it" if a.load else "")
          + (f", groups {' '.join(a.group)}" if a.group else "")
          + (f", layout {a.layout}" if a.layout else "")
          + (f", {' '.join(rt_extra)}" if rt_extra else ""))
    busy = [multiprocessing.Process(target=_busy, daemon=True) for _ in range(a.load)]
    for p in busy:
        p.start()
    ok = True
    try:
        if a.mode in ("fast", "both"):
            for step in a.step or [1e-3, 1e-4]:
                best: tuple | None = None
                base: tuple | None = None
                for _ in range(max(1, a.repeat)):
                    s_ = run_graph(a.config, a.duration, False, step, groups=a.group,
                                   layout=a.layout)
                    if best is None or fast_factor(s_, a.duration)[0] > best[0]:
                        best = (fast_factor(s_, a.duration)[0], s_)
                    if a.baseline:
                        b_ = run_graph(a.config, a.duration, False, step, groups=a.group,
                                       layout=a.layout, python_steps=True)
                        if base is None or fast_factor(b_, a.duration)[0] > base[0]:
                            base = (fast_factor(b_, a.duration)[0], b_)
                s = best[1]
                rtf, steps, wall = fast_factor(s, a.duration)
                cpu, bound = cpu_bound(s, a.duration, os.cpu_count() or 2)
                blocks = ", ".join(f"{n} {v['lookahead']}" for n, v in sorted(s.items()))
                target = TARGET_FAST.get(step)
                verdict = (f" (target >= {target:g}x: {'met' if rtf >= target else 'NOT met'})"
                           if target else "")
                print(f"  as fast as possible, step {step * 1e3:g} ms: {len(s)} processes, "
                      f"{steps} steps in {wall:.2f} s wall: {steps / wall:.0f} steps/s, "
                      f"real-time factor {rtf:.2f}x{verdict}; lookahead: {blocks}; CPU "
                      f"{cpu:.2f} s per simulated s (the CPU alone allows {bound:.2f}x on idle "
                      f"cores)")
                ok &= target is None or rtf >= target
                if base is not None:
                    cpu0, _ = cpu_bound(base[1], a.duration, os.cpu_count() or 2)
                    print(f"    Python components step by step (--python-steps): "
                          f"{base[0]:.2f}x, CPU {cpu0:.2f} s per simulated s; the compiled "
                          f"blocks give {rtf / base[0]:.2f}x"
                          + (f" (best of {a.repeat} each, alternating)" if a.repeat > 1
                             else ""))
                if a.compare:
                    s1 = run_graph(a.config, a.duration, False, step, lookahead=1,
                                   groups=a.group, layout=a.layout)
                    rtf1, _, wall1 = fast_factor(s1, a.duration)
                    cpu1, _ = cpu_bound(s1, a.duration, os.cpu_count() or 2)
                    print(f"    step by step (--lookahead 1): {wall1:.2f} s wall, "
                          f"{rtf1:.2f}x, CPU {cpu1:.2f} s per simulated s; the lookahead "
                          f"gives {rtf / rtf1:.2f}x")
        if a.mode in ("realtime", "both"):
            steps = a.step if (a.step and a.mode == "realtime") else [None]
            for step in steps:
                s = run_graph(a.config, a.duration, True, step, groups=a.group, extra=rt_extra,
                               layout=a.layout)
                h = next(iter(s.values()))["exchange_step"]
                print(f"  real time, step {h * 1e3:g} ms: lag of each node's step k behind "
                      "start + k h [ms]; overruns: steps later than one step")
                worst, total = 0.0, 0
                for name, v in sorted(s.items()):
                    print(f"    {name:10s} p50 {v['lag_p50_ms']:7.3f}  p99 {v['lag_p99_ms']:7.3f}"
                          f"  max {v['lag_max_ms']:8.3f}  jitter (std) {v['lag_std_ms']:6.3f}"
                          f"  overruns {v['overruns']:6d} of {v['steps']}  CPU {v['cpu_s']:6.2f} s")
                    worst = max(worst, v["lag_p99_ms"])
                    total += v["overruns"]
                print(f"  worst p99 lag {worst:.3f} ms (target < {TARGET_P99_MS:g} ms on a quiet "
                      f"machine: {'met' if worst < TARGET_P99_MS else 'NOT met'}); overruns "
                      f"{total} in all; CPU {sum(v['cpu_s'] for v in s.values()):.2f} s in "
                      f"all; load average {os.getloadavg()[0]:.1f} at the end")
                ok &= worst < TARGET_P99_MS
    finally:
        for p in busy:
            p.terminate()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
