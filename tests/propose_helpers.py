"""Cases for the proposed-term and advice tests and bringup_scripts/bench_propose.py: data from
the independent truth generator (tests/truthgen), read back through the logger path."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from hydraulic_sim_pkg.analysis.compare import CompareOptions, compare
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, diagnose
from hydraulic_sim_pkg.analysis.measurement import load_measured
from hydraulic_sim_pkg.sim.config import load_config

ROOT = Path(__file__).resolve().parents[1]
IDENT = ROOT / "hydraulic_sim_pkg" / "config" / "thesis_ident.yaml"
#: a pressure-only logger (P1 and the valve command), as on the reference rig
P1_ONLY = {"channels": {"P1": "cylinder/port_a", "U": "valve/command"}}
COMPARE = CompareOptions(check_step=False)
#: a quick diagnosis for the few candidates a test names
FAST = dict(scan=7, local_scan=5, refine=2, max_nfev=6, polish_rounds=2, polish=5, lhs=5,
            simplex=30, passes=1, max_effects=1, bootstrap=300)


def extend_hold_config(path: Path) -> Path:
    """The reference test of seed 000 on the identification rig: the valve opened at 1 s,
    extension to the end of stroke and a hold against the relief valve (no retraction)."""
    c = yaml.safe_load(IDENT.read_text())
    c["name"] = "thesis_extend_hold"
    c["duration"] = 6.5
    c["components"]["command"] = {"type": "command", "profile": "sequence",
                                  "times": [0.0, 1.0], "values": [0.0, 10.0]}
    path.write_text(yaml.safe_dump(c, sort_keys=False))
    return path


def dataset(out: Path, hidden: dict[str, dict[str, Any]], config: Path = IDENT,
            seed: int = 1, p1_only: bool = False):
    """Write a truth-generator (lumped) run with ``hidden`` and read it back."""
    from tests.truthgen import make

    paths = make("lumped", hidden, seed=seed, config=config).write(out)
    map_path = paths["map"]
    if p1_only:
        map_path = out / "p1_map.yaml"
        map_path.write_text(yaml.safe_dump(P1_ONLY))
    return load_measured(paths["export"], map_path)


def baseline(measured, config: Path = IDENT):
    return compare(measured, load_config(config), COMPARE)


def diagnose_pair(measured, config: Path, pair: tuple[str, ...]):
    return diagnose(measured, load_config(config), DiagnoseOptions(candidates=pair, **FAST),
                    COMPARE)
