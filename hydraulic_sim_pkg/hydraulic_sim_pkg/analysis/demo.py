"""The demo (README's first command): the whole story on the shipped example.

``bags/thesis_hidden_coupling.csv`` is a synthetic HYDAC export of the seed 000 rig with the
telescopic coupling that the thesis' model left out. The demo compares the thesis' model with
it, shows where it fails, lets the diagnosis name the missing effect, applies it, and shows the
error falling; it prints a short table and writes the HTML report.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from ..sim.config import load_config
from .cli import run_compare
from .compare import CompareOptions
from .diagnose import DiagnoseOptions, apply, diagnose
from .measurement import load_measured
from .report import write_report

ROOT = Path(__file__).resolve().parents[3]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "out" / "demo"))
    ap.add_argument("--measured", default=str(ROOT / "bags" / "thesis_hidden_coupling.csv"))
    ap.add_argument("--map", default=str(ROOT / "bags" / "thesis_hidden_coupling_map.yaml"))
    ap.add_argument("--config", default=str(ROOT / "hydraulic_sim_pkg" / "config" /
                                            "thesis_rig.yaml"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    cfg = load_config(args.config)
    measured = load_measured(args.measured, args.map)
    print(f"1. compare the thesis' model ({Path(args.config).name}) with the measurement "
          f"({Path(args.measured).name})")
    before = run_compare(measured, cfg, out, "thesis model")
    t = before["timing"]
    print(f"   error {before['error']:.4g} noise floors; extension "
          f"{t.get('extension_time_s_model')} s in the model, "
          f"{t.get('extension_time_s_measured')} s measured")
    print("2. where it fails (largest failure windows):")
    for w in before["failure_windows"][:5]:
        print(f"   {w['t_start']:6.2f}-{w['t_end']:6.2f} s  {w['signal']:18s} {w['phase']:13s} "
              f"{w['signature']['text']}")
    print("3. which effect is missing (each candidate fitted, ranked on held-out data) ...",
          flush=True)
    diag = diagnose(measured, cfg, DiagnoseOptions(), progress=False)
    for i, r in enumerate(diag.ranking[:5], 1):
        print(f"   {i}. {r['effect']:28s} error {r['error_after']:10.4g} noise floors")
    print(f"   -> {diag.summary}")
    (out / "diagnose.json").write_text(__import__("json").dumps(diag.as_dict(), indent=1,
                                                                 default=float))
    if diag.verdict not in ("explained", "partly explained"):
        print("   nothing to apply", file=sys.stderr)
        return 1
    best = diag.chosen or diag.ranking[0]
    new_cfg = apply(cfg, best, out / f"thesis_rig+{best['effect']}.yaml")
    print(f"4. add it ({best['effect']}, fitted {best['params']}) and compare again")
    after = run_compare(measured, new_cfg, out, f"with {best['effect']}", CompareOptions(
        command_shift=best.get("command_shift_applied_s", best["command_shift_s"])))
    ta = after["timing"]
    report = write_report(out)
    rows = [("error [noise floors]", before["error"], after["error"]),
            ("port A RMSE [bar]", before["signals"]["cylinder/port_a"]["rmse"],
             after["signals"]["cylinder/port_a"]["rmse"]),
            ("extension time, model [s]", t.get("extension_time_s_model"),
             ta.get("extension_time_s_model")),
            ("extension time, measured [s]", t.get("extension_time_s_measured"),
             ta.get("extension_time_s_measured")),
            ("failure windows", len(before["failure_windows"]), len(after["failure_windows"]))]
    print(f"\n   {'':30s}{'thesis model':>14s}{'+ ' + best['effect']:>24s}")
    for name, a, b in rows:
        fa = f"{a:.4g}" if isinstance(a, float) else str(a)
        fb = f"{b:.4g}" if isinstance(b, float) else str(b)
        print(f"   {name:30s}{fa:>14s}{fb:>24s}")
    print(f"\nreport: {report}\nconfig with the effect: {new_cfg.source}\n"
          f"ledger: {out / 'ledger.jsonl'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
