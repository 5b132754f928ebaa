"""Proposed terms and experiment advice on data from the independent truth generator.

Part 1 (``--propose``): each effect the library lacks (friction_band, threshold_leak,
position_load) hidden in tests/truthgen lumped runs of thesis_ident.yaml (values drawn per
seed), the residual's proposed terms, and the error before / with them against the
no-effect mismatch (a run with nothing hidden, same seed).

Part 2 (``--advise``): look-alike pairs on a reference test: the first effect hidden, both
fitted, the pair's distance on that run, the test run advised, its separation when simulated
with each fitted effect, and the rank of the hidden effect when the advised run (made by the
truth generator with the same hidden values) is diagnosed. ``--reference ident`` (the
default) is the full thesis_ident.yaml run the diagnosis uses, with its measured signals
(P1, P2, rod position, valve command; extend, hold at relief, retract);
``--reference extend_hold`` is the short extend-and-hold run with P1 only.

Part 3 (``--loop``): one run of thesis_ident.yaml with a proposed plug-in (the friction band
and the threshold leak of part 1) as generated, in compiled laws, against the same laws
called as Python hooks every sub-step (the form the generator wrote before): CPU time of
each, their ratio, and the largest difference of p_a.

    nice -n 10 python bringup_scripts/bench_propose.py --propose --seeds 1 2
    nice -n 10 python bringup_scripts/bench_propose.py --advise
    nice -n 10 python bringup_scripts/bench_propose.py --advise --reference extend_hold
    nice -n 10 python bringup_scripts/bench_propose.py --loop
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: look-alike pairs on the full thesis_ident run (hidden, look-alike, hidden values); other
#: pairs are told apart by it: seal-pressure friction from Stribeck (375 noise floors apart),
#: valve dead time from its time constant (301), overlap from dead time (4826), internal
#: from external leakage (622)
IDENT_PAIRS = [
    ("stribeck_friction", "lugre_friction", {}),
    ("viscous_friction", "seal_pressure_friction", {"coefficient": 6000.0}),
    ("sensor_offset", "sensor_gain", {}),
]
#: ... on the extend-and-hold run with P1 only
PAIRS = [
    ("viscous_friction", "seal_pressure_friction", {"coefficient": 6000.0}),
    ("sensor_offset", "seal_pressure_friction", {"offset": 1.0e5}),
    ("external_leakage", "pump_volumetric_efficiency", {"coefficient_a": 3e-12}),
    ("internal_leakage", "external_leakage", {"coefficient": 3e-12}),
    ("valve_time_constant", "valve_dead_time", {"time_constant": 0.05}),
]


def bench_propose(seeds: list[int], work: Path) -> None:
    import json

    from hydraulic_sim_pkg.analysis.propose import propose

    from tests.propose_helpers import baseline, dataset
    from tests.truthgen import make

    print(f"{'hidden':15s} {'seed':>4s} {'truth':44s} {'none':>6s} {'before':>7s} "
          f"{'after':>7s} {'ratio':>6s} {'s':>5s} {'cpu s':>5s}  proposed")
    for seed in seeds:
        none = baseline(dataset(work / f"none{seed}", {}, seed=seed)).metrics["error"]
        for eff in ("friction_band", "threshold_leak", "position_load"):
            ds = make("lumped", effects=(eff,), seed=seed)
            out = work / f"{eff}{seed}"
            ds.write(out)
            from hydraulic_sim_pkg.analysis.measurement import load_measured

            m = load_measured(out / "export.txt", out / "export_map.yaml")
            comp = baseline(m)
            t0, c0 = time.perf_counter(), time.process_time()
            prop = propose(comp, out / "proposed")
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            engines = {t.get("engine") for t in prop.trials}
            after = prop.error_after if prop.error_after is not None else float("nan")
            truth = json.dumps({k: float(f"{v:.4g}") for k, v in ds.hidden[eff].items()})
            print(f"{eff:15s} {seed:4d} {truth:44s} {none:6.1f} {prop.error_before:7.1f} "
                  f"{after:7.1f} {after / none:6.2f} {dt:5.0f} {cpu:5.0f}  "
                  + " | ".join(t.equation() for t in prop.terms)
                  + (f"  [loop: {', '.join(sorted(map(str, engines)))}]" if engines != {None}
                     else ""), flush=True)


def bench_advise(work: Path, reference: str) -> None:
    from hydraulic_sim_pkg.analysis.advise import advise_pair
    from hydraulic_sim_pkg.analysis.identifiability import identifiability

    from tests.propose_helpers import IDENT, dataset, diagnose_pair, extend_hold_config

    if reference == "ident":
        ref_cfg, p1_only, pairs = IDENT, False, IDENT_PAIRS
    else:
        ref_cfg, p1_only, pairs = extend_hold_config(work / "extend_hold.yaml"), True, PAIRS
    print(f"reference run: {ref_cfg.name}{' (P1 only)' if p1_only else ''}")
    print(f"{'hidden':26s} {'look-alike':28s} {'D ref':>7s} {'mismatch':>8s} {'alike':>5s} "
          f"{'advised run':22s} {'sep':>7s} {'rank':>4s} {'s':>4s}")
    for hidden, other, values in pairs:
        t0 = time.perf_counter()
        out = work / f"{reference}-{hidden}-{other}"
        ref = dataset(out / "ref", {hidden: values}, ref_cfg, p1_only=p1_only)
        dg = diagnose_pair(ref, ref_cfg, (hidden, other))
        fits = [(r["effect"], r.get("params_applied", r["params"])) for r in dg.ranking]
        ident = identifiability(dg.baseline, fits)
        pair = next(p for p in ident.pairs if set(p["pair"]) == {hidden, other})
        adv = advise_pair(dg.baseline, pair, out)
        new = dataset(out / "advised", {hidden: values}, Path(adv["config"]), p1_only=p1_only)
        dg2 = diagnose_pair(new, Path(adv["config"]), (hidden, other))
        rank = [r["effect"] for r in dg2.ranking].index(hidden) + 1
        mism = min(pair["errors"])
        print(f"{hidden:26s} {other:28s} {pair['distance']:7.1f} {mism:8.1f} "
              f"{'yes' if pair['indistinguishable'] else 'no':>5s} {adv['recommended']:22s} "
              f"{adv['separation']:7.1f} {rank:4d} {time.perf_counter() - t0:4.0f}", flush=True)


def bench_loop(work: Path) -> None:
    import numpy as np
    from hydraulic_sim_pkg.analysis.propose import Term, write_plugin
    from hydraulic_sim_pkg.physics.effects import registry
    from hydraulic_sim_pkg.physics.layout import pack, param_layout
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    from tests.propose_helpers import IDENT

    cases = {"band": [Term("force", "band_friction", 1531.0, {"x1": 0.175, "x2": 0.252})],
             "leak": [Term("flow_a", "threshold_leak", 4.111e-11, {"p0": 104e5})]}
    cfg = load_config(IDENT)
    print(f"{'plug-in':8s} {'compiled s':>10s} {'hooks s':>8s} {'ratio':>7s} {'max dp_a Pa':>11s}")
    with registry.scope():
        for case, terms in cases.items():
            name = f"proposed_bench_{case}"
            cls = registry.load_file(write_plugin(terms, work / f"{name}.py", name, "bench"))
            row = param_layout("Row", cls.Params)
            law_f = getattr(cls, "force_law", None)
            law_a = getattr(cls, "leak_a_law", None)

            class Hooks(cls):  # the same laws as Python hooks (the Python loop)
                force_law = leak_a_law = None

                def __init__(self, params, _r=row, **kw):
                    super().__init__(params, **kw)
                    self.row = pack(_r, params)

                def force(self, x, v, pa, pb, _f=law_f):
                    return _f(self.row, None, x, v, pa, pb) if _f else 0.0

                def leakage(self, x, pa, pb, _f=law_a):
                    return (_f(self.row, None, x, 0.0, pa, pb) if _f else 0.0), 0.0

            Hooks.name = f"{name}_hooks"
            registry.register(Hooks)
            times, results = [], []
            for eff in (name, Hooks.name):
                c = cfg.with_effect(eff, True)
                if eff == name:
                    run(c)  # compiles the laws
                c0 = time.process_time()
                results.append(run(c))
                times.append(time.process_time() - c0)
            assert [r.info["engine"] for r in results] == ["compiled", "python"]
            dp = float(np.max(np.abs(results[0].signals["cylinder.p_a"]
                                     - results[1].signals["cylinder.p_a"])))
            print(f"{case:8s} {times[0]:10.3f} {times[1]:8.1f} {times[1] / times[0]:7.0f} "
                  f"{dp:11.3g}", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--propose", action="store_true")
    ap.add_argument("--advise", action="store_true")
    ap.add_argument("--loop", action="store_true", help="part 3 only (module doc)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--reference", choices=("ident", "extend_hold"), default="ident",
                    help="the reference run of --advise (module doc)")
    ap.add_argument("--work", help="directory for the data (default: a temporary one)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(args.work or tmp)
        work.mkdir(parents=True, exist_ok=True)
        if args.loop:
            bench_loop(work)
            return 0
        if args.propose or not args.advise:
            bench_propose(args.seeds, work)
        if args.advise or not args.propose:
            bench_advise(work, args.reference)
    return 0


if __name__ == "__main__":
    sys.exit(main())
