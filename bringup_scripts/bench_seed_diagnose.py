#!/usr/bin/env python3
"""Hidden effects on the seed 003 and 004 rigs, found by ``diagnose`` with every candidate.

    python bringup_scripts/bench_seed_diagnose.py                    # both rigs
    python bringup_scripts/bench_seed_diagnose.py --rig hil_testbed --dead-time 0.09
    python bringup_scripts/bench_seed_diagnose.py --rig master_slave --seal-force 0.4
    python bringup_scripts/bench_seed_diagnose.py --rig master_slave --independent
    python bringup_scripts/bench_seed_diagnose.py --rig hil_testbed --valve-time-constant 0.08

The measurements are those of tests/test_seed_diagnose.py (tests/seed_rig_data.py: the
model with the effect hidden, through the rigs' sensors), the search settings too; here the
candidates are every effect the rig can take (``diagnose.candidates``), where the test
restricts seed 004 to the supply side. Seed 003: a Coulomb seal friction on the master,
seen by the encoders and the master's pressure transducer (``--independent``: the data
from the rigid-column generator of tests/seed_rig_data.py, which shares no code with the
model, instead of the model itself). Seed 004: the supply pump's dead
time (``pump_dead_time``; ``--valve-time-constant`` hides a slower test valve instead),
seen by the supply pressure transducer with the valve command logged. Prints, per case, the
leader with its applied values against the hidden ones, the next candidates, the verdict
and the wall time. Both run the Python loop (the seed rigs' parts have no compiled kernel
yet): about a minute each on two idle cores.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from hydraulic_sim_pkg.analysis.diagnose import candidates, diagnose  # noqa: E402
from hydraulic_sim_pkg.sim.runner import run  # noqa: E402
from seed_rig_data import (  # noqa: E402
    HIL_COMPARE,
    HIL_OPTIONS,
    MS_COMPARE,
    MS_OPTIONS,
    hil_config,
    hil_measurement,
    master_slave_config,
    master_slave_independent,
    master_slave_measurement,
)


def case(name: str, cfg, effect: str, hidden: dict[str, float], measure, copt, opt,
         measured=None) -> dict:
    if measured is None:
        measured = measure(run(cfg.with_effect(effect, True, **hidden)))
    opt = replace(opt, candidates=None)  # every candidate of the rig
    names = [c.effect for c in candidates(cfg, opt)]
    t0 = time.perf_counter()
    out = diagnose(measured, cfg, opt, copt).as_dict()
    wall = time.perf_counter() - t0
    lead = out["ranking"][0] if out["ranking"] else {}
    return {
        "rig": name, "data": measured.source, "hidden": {effect: hidden},
        "candidates": len(names),
        "verdict": out["verdict"],
        "selected": [s["effect"] for s in out["selected"]],
        "leader": lead.get("effect"), "params_applied": lead.get("params_applied"),
        "error_before": out["error_before"],
        "error_after_applied": lead.get("error_after_applied"),
        "next": [(r["effect"], r.get("params"), r["error_after"])
                 for r in out["ranking"][1:4]],
        "simulations": out["timing"].get("simulations"), "wall_s": round(wall, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rig", choices=("master_slave", "hil_testbed", "both"), default="both")
    ap.add_argument("--seal-force", type=float, default=0.6,
                    help="seed 003: hidden Coulomb seal friction on the master [N] (0.6)")
    ap.add_argument("--dead-time", type=float, default=0.1,
                    help="seed 004: hidden dead time of the supply pump [s] (0.1; the "
                    "config's 0.07)")
    ap.add_argument("--valve-time-constant", type=float, default=None,
                    help="seed 004: hide a slower test valve [s] instead of the dead time")
    ap.add_argument("--independent", action="store_true",
                    help="seed 003: data from the independent rigid-column generator")
    a = ap.parse_args()
    if a.rig in ("master_slave", "both"):
        measured = master_slave_independent(a.seal_force) if a.independent else None
        print(json.dumps(case("master_slave", master_slave_config(), "coulomb_friction",
                              {"coulomb_force": a.seal_force, "static_force": a.seal_force},
                              master_slave_measurement, MS_COMPARE, MS_OPTIONS, measured),
                         indent=1))
    if a.rig in ("hil_testbed", "both"):
        effect, hidden = (("valve_time_constant", {"time_constant": a.valve_time_constant})
                          if a.valve_time_constant else
                          ("pump_dead_time", {"dead_time": a.dead_time}))
        print(json.dumps(case("hil_testbed", hil_config(), effect, hidden, hil_measurement,
                              HIL_COMPARE, HIL_OPTIONS), indent=1))


if __name__ == "__main__":
    main()
