"""Experiment advice: two friction laws that the reference test (extend and hold, a
pressure-only logger) cannot tell apart, fitted to independent data with one of them hidden;
the advised test run separates them by more than 10 noise floors when simulated with each,
and the diagnosis of that run, made by the truth generator, ranks the hidden one first
(bench_propose.py --advise: more pairs). Also: the Fisher information of an offset, whose
residual is linear in it, against its analytic value."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen (numba caches)
    sys.path.insert(0, str(REPO))

from hydraulic_sim_pkg.analysis.advise import RUNS, advise_pair
from hydraulic_sim_pkg.analysis.identifiability import identifiability

from tests.propose_helpers import baseline, dataset, diagnose_pair, extend_hold_config


def test_the_fisher_information_of_a_sensor_offset_is_the_count_over_the_noise(tmp_path):
    """The reading moves one for one with the offset: d r / d offset = -1 / sigma on every
    sample of the transducer's signal, so I = N / sigma^2 and the bound is sigma / sqrt(N)."""
    m = dataset(tmp_path, {"sensor_offset": {"offset": 0.5e5}}, seed=2, p1_only=True)
    comp = baseline(m)
    ident = identifiability(comp, [("sensor_offset", {"offset": 0.5e5})])
    c = ident.candidates[0]
    target = comp.evaluation.target
    n = int(comp.evaluation.mask().sum())
    sigma = target.noise["cylinder/port_a"]
    assert c["fisher_information"][0][0] == pytest.approx(n / sigma ** 2, rel=0.02)
    assert c["parameters"]["offset"]["sd"] == pytest.approx(sigma / np.sqrt(n), rel=0.02)
    assert c["unidentified"] == []


@pytest.mark.slow
def test_advice_separates_viscous_from_seal_friction_and_the_advised_run_tells(tmp_path):
    ref_cfg = extend_hold_config(tmp_path / "extend_hold.yaml")
    hidden = {"viscous_friction": {"coefficient": 6000.0}}
    pair = ("viscous_friction", "seal_pressure_friction")
    ref = dataset(tmp_path / "ref", hidden, ref_cfg, p1_only=True)
    dg = diagnose_pair(ref, ref_cfg, pair)
    fits = [(r["effect"], r.get("params_applied", r["params"])) for r in dg.ranking]
    ident = identifiability(dg.baseline, fits)
    alike = ident.indistinguishable
    assert [set(p["pair"]) for p in alike] == [set(pair)]
    adv = advise_pair(dg.baseline, alike[0], tmp_path)
    assert {r["run"] for r in adv["runs"]} == set(RUNS)
    assert adv["separation"] >= 10.0 > alike[0]["distance"]
    assert adv["separation"] == max(r["separation"] for r in adv["runs"])
    # the advised run, made by the truth generator with the same hidden friction
    new = dataset(tmp_path / "advised", hidden, Path(adv["config"]), p1_only=True)
    dg2 = diagnose_pair(new, Path(adv["config"]), pair)
    assert [r["effect"] for r in dg2.ranking] == list(pair)
