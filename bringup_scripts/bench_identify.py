#!/usr/bin/env python3
"""Identification rates: hide each registered effect in turn (random plausible parameters,
transducer noise and quantisation, a logger start offset), diagnose, and print where the
hidden effect ranks, the error after fitting it, and the time per case.

    python bringup_scripts/bench_identify.py [--seeds 1] [--effects E ...] [--json FILE]
        [--truth-step 1e-4 --model-step 1e-4]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))

from hydraulic_sim_pkg.analysis.identify import hideable, run_case  # noqa: E402
from hydraulic_sim_pkg.sim.config import load_config  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "hydraulic_sim_pkg/config/thesis_ident.yaml"))
    ap.add_argument("--seeds", type=int, default=1, help="random draws per effect")
    ap.add_argument("--effects", nargs="+", help="only these (default: every hideable one)")
    ap.add_argument("--json", help="write the cases to this file")
    ap.add_argument("--truth-step", type=float, metavar="S",
                    help="make the data with this exchange step (a finer one than the "
                    "model's puts the model's discretisation into the data, as a real rig "
                    "would)")
    ap.add_argument("--model-step", type=float, metavar="S",
                    help="diagnose with this exchange step (default: the config's)")
    args = ap.parse_args()
    cfg = load_config(args.config, [f"exchange_step={args.model_step}"]
                      if args.model_step else None)
    truth = load_config(args.config, [f"exchange_step={args.truth_step}"]) \
        if args.truth_step else None
    effects = args.effects or hideable(cfg)
    cases = []
    t0 = time.perf_counter()
    print(f"{'hidden':28s} {'seed':>4s} {'rank':>4s} {'verdict':17s} {'before':>9s} "
          f"{'held-out':>8s} {'applied':>8s} {'s':>6s}  leader")
    for seed in range(1, args.seeds + 1):
        for eff in [*effects, None]:
            c = run_case(cfg, eff, seed * 101 + 7, truth=truth)
            cases.append(c)
            print(f"{eff or '(none)':28s} {seed:4d} {c.rank or '-':>4} {c.verdict:17s} "
                  f"{c.error_before:9.3g} {c.error_after or float('nan'):8.3g} "
                  f"{c.error_applied or float('nan'):8.3g} "
                  f"{c.seconds:6.1f}  {c.leader}", flush=True)
    hidden = [c for c in cases if c.hidden]
    first = sum(c.rank == 1 for c in hidden)
    top3 = sum(c.rank is not None and c.rank <= 3 for c in hidden)
    fell = sum(c.rank == 1 and c.error_applied is not None and c.error_applied <= 1.5
               for c in hidden)
    none = [c for c in cases if not c.hidden]
    print(f"\nranked first: {first}/{len(hidden)} ({100 * first / len(hidden):.0f} %), "
          f"top three: {top3}/{len(hidden)}, error within 1.5 noise floors once applied: "
          f"{fell}/{len(hidden)}; no hidden effect reported adequate: "
          f"{sum(c.verdict == 'adequate' for c in none)}/{len(none)}; "
          f"{time.perf_counter() - t0:.0f} s in all, "
          f"{sum(c.seconds for c in cases) / len(cases):.1f} s per case")
    if args.json:
        Path(args.json).write_text(json.dumps([c.__dict__ for c in cases], indent=1,
                                              default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
