#!/usr/bin/env python3
"""CPU seconds of one diagnosis with every candidate, per case, and what it found.

The cases are logger exports of the independent truth generator (``tests/truthgen``, as
``bench_identify.py --truth lumped`` (or ``--truth moc``) makes them: 8 s runs of
thesis_ident, case seed ``seed * 101 + 7``, the hidden values drawn as there); they are
made once into ``--dir`` and reused, so that two source trees can be timed on the same files
side by side.

For each case it prints the CPU seconds of the diagnosis (this process and its worker
processes, user + sys, and the two apart: on a shared machine the wall time says more about
the other jobs; the 1-minute load average beside it), the wall seconds, the simulations run,
the verdict and the top three; ``--json`` writes every case's figures and a fingerprint of
its results (ranking, fitted and applied values, the selection's steps, the verdict) and
``--against FILE`` compares the fingerprints with an earlier run's (the same results, to a
relative 1e-9, or the differences).

    python bringup_scripts/bench_diagnose_time.py [--dir /tmp/diag_cases] [--step 1e-3]
        [--truth lumped|moc]
        [--effects sensor_gain internal_leakage ...] [--seed 1] [--workers 0]
        [--json out.json] [--against before.json] [--root OTHER_TREE]

``--root`` imports the package from another checkout of the project (its
``hydraulic_sim_pkg``), for a before/after comparison in one run of this script.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["sensor_gain", "internal_leakage", "valve_dead_time", "telescopic_coupling", "none"]


def _cpu_split() -> tuple[float, float]:
    """CPU seconds (user + sys) of this process and of its finished worker processes (a
    pool's workers count once it is shut down, as the diagnosis does at its end)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, ch.ru_utime + ch.ru_stime


def _cpu() -> float:
    return sum(_cpu_split())


def _load() -> float:
    """The 1-minute load average (the other jobs beside the measured one)."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def _make(directory: Path, effect: str, seed: int, truth: str = "lumped") -> str:
    """The case's export (made unless it is there): its stem."""
    case_seed = seed * 101 + 7
    stem = f"{truth}_{effect}_{case_seed}"
    if not (directory / f"{stem}.txt").is_file():
        import numpy as np

        from tests.truthgen.source import TruthGenerator

        # (bench_identify's: the telescopic coupling's runs at 5e-6 s)
        gen = TruthGenerator(truth, keep=directory, contact_dt=5e-6)
        names = [] if effect == "none" else effect.split("+")
        rng = np.random.default_rng(case_seed)  # as identify.run_case draws
        drawn = {n: gen.draw(n, rng) for n in names}
        offset = float(rng.uniform(0.05, 0.25))
        gen.measure(drawn, case_seed, offset)
    return stem


def fingerprint(diag) -> dict:
    """What a diagnosis found, for comparing two runs."""
    def row(r: dict) -> dict:
        keys = ("effect", "params", "params_applied", "command_shift_s",
                "command_shift_applied_s", "error_after", "error_after_applied",
                "part_score", "at_bound")
        return {k: r[k] for k in keys if k in r}
    return {"verdict": diag.verdict, "summary": diag.summary,
            "selected": diag.selected, "ranking": [row(r) for r in diag.ranking],
            "steps": [{k: s[k] for k in ("effects", "part_score", "part_score_upper",
                                         "gain", "gain_lower", "significant")}
                      for s in diag.steps],
            "lookalikes": [a["effect"] for a in diag.lookalikes]}


def differences(a, b, path: str = "", rel: float = 1e-9) -> list[str]:
    """Where two fingerprints differ (numbers beyond ``rel``)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}.{k}: only in one" for k in set(a) ^ set(b)]
        for k in a.keys() & b.keys():
            out += differences(a[k], b[k], f"{path}.{k}", rel)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} against {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in differences(x, y, f"{path}[{i}]", rel)]
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        if a == b or (math.isfinite(a) and abs(a - b) <= rel * max(abs(a), abs(b))):
            return []
        return [f"{path}: {a!r} against {b!r}"]
    return [] if a == b else [f"{path}: {a!r} against {b!r}"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dir", default="/tmp/diag_cases", help="the case files (made if missing)")
    ap.add_argument("--effects", nargs="+", default=DEFAULT, help="hidden effects ('none')")
    ap.add_argument("--truth", default="lumped", choices=("lumped", "moc", "moc-nofriction"),
                    help="the truth generator's form")
    ap.add_argument("--seed", type=int, default=1, help="as bench_identify's --first-seed")
    ap.add_argument("--step", type=float, default=None, help="the model's exchange step")
    ap.add_argument("--workers", type=int, default=0, help="processes (0: one per core)")
    ap.add_argument("--root", default=str(ROOT), help="the project tree to time")
    ap.add_argument("--json", help="write the figures and fingerprints here")
    ap.add_argument("--against", help="compare the fingerprints with this earlier --json")
    args = ap.parse_args()
    root = Path(args.root).resolve()
    sys.path.insert(0, str(ROOT))  # tests.truthgen: from this tree (it makes the files)
    sys.path.insert(0, str(root / "hydraulic_sim_pkg"))
    import numpy as np
    from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, diagnose
    from hydraulic_sim_pkg.analysis.measurement import from_hydac
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    directory = Path(args.dir)
    directory.mkdir(parents=True, exist_ok=True)
    stems = [_make(directory, e, args.seed, args.truth) for e in args.effects]
    overrides = [f"exchange_step={args.step}"] if args.step else None
    cfg = load_config(root / "hydraulic_sim_pkg/config/thesis_ident.yaml", overrides)
    c0, w0 = _cpu(), time.perf_counter()
    import scipy.stats  # noqa: F401  (the diagnosis' Latin hypercube; once per process)

    run(cfg, 0.1)  # the compiled loop loaded from numba's cache
    print(f"tree {root}; step {cfg.get('exchange_step')} s; start-up (scipy.stats, loop "
          f"cache) {_cpu() - c0:.2f} s CPU, {time.perf_counter() - w0:.2f} s wall", flush=True)
    print(f"{'case':40s} {'CPU s':>7s} {'wall s':>7s} {'sims':>6s}  verdict | top three | "
          "load (1 min) at the end")
    before = json.loads(Path(args.against).read_text()) if args.against else None
    cases = []
    for stem in stems:
        measured = from_hydac(directory / f"{stem}.txt", directory / f"{stem}_map.yaml")
        (p0, k0), w0 = _cpu_split(), time.perf_counter()
        diag = diagnose(measured, cfg, DiagnoseOptions(workers=args.workers))
        (p1, k1), wall = _cpu_split(), time.perf_counter() - w0
        cpu = (p1 - p0) + (k1 - k0)
        fp = fingerprint(diag)
        sims = diag.timings.get("simulations")
        case = {"case": stem, "cpu_s": round(cpu, 2), "wall_s": round(wall, 2),
                "cpu_parent_s": round(p1 - p0, 2), "cpu_workers_s": round(k1 - k0, 2),
                "load": _load(), "simulations": sims, "fingerprint": fp}
        cases.append(case)
        top = ", ".join(r["effect"] for r in diag.ranking[:3])
        note = ""
        if before is not None:
            old = next((c for c in before["cases"] if c["case"] == stem), None)
            diff = differences(old["fingerprint"], fp) if old else ["no such case before"]
            note = (f" | before {old['cpu_s']:.1f} s CPU, {old['simulations']} sims; "
                    if old else " | ") + ("same results" if not diff else
                                          f"{len(diff)} differences: {'; '.join(diff[:4])}")
        print(f"{stem:40s} {cpu:7.1f} {wall:7.1f} {sims:6d}  {diag.verdict} | {top}{note} "
              f"| parent {p1 - p0:.1f} s, workers {k1 - k0:.1f} s | load {case['load']:.1f}",
              flush=True)
    cpus = sorted(c["cpu_s"] for c in cases)
    median = float(np.median(cpus))
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() \
        else []
    print(f"median {median:.1f} s CPU per diagnosis over {len(cases)} cases "
          f"(load average {' '.join(load)})")
    if args.json:
        Path(args.json).write_text(json.dumps({"root": str(root), "step": cfg.get(
            "exchange_step"), "median_cpu_s": median, "cases": cases}, indent=1,
            default=lambda v: v.item() if hasattr(v, "item") else str(v)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
