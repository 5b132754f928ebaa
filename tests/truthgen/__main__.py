"""Command line: ``python -m tests.truthgen make|effects ...`` (run from the repository root).

    python -m tests.truthgen effects
    python -m tests.truthgen make --truth lumped --effect internal_leakage --seed 3 --out DIR
    python -m tests.truthgen make --truth moc --effect sensor_gain \
        --set sensor_gain.gain_error=0.04 \
        --effect valve_dead_time --analog-command --out DIR
"""

from __future__ import annotations

import argparse
import json
import sys

from . import TRUTHS, effect_names, make
from .hidden import DEFAULTS, NOT_IN_LIBRARY, RANGES


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return float(text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.truthgen", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("effects", help="list the hideable effects, their defaults and ranges")
    mk = sub.add_parser("make", help="make a dataset (export, channel map, truth.json)")
    mk.add_argument("--truth", choices=TRUTHS, default="lumped", help="model form")
    mk.add_argument("--effect", action="append", default=[], metavar="NAME",
                    help="hide this effect, values drawn from --seed (repeat for two)")
    mk.add_argument("--set", action="append", default=[], metavar="EFFECT.PARAM=VALUE",
                    help="fix a hidden value (SI; tuples as JSON lists)")
    mk.add_argument("--seed", type=int, default=0, help="draws, noise and logger start")
    mk.add_argument("--offset", type=float, help="logger start after t = 0 [s] (default: "
                    "drawn in 0.05-0.25 s)")
    mk.add_argument("--analog-command", action="store_true",
                    help="log the command through a noisy 12-bit analogue input")
    mk.add_argument("--config", help="rig YAML (default: thesis_ident.yaml)")
    mk.add_argument("--dt", type=float, help="truth step [s] (default 2e-5; pi: 5e-5)")
    mk.add_argument("--rate", type=float, default=1e4, help="logger rate [Hz] (default 1e4)")
    mk.add_argument("--name", default="export", help="file stem (default: export)")
    mk.add_argument("--out", required=True, help="output directory")
    args = ap.parse_args(argv)
    if args.cmd == "effects":
        for name in effect_names():
            tag = "  (not in the library)" if name in NOT_IN_LIBRARY else ""
            print(f"{name}{tag}")
            for p, d in DEFAULTS[name].items():
                r = RANGES.get(name, {}).get(p)
                span = f"  drawn {'+-' if r[2] else ''}{r[0]:g} .. {r[1]:g}" if r else ""
                print(f"    {p} = {d}{span}")
        return 0
    fixed: dict[str, dict] = {}
    for item in args.set:
        key, _, val = item.partition("=")
        eff, _, par = key.partition(".")
        if not (eff and par and val):
            ap.error(f"--set {item!r}: expected EFFECT.PARAM=VALUE")
        fixed.setdefault(eff, {})[par] = _value(val)
    for eff in fixed:
        if eff not in args.effect:
            args.effect.append(eff)
    for eff in args.effect:
        if eff not in DEFAULTS:
            ap.error(f"unknown effect {eff!r}; known: {', '.join(effect_names())}")
    ds = make(args.truth, fixed, seed=args.seed, effects=tuple(args.effect), offset=args.offset,
              analog_command=args.analog_command, config=args.config, dt=args.dt,
              rate=args.rate)
    paths = ds.write(args.out, args.name)
    print(json.dumps({"hidden": ds.hidden, "offset_s": ds.recording.offset,
                      "truth_seconds": round(ds.trace.seconds, 2),
                      **{k: str(v) for k, v in paths.items()}}, indent=1, default=list))
    return 0


if __name__ == "__main__":
    sys.exit(main())
