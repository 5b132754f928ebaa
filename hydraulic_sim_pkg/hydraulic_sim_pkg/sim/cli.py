"""``hydrig simulate``, ``hydrig effects``: run a rig config, list the effect library."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

_T_CLI = time.perf_counter()  # the fallback start of the process, where /proc is missing

# the model (numpy, numba, the physics) loads when a command runs, not for --help


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate a rig config in-process",
        description="Simulate a rig config in-process (deterministic lockstep, TLM lines) and "
        "print its metrics: extension/retraction times, pressure extremes per port (bar gauge), "
        "velocities, impact figures.",
        epilog="examples:\n"
        "  hydrig simulate hydraulic_sim_pkg/config/thesis_rig.yaml --json\n"
        "  hydrig simulate hydraulic_sim_pkg/config/thesis_rig.yaml "
        "--set telescopic_coupling.enabled=true --plot out/coupled.png\n"
        "  hydrig simulate rig.yaml --set pump.relief_pressure='180 bar gauge' "
        "--set coulomb_friction.coulomb_force=600",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("config", help="rig YAML (see hydraulic_sim_pkg/config/)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value: component.param=v, effect.param=v, "
                   "effect.enabled=true (repeatable; values are YAML, units allowed: '200 bar')")
    p.add_argument("--duration", type=float, help="simulated time [s] (default: the config's)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="write a plot of the run")
    p.add_argument("--save", metavar="FILE.npz", help="save every signal and sample stream")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--record-every", type=int, default=1, metavar="N",
                   help="record the signals at every N-th exchange step only (default 1: "
                   "every step; the high-rate samples stay whole)")
    p.set_defaults(func=cmd_simulate)

    e = sub.add_parser("effects", help="list the registered physical effects",
                       description="List every registered effect (built-in and from entry "
                       "points) with its explanation, target and parameters.")
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=cmd_effects)


def _print_metrics(m: dict[str, Any], indent: str = "  ") -> None:
    for key, value in m.items():
        if isinstance(value, dict):
            print(f"{indent}{key}:")
            _print_metrics(value, indent + "  ")
        elif isinstance(value, float):
            print(f"{indent}{key}: {value:.6g}")
        else:
            print(f"{indent}{key}: {value}")


def process_seconds() -> float:
    """Wall seconds since this process started (Linux: from /proc; else since the CLI
    module was imported)."""
    try:
        with open(f"/proc/{os.getpid()}/stat") as f:
            start_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return time.perf_counter() - _T_CLI


def to_json(value: Any) -> Any:
    """JSON for what ``json`` does not know: complex numbers (``{"re", "im"}``), numpy
    scalars and arrays."""
    if isinstance(value, complex):
        return {"re": value.real, "im": value.imag}
    if hasattr(value, "tolist"):  # numpy scalar or array
        return value.tolist()
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)


def cmd_simulate(args: argparse.Namespace) -> int:
    from .config import load_config
    from .runner import print_progress
    from .simulate import simulate_config

    cfg = load_config(args.config, args.overrides)
    progress = None if (args.quiet or args.json) else print_progress
    res, metrics = simulate_config(cfg, args.duration, progress=progress,
                                   record_every=args.record_every)
    if args.plot and cfg.model == "network":
        from .plot import plot_run

        metrics["plot"] = str(plot_run(res, args.plot))
    if args.save and cfg.model == "network":
        import numpy as np

        np.savez_compressed(args.save, t=res.t, **{f"signal:{k}": v for k, v in
                                                   res.signals.items()},
                            **{f"samples:{k}": v for k, v in res.samples.items()})
        metrics["saved"] = args.save
    metrics["process_time_s"] = round(process_seconds(), 3)
    if args.json:
        json.dump(metrics, sys.stdout, indent=2, default=to_json)
        print()
    else:
        print(f"{cfg.name} ({cfg.source})")
        _print_metrics(metrics)
    return 0


def cmd_effects(args: argparse.Namespace) -> int:
    from ..physics.effects import registry
    from ..physics.params import describe

    rows = []
    for name, cls in sorted(registry.available().items()):
        rows.append({"name": name, "target": cls.target, "explanation": cls.explanation,
                     "signature": cls.signature, "params": describe(cls.Params)})
    if args.json:
        json.dump(rows, sys.stdout, indent=2, default=str)
        print()
        return 0
    for r in rows:
        print(f"{r['name']}  [{r['target']}]\n    {r['explanation']}\n"
              f"    residual signature: {r['signature']}")
        for prm in r["params"]:
            print(f"      {prm['name']} = {prm['default']} {prm['unit']}  {prm['range']}  "
                  f"{prm['description']}")
    return 0
