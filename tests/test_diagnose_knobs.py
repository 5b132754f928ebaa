"""The diagnosis' search space: an efficiency is searched as its slip below 1 (log space), so a
scan resolves the few per cent of slip a worn pump has (a log scan of eta from 0.3 to 1 put
0.95 between its points 0.86 and 1.0, and the hidden slip was missed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, candidates, combine
from hydraulic_sim_pkg.analysis.fitting import _Fit
from hydraulic_sim_pkg.sim.config import load_config

CONFIG = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config" / "thesis_ident.yaml"


def _pump_candidate():
    cfg = load_config(CONFIG)
    return next(c for c in candidates(cfg) if c.effect == "pump_volumetric_efficiency")


def test_efficiency_knob_round_trips_below_its_bound():
    k = _pump_candidate().knobs[0]
    assert k.top == 1.0 and k.lo == 0.3 and np.isclose(k.hi, 0.999)
    for v in (0.3, 0.8, 0.95, 0.99, 0.999):
        assert np.isclose(k.from_u(k.to_u(v)), v, rtol=0, atol=1e-12)
    assert k.to_u(0.95) < k.to_u(0.99)  # increasing: the optimiser's bounds stay ordered
    assert np.isclose(k.relative_scale(0.95), 0.05)


def test_scan_resolves_a_few_per_cent_of_slip():
    cand = _pump_candidate()
    etas = sorted(p["efficiency_at_rated"] for p in _Fit(cand, DiagnoseOptions()).scan_points())
    slips = np.array([1.0 - e for e in etas])
    # neighbouring scan points at most a factor 2.5 apart in slip, and one within 25 % of a
    # 5 % slip (an eta of 0.95)
    ratios = slips[:-1] / slips[1:]
    assert ratios.max() < 2.5
    assert np.min(np.abs(slips / 0.05 - 1.0)) < 0.25


def test_combined_candidate_keeps_the_search_space():
    cand = _pump_candidate()
    both = combine(cand, {"efficiency_at_rated": 0.95}, cand)
    assert all(k.top == 1.0 for k in both.knobs)
    assert np.isclose(both.knobs[-1].default, 0.95)


def test_a_static_friction_level_is_fitted_above_the_sliding_level():
    """Stribeck's and LuGre's ``static_force`` is searched as ``coulomb_force`` plus an
    excess >= 0 (``Effect.excess_params``): no point of the global stage is an inverted
    Stribeck curve (F_s < F_c, friction rising with speed; a LuGre fit on independent data
    landed there), and the nested limit (no breakaway hump) is the excess' lower end."""
    from hydraulic_sim_pkg.analysis.candidate import EXCESS
    from hydraulic_sim_pkg.analysis.diagnose import parts, physical
    from hydraulic_sim_pkg.analysis.fitting import _Fit

    cfg = load_config(CONFIG)
    cands = {c.effect: c for c in candidates(cfg)}
    for name in ("stribeck_friction", "lugre_friction"):
        cand = cands[name]
        knobs = {k.name: k for k in cand.knobs}
        assert "static_force" not in knobs and "static_force" + EXCESS in knobs
        k = knobs["static_force" + EXCESS]
        assert k.log and 0.0 < k.lo < 10.0 and k.hi > 1000.0
        for p in _Fit(cand, DiagnoseOptions()).scan_points():
            values = parts(name, p)[name]
            assert values["static_force"] >= values["coulomb_force"]
            assert "static_force" + EXCESS not in values
        # the ranking's rows give the physical parameter, in a combined candidate too
        v = {"coulomb_force": 300.0, "static_force" + EXCESS: 900.0, "command_shift": 0.0}
        assert physical(name, v) == {"coulomb_force": 300.0, "static_force": 1200.0,
                                     "command_shift": 0.0}
        both = combine(cands["sensor_offset"], {"offset": 1e5}, cand)
        v = {f"{name}:coulomb_force": 200.0, f"{name}:static_force{EXCESS}": 50.0,
             "sensor_offset:offset": 1e5}
        assert physical(both.effect, v)[f"{name}:static_force"] == 250.0
        assert parts(both.effect, v)[name] == {"coulomb_force": 200.0, "static_force": 250.0}
    # LuGre's fitted family contains Stribeck's fitted one but for the bristles
    lugre = {k.name for k in cands["lugre_friction"].knobs}
    assert {k.name for k in cands["stribeck_friction"].knobs} <= lugre
