#!/usr/bin/env python3
"""Time ``diagnose`` with every candidate on a 20 s, 10 kHz run of the thesis rig (the
telescopic coupling hidden), and print the time per candidate (CPU seconds of its
simulations) and one simulation in the Python and the compiled loop for scale.

``--plugin`` adds the README's plug-in effect (``example_effects/friction_band.py``, compiled
laws) to the registry as an entry point would, and reports which loop every simulation of
the diagnosis ran in (counted in every worker process). ``--candidates A,B`` restricts the
diagnosis to those effects (a short check).

    python bringup_scripts/bench_diagnose.py [--duration 20] [--workers 0] [--plugin]
        [--candidates friction_band,coulomb_friction]
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))

from hydraulic_sim_pkg.analysis import compare  # noqa: E402
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, diagnose  # noqa: E402
from hydraulic_sim_pkg.analysis.synthetic import measure  # noqa: E402
from hydraulic_sim_pkg.physics.effects import registry  # noqa: E402
from hydraulic_sim_pkg.sim.config import load_config  # noqa: E402
from hydraulic_sim_pkg.sim.runner import run  # noqa: E402

ENGINES = Path(tempfile.gettempdir()) / f"bench_diagnose_engines_{os.getpid()}.txt"


def _counting_run(*args, **kwargs):
    """``run``, and a line per simulation (its effects, its engine) in ``ENGINES``, from
    whichever worker process ran it."""
    res = run(*args, **kwargs)
    why = res.info.get("python_because") or ""
    with open(ENGINES, "a") as f:
        f.write(f"{res.info['engine']}\t{why}\n")
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--plugin", action="store_true",
                    help="the README's friction-band plug-in among the candidates")
    ap.add_argument("--candidates", default="", help="comma-separated effects to try")
    args = ap.parse_args()
    if args.plugin:
        sys.path.insert(0, str(ROOT / "bringup_scripts" / "example_effects"))
        from friction_band import FrictionBand
        registry.available()[FrictionBand.name] = FrictionBand
    compare.run = _counting_run  # the diagnosis simulates through compare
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
    ENGINES.unlink(missing_ok=True)
    cands = tuple(c for c in args.candidates.split(",") if c) or None
    d = diagnose(syn.measured, cfg, DiagnoseOptions(workers=args.workers, candidates=cands))
    wall = time.perf_counter() - t0
    engines = collections.Counter(ENGINES.read_text().splitlines()) if ENGINES.exists() \
        else collections.Counter()
    ENGINES.unlink(missing_ok=True)
    for line, n in sorted(engines.items()):
        engine, why = line.split("\t")
        print(f"simulations in the {engine} loop: {n}" + (f" ({why})" if why else ""))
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
