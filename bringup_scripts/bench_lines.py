#!/usr/bin/env python3
"""The lines' share of the model error: compare a model against data that the same rig made
at a finer step (the logger start off the model's grid), with the hose delays rounded to
whole exchange steps (the former lines) or interpolated (fractional, the default), and with
or without hose friction on either side.

    python bringup_scripts/bench_lines.py [--truth-step 1e-4] [--steps 1e-3 5e-4] [--seeds 2]

Prints, per case, compare's ``error`` (RMS residual in noise floors, all channels) and
``numerical_error`` (how far the model moves with a finer step), and the time per case.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))

import numpy as np  # noqa: E402
from hydraulic_sim_pkg.analysis.compare import compare  # noqa: E402
from hydraulic_sim_pkg.analysis.identify import CHANNELS  # noqa: E402
from hydraulic_sim_pkg.analysis.synthetic import measure  # noqa: E402
from hydraulic_sim_pkg.sim.config import load_config  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "hydraulic_sim_pkg/config/thesis_ident.yaml"))
    ap.add_argument("--truth-step", type=float, default=1e-4)
    ap.add_argument("--steps", type=float, nargs="+", default=[1e-3, 5e-4])
    ap.add_argument("--seeds", type=int, default=2, help="logger offsets / noise seeds")
    ap.add_argument("--friction", action="store_true",
                    help="also the cases with hose friction (line_friction) in the data")
    args = ap.parse_args()
    truths = [False, True] if args.friction else [False]
    print(f"{'truth':14s} {'model step':>10s} {'delays':10s} {'model':14s} {'error':>8s} "
          f"{'numerical':>9s} {'s':>5s}")
    for truth_fric in truths:
        over = [f"exchange_step={args.truth_step}"]
        if truth_fric:
            over.append("line_friction.enabled=true")
        truth = load_config(args.config, over)
        data = []
        for seed in range(1, args.seeds + 1):
            rng = np.random.default_rng(seed * 101 + 7)
            data.append(measure(truth, {}, offset=float(rng.uniform(0.05, 0.25)), seed=seed,
                                channels=CHANNELS).measured)
        for h in args.steps:
            for fractional in (False, True):
                for model_fric in sorted({False, truth_fric}):
                    over = [f"exchange_step={h}", f"fractional_delays={str(fractional).lower()}"]
                    if model_fric:
                        over.append("line_friction.enabled=true")
                    cfg = load_config(args.config, over)
                    t0 = time.perf_counter()
                    errs, nums = [], []
                    for measured in data:
                        m = compare(measured, cfg).metrics
                        errs.append(m["error"])
                        nums.append(m.get("numerical_error") or float("nan"))
                    dt = (time.perf_counter() - t0) / len(data)
                    print(f"{'friction' if truth_fric else 'lossless':14s} {h:10.2g} "
                          f"{'fractional' if fractional else 'rounded':10s} "
                          f"{'friction' if model_fric else 'lossless':14s} "
                          f"{np.mean(errs):8.3g} {np.mean(nums):9.3g} {dt:5.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
