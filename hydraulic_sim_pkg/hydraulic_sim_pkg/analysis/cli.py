"""``hydrig compare``, ``hydrig diagnose``, ``hydrig report``, ``hydrig example``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

# the model, numpy and the ledger load when a command runs, not for --help

_MEASURED_HELP = "measured run: a HYDAC logger export (CSV/TXT) or a rosbag2 directory"


def _common(p: argparse.ArgumentParser, config_required: bool = True) -> None:
    p.add_argument("--measured", required=True, metavar="FILE_OR_BAG", help=_MEASURED_HELP)
    p.add_argument("--config", required=config_required, help="rig YAML of the model" + (
        "" if config_required else " (re-simulated; with --model, beside the recorded run)"))
    p.add_argument("--map", metavar="MAP", help="channel map YAML for a logger file "
                   "(default: the reference rig's)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE", help="override a config value (repeatable)")
    p.add_argument("--out", metavar="DIR", default="out/compare",
                   help="where comparisons, the diagnosis and the ledger go (default: %(default)s)")
    p.add_argument("--rate", type=float, default=1000.0, help="comparison grid [Hz]")
    p.add_argument("--command-shift", type=float, default=0.0, metavar="S",
                   help="move the replayed command's change points by S seconds, within one "
                   "logger sample (<= 0; diagnose fits it and reports command_shift_s)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def register(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser(
        "compare", help="compare the model with a measured run",
        description="Replay the measured valve command into the model, align the time axes, "
        "and report per signal RMSE, NRMSE, fit %, R^2, maximum error, timing figures, the "
        "error per phase, and the failure windows with their signatures. With --model BAG "
        "the model's run is the one the node graph recorded (no --config needed): its topics "
        "are mapped to the logger's channels (the channel map's 'topics' column), the two "
        "time bases aligned (offset and clock drift found and reported), then compared the "
        "same way; --model with --config puts the recorded and the re-simulated run side by "
        "side in one report.",
        epilog="examples:\n  hydrig compare --measured bags/thesis_hidden_coupling.csv "
        "--map bags/thesis_hidden_coupling_map.yaml "
        "--config hydraulic_sim_pkg/config/thesis_rig.yaml\n"
        "  run_rig.sh hydraulic_sim_pkg/config/thesis_rig.yaml --record out/run1\n"
        "  hydrig compare --model out/run1 --measured bags/thesis_hidden_coupling.csv "
        "--map bags/thesis_hidden_coupling_map.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(c, config_required=False)
    c.add_argument("--model", metavar="BAG", help="the model's run as the node graph "
                   "recorded it (a rosbag2), instead of or beside re-simulating --config")
    c.add_argument("--time-offset", type=float, metavar="S", help="with --model: the model "
                   "time of the logger's first sample, when a common event gives it (default: "
                   "from the clocks or by cross-correlation); refined within a few samples")
    c.add_argument("--no-drift", action="store_true", help="with --model: do not fit a "
                   "clock drift between the bag and the logger")
    c.add_argument("--label", help="name of this model version in the report")
    c.set_defaults(func=cmd_compare)
    d = sub.add_parser(
        "diagnose", help="find which physical effect the model is missing",
        description="Fit every registered effect that the config does not enable (bounded "
        "least squares on the simulation), rank them by the error each removes on held-out "
        "data, and say which one is missing, or that none in the library explains the error. "
        "Candidates are fitted in parallel across the cores.",
        epilog="example:\n  hydrig diagnose --measured bags/thesis_hidden_coupling.csv "
        "--map bags/thesis_hidden_coupling_map.yaml \\\n      "
        "--config hydraulic_sim_pkg/config/thesis_rig.yaml --apply\n\n"
        "verdicts: adequate; explained (with the structural mismatch left); partly "
        "explained;\n  no effect found (what is left is line transients or numerical); "
        "not in library\n  (a structural effect, the hoses' wall friction, is reported apart as "
        "'model form';\n  the ranking is then of the missing effects fitted on top of it)"
        "\n\nafter 'not in library' or 'partly explained' (or with --propose): "
        "the terms fitted to the\n  residual force/flow, written as a plug-in effect file; "
        "with --advise: the\n  candidates this run cannot tell apart and the test run that "
        "would (README,\n  'Beyond the library')",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(d)
    d.add_argument("--apply", action="store_true", help="write a new config with the leading "
                   "effect enabled at its fitted values, and compare it")
    d.add_argument("--candidates", nargs="+", metavar="EFFECT", help="only these effects")
    d.add_argument("--propose", action="store_true", help="fit the residual force and flows "
                   "with a sparse set of basis terms and write them as a plug-in effect file "
                   "(done anyway when the verdict is 'not in library' or 'partly explained', "
                   "unless --no-propose)")
    d.add_argument("--no-propose", action="store_true", help="never fit proposed terms")
    d.add_argument("--advise", action="store_true", help="say which leading candidates this "
                   "run cannot tell apart, and which test run would (simulated)")
    d.add_argument("--workers", type=int, default=0, help="processes (default: one per core)")
    d.add_argument("--block", type=float, default=0.5, metavar="S", help="length of the "
                   "alternate fit / held-out blocks (default 0.5 s; a short run needs short "
                   "blocks: seed 003's 0.17 s stroke takes 0.02)")
    d.add_argument("--event-window", type=float, default=0.4, metavar="S", help="the line "
                   "transients after a valve switching or an end stop (default 0.4 s)")
    d.add_argument("--quiet", action="store_true", help="no progress on stderr")
    d.set_defaults(func=cmd_diagnose)
    r = sub.add_parser("report", help="write the HTML report of a compare/diagnose directory",
                       description="One self-contained HTML file: measured against model with "
                       "the failure windows shaded, residuals, the candidate ranking, and the "
                       "error across model versions.")
    r.add_argument("dir", nargs="?", default="out/compare", help="the --out of compare/diagnose")
    r.add_argument("--output", help="HTML file (default: DIR/report.html)")
    r.set_defaults(func=cmd_report)
    e = sub.add_parser("example", help="make a synthetic measurement with a hidden effect",
                       description="Simulate a config with effects the model lacks, through "
                       "the transducer (noise, 12-bit quantisation) and a logger that starts "
                       "late; write a HYDAC export, its channel map and a rosbag2. The files "
                       "say they are synthetic.")
    e.add_argument("--config", default="hydraulic_sim_pkg/config/thesis_rig.yaml")
    e.add_argument("--hide", action="append", default=[], metavar="EFFECT[.param=value]",
                   help="effect to hide (repeatable); parameters as effect.param=value")
    e.add_argument("--offset", type=float, default=0.23, help="logger start after t = 0 [s]")
    e.add_argument("--seed", type=int, default=1)
    e.add_argument("--channels", nargs="+", default=["cylinder/port_a", "valve/command"])
    e.add_argument("--name", default="example", help="file stem")
    e.add_argument("--out", default="bags", help="directory")
    e.set_defaults(func=cmd_example)


def _load(args):
    from ..sim.config import load_config
    from .measurement import load_measured

    cfg = load_config(args.config, args.overrides)
    measured = load_measured(args.measured, args.map, _model_signals(cfg))
    return cfg, measured


def _model_signals(cfg=None) -> dict[str, str]:
    """Rig signal -> model output: a config's ``measured_signals`` (as ``master/position:
    master.x``) added to the reference rig's (``DEFAULT_MODEL_SIGNALS``)."""
    from ..errors import ConfigError
    from .measurement import DEFAULT_MODEL_SIGNALS

    extra = (cfg.get("measured_signals") if cfg is not None else None) or {}
    if not isinstance(extra, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                              for k, v in extra.items()):
        raise ConfigError("measured_signals must map rig signals to model outputs "
                          "(master/position: master.x)", source=cfg.source,
                          key="measured_signals")
    return {**DEFAULT_MODEL_SIGNALS, **extra}


def _options(args, cfg=None):
    """Compare options, with the model signals of :func:`_model_signals`."""
    from .compare import CompareOptions

    return CompareOptions(rate=args.rate, command_shift=args.command_shift,
                          model_signals=_model_signals(cfg))


def run_compare(measured, cfg, out: Path, label: str, options=None) -> dict[str, Any]:
    """Compare, save the arrays for the report, append to the ledger; returns the summary."""
    from . import ledger
    from .compare import compare
    from .report import save_comparison

    comp = compare(measured, cfg, options)
    summary = comp.summary()
    save_comparison(out / f"compare-{summary['config_hash']}.npz", comp, label)
    ledger.append(out / "ledger.jsonl", "compare", ledger.compare_record(comp.metrics))
    return summary


def _print_compare(s: dict[str, Any]) -> None:
    print(f"model {s['config']} ({', '.join(s['enabled_effects']) or 'no effects'}) "
          f"against {s['measured']}")
    num = s.get("numerical_error")
    print(f"  error: {s['error']:.4g} noise floors; time offset {s['time_offset_s']:+.4f} s"
          + (f"; numerical error of the model {num:.3g} noise floors (finer step)"
             if num is not None else ""))
    for name, m in s["signals"].items():
        print(f"  {name}: RMSE {m['rmse']:.4g} {m['unit']}, NRMSE {m['nrmse']:.3g}, fit "
              f"{m['fit_percent']:.2f} %, R^2 {m['r2']:.5f}, max {m['max_error']:.4g} "
              f"{m['unit']}, noise floor {m['noise_floor']:.3g} {m['unit']}")
        print("    by phase: " + ", ".join(f"{k} {v:.3g}" for k, v in m["rmse_by_phase"].items()))
    t = s["timing"]
    if t:
        print("  timing: " + ", ".join(f"{k} {v}" for k, v in t.items() if not k.endswith(
            "note")))
    if s["failure_windows"]:
        print(f"  failure windows ({len(s['failure_windows'])}):")
        for w in s["failure_windows"][:8]:
            print(f"    {w['t_start']:7.3f}-{w['t_end']:7.3f} s  {w['phase']:13s} "
                  f"{w['noise_floors']:8.3g} noise floors  {w['signature']['text']}")
    else:
        print("  no failure window: the model is within the noise of the measurement")
    for n in s["notes"]:
        print(f"  note: {n}")


def cmd_compare(args) -> int:
    if args.model:
        return cmd_compare_recorded(args)
    if not args.config:
        from ..errors import ConfigError

        raise ConfigError("compare needs --config (the model to simulate) or --model BAG "
                          "(the model's recorded run)", source="hydrig compare")
    cfg, measured = _load(args)
    out = Path(args.out)
    s = run_compare(measured, cfg, out, args.label or (", ".join(cfg.enabled_effects())
                                                         or "base"), _options(args, cfg))
    if args.json:
        json.dump(s, sys.stdout, indent=2, default=float)
        print()
    else:
        _print_compare(s)
    return 0


def cmd_compare_recorded(args) -> int:
    """``compare --model BAG``: the recorded run, and the re-simulated one with --config."""
    from ..sim.config import load_config
    from . import ledger
    from .compare import CompareOptions
    from .recorded import compare_recorded, load_logger
    from .report import save_comparison

    cfg = load_config(args.config, args.overrides) if args.config else None
    logger = load_logger(args.measured, args.map)
    out = Path(args.out)
    comp = compare_recorded(args.model, logger, cfg, CompareOptions(rate=args.rate,
                            check_step=False), args.map, offset=args.time_offset,
                            drift=not args.no_drift)
    s = comp.summary()
    label = args.label or f"recorded run ({Path(args.model).name})"
    save_comparison(out / f"compare-{s['config_hash']}.npz", comp, label)
    ledger.append(out / "ledger.jsonl", "compare", {**ledger.compare_record(comp.metrics),
                                                    "model_bag": str(args.model),
                                                    "alignment": comp.metrics["alignment"]})
    result: dict[str, Any] = {"recorded": s}
    if cfg is not None:  # the re-simulated run beside it, on the same logger file
        result["simulated"] = run_compare(logger.run, cfg, out, "re-simulated: " + (
            ", ".join(cfg.enabled_effects()) or "base"), _options(args, cfg))
    if args.json:
        json.dump(result if cfg is not None else s, sys.stdout, indent=2, default=float)
        print()
        return 0
    a = s["alignment"]
    print(f"alignment: logger's first sample at model time {a['offset_s']:+.6f} s, logger "
          f"clock {a['drift_ppm']:+.2f} ppm against the bag's ({a['method']}; model topics "
          + ", ".join(f"{k} <- {v}" for k, v in a["topics"].items()) + ")")
    _print_compare(s)
    if cfg is not None:
        print("beside it, the model re-simulated from the config:")
        _print_compare(result["simulated"])
        print(f"  recorded run {s['error']:.4g} against re-simulated "
              f"{result['simulated']['error']:.4g} noise floors")
    return 0


def cmd_diagnose(args) -> int:
    from . import ledger
    from .diagnose import DiagnoseOptions, apply, diagnose

    cfg, measured = _load(args)
    out = Path(args.out)
    opt = DiagnoseOptions(workers=args.workers, block=args.block,
                          event_window=args.event_window,
                          candidates=tuple(args.candidates) if args.candidates else None)
    run_compare(measured, cfg, out, "before", _options(args, cfg))
    diag = diagnose(measured, cfg, opt, _options(args, cfg), progress=not args.quiet)
    result = diag.as_dict()
    if args.apply and diag.chosen and (diag.verdict in ("explained", "partly explained")
                                       or diag.model_form):
        best = diag.chosen
        path = out / f"{Path(cfg.source).stem}+{best['effect']}.yaml"
        new = apply(cfg, best, path)
        opt_after = _options(args, cfg)
        opt_after.command_shift = best.get("command_shift_applied_s", best["command_shift_s"])
        after = run_compare(measured, new, out, f"with {best['effect']}", opt_after)
        result["applied"] = {"effect": best["effect"], "config": str(path),
                             "error_after": after["error"],
                             "failure_windows_after": len(after["failure_windows"])}
    from .beyond import beyond, print_beyond

    result.update(beyond(diag, measured, out, _options(args, cfg), propose=not args.no_propose and (
        args.propose or diag.verdict in ("not in library", "partly explained")),
        advise=args.advise))
    (out / "diagnose.json").write_text(json.dumps(result, indent=1, default=float))
    ledger.append(out / "ledger.jsonl", "diagnose", {
        "config": cfg.source, "config_hash": cfg.digest(), "verdict": result["verdict"],
        "ranking": [{k: r[k] for k in ("effect", "error_after", "params")}
                    for r in result["ranking"][:5]], "timing": result["timing"]})
    if args.json:
        json.dump(result, sys.stdout, indent=2, default=float)
        print()
        return 0
    print(f"diagnosis: {result['verdict']}: {result['summary']}")
    for f in result.get("model_form", []):
        print(f"  model form: {f['effect']} {f['params']} (structural: every rig's hoses have "
              "it; the ranking below is of the missing effects on top of it)")
    for st in result.get("selection_steps", []):
        print(f"  selection: {st['effects']:40s} held-out {st['error_before']:.4g} -> "
              f"{st['error_after']:.4g} noise floors; leaves {100 * st['part_score']:.0f} % "
              f"of the typical part's squared error (<= {100 * st['part_score_upper']:.0f} % "
              f"at 95 %), {100 * (1 - st['gain']):.0f} % of the whole: "
              f"{'kept' if st['significant'] else 'not kept'}"
              + (f" ({st['note']})" if st.get("note") else ""))
    mm = result.get("mismatch") or {}
    if mm:
        print(f"  left: {mm['error']:.4g} noise floors ({mm['error_in_line_transients']:.4g} in "
              f"the line transients, {mm['error_elsewhere']:.4g} elsewhere)")
        for w in mm.get("windows", [])[:8]:
            print(f"    {w['signal']:18s} {w['t_start']:7.3f}-{w['t_end']:7.3f} s "
                  f"{w['phase']:14s} {w['noise_floors']:8.3g} nf: {w['status']}"
                  + (f", {w['kind']} ({w['noise_floors_left']:.3g} nf left)"
                     if w["status"] == "remaining" else ""))
    print(f"  {'rank':>4s}  {'effect':28s} {'error after':>12s} {'removed':>8s}  fitted")
    for i, r in enumerate(result["ranking"][:8], 1):
        print(f"  {i:4d}  {r['effect']:28s} {r['error_after']:12.4g} "
              f"{r['error_removed_percent']:7.1f}%  {r['params']}"
              + (f"  (at the bound of its range, not identified: {', '.join(r['at_bound'])})"
                 if r.get("at_bound") else ""))
    if "applied" in result:
        a = result["applied"]
        print(f"applied {a['effect']}: {a['config']}; error now {a['error_after']:.4g} noise "
              f"floors, {a['failure_windows_after']} failure windows")
    print(f"  ({result['timing']['candidates']} candidates, "
          f"{result['timing']['simulations']} simulations, {result['timing']['total_s']} s)")
    print_beyond(result)
    return 0


def cmd_report(args) -> int:
    from .report import write_report

    path = write_report(args.dir, args.output)
    print(f"report: {path}")
    return 0


def parse_hidden(items: list[str]) -> dict[str, dict[str, Any]]:
    import yaml

    hidden: dict[str, dict[str, Any]] = {}
    for item in items:
        key, _, value = item.partition("=")
        name, _, param = key.partition(".")
        hidden.setdefault(name, {})
        if param:
            hidden[name][param] = yaml.safe_load(value)
    return hidden


def cmd_example(args) -> int:
    from ..sim.config import load_config
    from .synthetic import measure, write_bag, write_hydac_file, write_map

    cfg = load_config(args.config)
    syn = measure(cfg, parse_hidden(args.hide), offset=args.offset, seed=args.seed,
                  channels=tuple(args.channels))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv = write_hydac_file(syn, out / f"{args.name}.csv")
    cmap = write_map(out / f"{args.name}_map.yaml", syn.measured.signals)
    bag = out / f"{args.name}_bag"
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    write_bag(syn, bag)
    print(f"wrote {csv}, {cmap}, {bag} (synthetic; hidden: {', '.join(syn.hidden) or 'none'})")
    return 0
