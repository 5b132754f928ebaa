#!/usr/bin/env python3
"""A hidden effect on the seed 004 HIL testbed, found by ``diagnose`` from the supply pressure.

    python bringup_scripts/bench_seed_diagnose.py [--time-constant 0.08]

The testbed (``hil_testbed.yaml``, the valve's conductance step moved to 3 s and the run cut
to 4.5 s) is simulated with a slower test valve (``valve_time_constant``) and its supply
pressure, with 0.2 bar of noise, and the valve command become the measurement. The
diagnosis, restricted to the valve's timing effects and with small search settings, should
name ``valve_time_constant`` at the hidden value. It runs the Python loop (the testbed's
parts are not in the compiled loop): minutes on two shared cores, so it is a bench, not a
test.

Seed 003's seal friction cannot be a candidate yet: ``diagnose.candidates`` maps an
effect's target to the thesis component types (cylinder, valve_4_3, fixed_pump,
pressure_transducer), so effects on a ``ram_cylinder`` are not tried; and seed 004's pump
dead time is a pump parameter, not a registered effect.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from hydraulic_sim_pkg.analysis.compare import CompareOptions
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, diagnose
from hydraulic_sim_pkg.analysis.measurement import MeasuredRun, Series
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

CONFIG = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config" / "hil_testbed.yaml"
SETS = ["valve_command.times=[0.2, 3.0]", "valve_command.values=[4.0, 3.2]", "duration=4.5"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-constant", type=float, default=0.08, help="hidden value [s]")
    a = ap.parse_args()
    cfg = load_config(CONFIG, SETS)
    res = run(cfg.with_effect("valve_time_constant", True, time_constant=a.time_constant))
    rng = np.random.default_rng(1)
    t = res.t[1:]
    measured = MeasuredRun("synthetic: hil_testbed with a hidden valve_time_constant", {
        "supply/pressure": Series(t, res["supply_pump.p"][1:] + rng.normal(0, 2e4, t.size),
                                  "Pa"),
        "valve/command": Series(t, res["valve_command.u"][:-1], "V")})
    copt = CompareOptions(model_signals={"supply/pressure": "supply_pump.p",
                                         "valve/command": "valve_command.u"}, check_step=False)
    opt = DiagnoseOptions(scan=5, local_scan=3, refine=1, steps=1, polish=3, polish_rounds=1,
                          max_nfev=6, simplex=0,
                          candidates=("valve_time_constant", "valve_dead_time"))
    t0 = time.perf_counter()
    out = diagnose(measured, cfg, opt, copt, progress=True).as_dict()
    lead = out["ranking"][0]
    print(json.dumps({"verdict": out["verdict"], "leader": lead["effect"],
                      "params_applied": lead.get("params_applied"),
                      "hidden": {"time_constant": a.time_constant},
                      "error_before": lead["error_before"],
                      "error_after_applied": lead.get("error_after_applied"),
                      "wall_s": round(time.perf_counter() - t0, 1)}, indent=1))


if __name__ == "__main__":
    main()
