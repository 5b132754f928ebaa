#!/usr/bin/env python3
"""Time ``diagnose`` with every candidate on a 20 s, 10 kHz run of the thesis rig (the
telescopic coupling hidden), and print the time per candidate (CPU seconds of its
simulations) and one simulation in the Python and the compiled loop for scale.

    python bringup_scripts/bench_diagnose.py [--duration 20] [--workers 0]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))

from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, diagnose  # noqa: E402
from hydraulic_sim_pkg.analysis.synthetic import measure  # noqa: E402
from hydraulic_sim_pkg.sim.config import load_config  # noqa: E402
from hydraulic_sim_pkg.sim.runner import run  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=0)
    args = ap.parse_args()
    cfg = load_config(ROOT / "hydraulic_sim_pkg/config/thesis_rig.yaml",
                      [f"duration={args.duration}"])
    syn = measure(cfg, {"telescopic_coupling": {"contact_position": 0.03}}, offset=0.2, seed=3)
    n = sum(s.t.size for s in syn.measured.signals.values())
    # one simulation of the run in each engine, for scale (the diagnosis uses the compiled)
    per_sim = {}
    for engine in ("python", "compiled"):
        run(cfg, 0.05, engine=engine)
        w0 = time.perf_counter()
        run(cfg, engine=engine)
        per_sim[engine] = time.perf_counter() - w0
    print(f"one {args.duration:g} s simulation: Python loop {per_sim['python']:.3f} s, compiled "
          f"loop {per_sim['compiled']:.3f} s ({per_sim['python'] / per_sim['compiled']:.1f}x)")
    t0 = time.perf_counter()
    d = diagnose(syn.measured, cfg, DiagnoseOptions(workers=args.workers))
    wall = time.perf_counter() - t0
    print(f"diagnose: {wall:.1f} s wall for {d.timings['candidates']} candidates, "
          f"{d.timings['simulations']} simulations of {args.duration:g} s, "
          f"{d.timings['workers']} workers; {n} measured samples at 10 kHz")
    print(f"  the same simulations in the Python loop would take about "
          f"{d.timings['simulations'] * per_sim['python'] / d.timings['workers']:.0f} s "
          f"on {d.timings['workers']} workers")
    print(f"verdict: {d.verdict}: {d.summary}")
    print(f"{'candidate':28s} {'sims':>5s} {'CPU s':>8s} {'error after':>12s}")
    for r in sorted(d.ranking, key=lambda r: -r["seconds"]):
        print(f"{r['effect']:28s} {r['sims']:5d} {r['seconds']:8.1f} {r['error_after']:12.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
