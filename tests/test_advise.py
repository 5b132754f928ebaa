"""Experiment advice: two friction laws that the reference run (the full thesis_ident.yaml
test with its measured signals: P1, P2, rod position, valve command) cannot tell apart,
fitted to independent data with one of them hidden; the advised test run separates them by
more than 10 noise floors when simulated with each, and the diagnosis of that run, made by
the truth generator, ranks the hidden one first (bench_propose.py --advise: the other
look-alike pairs of that run, and every candidate test run). Also: the Fisher information of
an offset, whose residual is linear in it, against its analytic value."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen (numba caches)
    sys.path.insert(0, str(REPO))

from hydraulic_sim_pkg.analysis.advise import AdviseOptions, advise_pair
from hydraulic_sim_pkg.analysis.identifiability import identifiability

from tests.propose_helpers import IDENT, baseline, dataset, diagnose_pair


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
def test_advice_separates_viscous_from_seal_friction_on_the_reference_run(tmp_path):
    hidden = {"viscous_friction": {"coefficient": 6000.0}}
    pair = ("viscous_friction", "seal_pressure_friction")
    ref = dataset(tmp_path / "ref", hidden, IDENT)
    dg = diagnose_pair(ref, IDENT, pair)
    assert set(dg.baseline.evaluation.target.names) >= {
        "cylinder/port_a", "cylinder/port_b", "cylinder/position"}
    fits = [(r["effect"], r.get("params_applied", r["params"])) for r in dg.ranking]
    ident = identifiability(dg.baseline, fits)
    alike = ident.indistinguishable
    assert [set(p["pair"]) for p in alike] == [set(pair)]
    # a small set of the candidate runs (the bench simulates all of RUNS)
    runs = ("throttled_retraction", "slow_extension")
    adv = advise_pair(dg.baseline, alike[0], tmp_path, AdviseOptions(runs=runs))
    assert [r["run"] for r in adv["runs"]] == list(runs)
    assert adv["separation"] >= 10.0 and adv["separation"] > 3.0 * alike[0]["distance"]
    assert adv["separation"] == max(r["separation"] for r in adv["runs"])
    # the advised run, made by the truth generator with the same hidden friction
    new = dataset(tmp_path / "advised", hidden, Path(adv["config"]))
    dg2 = diagnose_pair(new, Path(adv["config"]), pair)
    assert [r["effect"] for r in dg2.ranking] == list(pair)
