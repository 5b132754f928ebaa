#!/usr/bin/env python3
"""Identification rates: hide effects (random plausible values, transducer noise and
quantisation, a logger start offset), diagnose, and print per case where the hidden effect
ranks, the top three, the verdict, fitted against hidden values, the noise floors and the
time; then the figures of issue 9's "Done when".

    python bringup_scripts/bench_identify.py [--truth own|lumped|moc|moc-nofriction|pi]
        [--seeds 1] [--effects E ...] [--pairs A+B ...] [--random-pairs N]
        [--not-in-library [E ...]] [--no-none] [--analog-command] [--json FILE]
        [--truth-step 1e-4 --model-step 1e-4] [--geometry known|unknown|default]
        [--hidden EFFECT.PARAM=VALUE ...] [--option NAME=VALUE ...]

--truth own (default) hides the effects in the project's own model; lumped, moc,
moc-nofriction and pi use the independent truth generator of the tests (tests/truthgen: other
model forms, so the data carry model-form mismatch as a real rig's do). Every run ends with
the no-effect case (nothing hidden: the diagnosis must claim nothing) unless --no-none.

Ranks: "rank" is the hidden effect's place in the ranking the diagnosis reports. On --truth
moc the data always carry the hoses' wall friction; a model without `line_friction` selects
it, and the diagnosis reports it apart as model form (``Diagnosis.model_form``: a structural
effect, not a missing one) and ranks the missing effects as screened on top of it; the case
line then shows "model form: line_friction", and after "|" the hidden effect's place in the
first ranking (every candidate alone against the baseline, where line_friction leads). A hidden
effect of the generator that more than one library effect names is found by either
(entrained_air: the generator's air sits in the chambers only, so the library's
entrained_air or chamber_air); the case line says which ("as chamber_air").

The telescopic coupling's stage geometry (areas and strokes; the generator draws it with the
other values): ``--geometry known`` (default) gives the diagnosis' config the hidden
geometry, as a user who reads it off the cylinder's drawing would; ``unknown`` marks it
unknown (fitted from the library's default geometry); ``default`` leaves the library's
default geometry in the config (a drawing that does not match the cylinder: the contact
position and K_r then absorb the difference). ``--hidden`` fixes a hidden value instead
of drawing it, e.g. ``--hidden 'telescopic_coupling.stage_areas=[8e-3, 3e-3, 1.5e-3]'``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))
sys.path.insert(0, str(ROOT))

from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions  # noqa: E402
from hydraulic_sim_pkg.analysis.identify import hideable, run_case, summary  # noqa: E402
from hydraulic_sim_pkg.sim.config import load_config  # noqa: E402

GEN_TRUTHS = ("lumped", "moc", "moc-nofriction", "pi")


def _fmt_fit(case) -> str:
    parts = []
    for name, values in case.fitted.items():  # (a selected effect's from the joint fit)
        for p, (hid, fit) in values.items():
            if isinstance(hid, int | float) and isinstance(fit, int | float):
                who = f"{name}." if len(case.fitted) > 1 else ""
                parts.append(f"{who}{p} {fit:.3g}/{hid:.3g}")
    return ", ".join(parts) or "-"


def _fmt_noise(case) -> str:
    out = []
    for name, sigma in case.noise_floor.items():
        unit, scale = ("bar", 1e-5) if "port" in name else ("mm", 1e3)
        out.append(f"{name.split('/')[-1]} {sigma * scale:.3g} {unit}")
    return ", ".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "hydraulic_sim_pkg/config/thesis_ident.yaml"))
    ap.add_argument("--truth", choices=("own", *GEN_TRUTHS), default="own",
                    help="where the data come from (default: own, the project's model)")
    ap.add_argument("--seeds", type=int, default=1, help="random draws per effect")
    ap.add_argument("--first-seed", type=int, default=1,
                    help="number of the first draw (to add draws to an earlier run)")
    ap.add_argument("--effects", nargs="*", help="only these (default: every hideable one; "
                    "none after the flag: no single-effect cases)")
    ap.add_argument("--pairs", nargs="+", default=[], metavar="A+B",
                    help="also hide these pairs of effects together")
    ap.add_argument("--random-pairs", type=int, default=0, metavar="N",
                    help="also N random pairs of the effects (per seed)")
    ap.add_argument("--not-in-library", nargs="*", metavar="E",
                    help="also hide effects the library lacks (generator truths; no names: "
                    "friction_band, threshold_leak, position_load)")
    ap.add_argument("--no-none", action="store_true", help="skip the no-effect case")
    ap.add_argument("--analog-command", action="store_true",
                    help="log the command through a noisy analogue input (generator truths)")
    ap.add_argument("--keep", metavar="DIR", help="keep the generated files here")
    ap.add_argument("--json", help="write the cases and the summary to this file")
    ap.add_argument("--truth-step", type=float, metavar="S",
                    help="own truth: make the data with this exchange step (a finer one than "
                    "the model's puts the model's discretisation into the data); generator "
                    "truths: their integration step (default 2e-5 s, and 5e-6 s for runs with "
                    "the telescopic coupling hidden: a rod that nearly stalls against a large "
                    "stage is not converged at 2e-5 s, see tests/truthgen/README.md)")
    ap.add_argument("--model-step", type=float, metavar="S",
                    help="diagnose with this exchange step (default: the config's)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a value of the diagnosis' config (repeatable), e.g. "
                    "'effects.telescopic_coupling.unknown=[stage_areas, stage_strokes]' to "
                    "fit the stage geometry too")
    ap.add_argument("--geometry", choices=("known", "unknown", "default"), default="known",
                    help="the telescopic stage geometry in the diagnosis' config: the hidden "
                    "one (default), marked unknown, or the library's default")
    ap.add_argument("--hidden", action="append", default=[], metavar="EFFECT.PARAM=VALUE",
                    help="a hidden value instead of the draw (YAML value; repeatable)")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a DiagnoseOptions field (YAML value; repeatable), e.g. swap=0 to "
                    "run without the forward selection's exchange step")
    args = ap.parse_args()
    fixed: dict[str, dict] = {}
    for item in args.hidden:
        key, sep, value = item.partition("=")
        effect, _, param = key.partition(".")
        if not sep or not param:
            ap.error(f"--hidden {item!r}: give EFFECT.PARAM=VALUE")
        v = yaml.safe_load(value)
        fixed.setdefault(effect, {})[param] = tuple(v) if isinstance(v, list) else v
    options: dict = {}
    for item in args.option:
        name, sep, value = item.partition("=")
        if not sep or name not in DiagnoseOptions.__dataclass_fields__:
            ap.error(f"--option {item!r}: give NAME=VALUE of a DiagnoseOptions field")
        options[name] = yaml.safe_load(value)
    geometry = ("stage_areas", "stage_strokes")
    if any(item.startswith("effects.telescopic_coupling.unknown") for item in args.set):
        args.geometry = "unknown"  # (as --geometry unknown, with the given list)
    elif args.geometry == "unknown":
        args.set.append(f"effects.telescopic_coupling.unknown=[{', '.join(geometry)}]")
    known_params = {"telescopic_coupling": geometry} if args.geometry == "known" else None
    cfg = load_config(args.config, [*([f"exchange_step={args.model_step}"]
                                      if args.model_step else []), *args.set] or None)
    if args.truth == "own":
        if args.not_in_library is not None or args.analog_command:
            ap.error("--not-in-library and --analog-command need a generator truth")
        truth = load_config(args.config, [f"exchange_step={args.truth_step}"]) \
            if args.truth_step else None
        pool = hideable(cfg)
        effects = pool if args.effects is None else args.effects
        outside: list[str] = []
    else:
        from tests.truthgen.hidden import NOT_IN_LIBRARY, effect_names
        from tests.truthgen.source import TruthGenerator

        truth = TruthGenerator(args.truth, analog_command=args.analog_command, keep=args.keep,
                               config=args.config, **({"dt": args.truth_step}
                                                      if args.truth_step else
                                                      {"contact_dt": 5.0e-6}))
        known = set(effect_names())
        pool = [e for e in hideable(cfg) if e in known]
        effects = pool if args.effects is None else args.effects
        missing = [e for e in effects if e not in known]
        if missing:
            ap.error(f"the truth generator has no {', '.join(missing)}")
        outside = [] if args.not_in_library is None else (args.not_in_library
                                                          or list(NOT_IN_LIBRARY))
    cases = []
    t0 = time.perf_counter()
    print(f"truth: {args.truth}{' (analogue command)' if args.analog_command else ''}; "
          f"model: {Path(args.config).name}, step {cfg.get('exchange_step')} s; telescopic "
          f"geometry {args.geometry}", flush=True)
    print(f"{'hidden':34s} {'seed':>4s} {'rank':>5s} {'verdict':16s} {'before':>8s} "
          f"{'held-out':>8s} {'applied':>8s} {'s':>6s}  top three | fitted/hidden | noise")
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        rng = np.random.default_rng(seed)
        pairs = list(args.pairs)
        drawn_from = effects or pool  # (``--effects`` with no names: from every hideable one)
        for _ in range(args.random_pairs if len(drawn_from) >= 2 else 0):
            a, b = rng.choice(len(drawn_from), 2, replace=False)
            pairs.append(f"{drawn_from[a]}+{drawn_from[b]}")
        for hidden in [*effects, *pairs, *outside, None]:
            if hidden is None and args.no_none:
                continue
            c = run_case(cfg, hidden, seed * 101 + 7, DiagnoseOptions(**options), truth=truth,
                         known=known_params, fixed=fixed, own_streams=True)
            cases.append(c)
            rank = "/".join(str(r or "-") for r in c.ranks.values()) or "-"
            if c.beside:
                rank += f"|{c.rank_first_round or '-'}"
            alias = [f"as {f}" for n, f in c.found_as.items() if f and f != n]
            print(f"{hidden or '(none)':34s} {seed:4d} {rank:>5s} {c.verdict:16s} "
                  f"{c.error_before:8.3g} {c.error_after or float('nan'):8.3g} "
                  f"{c.error_applied or float('nan'):8.3g} {c.seconds:6.1f}  "
                  f"{', '.join(c.top3)} | selected: {'+'.join(c.selected) or '-'}"
                  f"{' (model form: ' + '+'.join(c.beside) + ')' if c.beside else ''}"
                  f"{' (' + ', '.join(alias) + ')' if alias else ''} | "
                  f"{_fmt_fit(c)} | {_fmt_noise(c)}", flush=True)
    s = summary(cases)
    print(f"\nhidden effect first: {s['hidden_first_percent']} % of {s['single']}, top three: "
          f"{s['top3_percent']} %, 'explained' for {s['explained_of_correct_leaders_percent']} "
          f"% of the correct leaders")
    print(f"hidden effect first in the first ranking (each candidate alone against the "
          f"baseline): {s['hidden_first_in_first_round_percent']} %")
    print(f"hidden effect selected: {s['hidden_selected_percent']} %, and nothing else: "
          f"{s['selected_only_hidden_percent']} %")
    print(f"no-effect runs: {s['no_effect_runs']}, claiming an effect: {s['no_effect_claims']} "
          f"(naming model form: {s['no_effect_model_form']}), "
          f"their mismatch: {s['no_effect_error_noise_floors']} noise floors")
    if s["not_in_library_runs"]:
        print(f"not in library: {s['not_in_library_said']} of {s['not_in_library_runs']} said so "
              "(or partly explained with model form alone selected, on moc)")
    if s["pairs"]:
        print(f"pairs with both named: {s['pairs_named_both_percent']} % of {s['pairs']}")
    print(f"{time.perf_counter() - t0:.0f} s in all, median "
          f"{s['median_seconds'] or float('nan'):.1f} s per diagnosis (making the run: "
          f"{s['median_made_seconds'] or float('nan'):.1f} s more)")
    if args.json:
        Path(args.json).write_text(json.dumps({"summary": s, "truth": args.truth,
                                               "geometry": args.geometry,
                                               "cases": [c.__dict__ for c in cases]},
                                              indent=1, default=_jsonable))
    return 0


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | np.ndarray):
        return list(value)
    return str(value)


if __name__ == "__main__":
    sys.exit(main())
