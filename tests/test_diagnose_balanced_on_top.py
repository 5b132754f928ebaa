"""A later round's friction laws on top of a first effect: a one-steady-parameter law that
meets the piston's force balance ahead of a two-parameter law whose held-out error is not
significantly lower (selection.balanced_on_top), on hand-made bin sums."""

from __future__ import annotations

import numpy as np
from balance_helpers import lacking
from hydraulic_sim_pkg.analysis import state
from hydraulic_sim_pkg.analysis.candidate import DiagnoseOptions
from hydraulic_sim_pkg.analysis.selection import balanced_on_top, exchange

N_BLOCKS = 16
ALL = np.array([[2 * k, 2 * k + 1] for k in range(N_BLOCKS)])
FIT, HELD = ALL[0::2], ALL[1::2]


def _rows(seal_share: np.ndarray) -> list[dict]:
    """On top of a pump efficiency: the seal force first by part score, leaving
    ``seal_share`` of the Stribeck law's error block by block."""
    rng = np.random.default_rng(1)
    stribeck = 1000.0 * rng.uniform(0.5, 1.5, 2 * N_BLOCKS)
    return [{"effect": "pump_volumetric_efficiency+seal_pressure_friction", "refined": True,
             "bins": stribeck * np.repeat(seal_share, 2), "error_after": 37.8},
            {"effect": "pump_volumetric_efficiency+valve_overlap", "refined": True,
             "bins": stribeck * 1.1, "error_after": 42.0},
            {"effect": "pump_volumetric_efficiency+stribeck_friction", "refined": True,
             "bins": stribeck, "error_after": 40.1}]


def _order(rows: list[dict], rem: dict) -> list[str]:
    state._PARTS = (None, None, FIT, HELD)
    try:
        return [r["effect"].rpartition("+")[2]
                for r in balanced_on_top(rows, rem, {}, DiagnoseOptions(bootstrap=500))]
    finally:
        state._PARTS = None


def test_a_balanced_law_leads_a_seal_force_not_significantly_better():
    # the Stribeck law's steady curve meets the balance (F_c 149 N with its b: 261 / 321 N);
    # the seal force leaves 6 % less held-out error, but block by block either way
    share = np.where(np.arange(N_BLOCKS) % 4 < 2, 0.7, 1.18)
    assert _order(_rows(share), lacking(261.0, 321.0))[0] == "stribeck_friction"


def test_a_seal_force_significantly_better_keeps_its_place():
    share = np.full(N_BLOCKS, 0.6)
    assert _order(_rows(share), lacking(261.0, 321.0))[0] == "seal_pressure_friction"


def test_no_force_lacking_or_one_the_law_misses_keeps_the_order():
    share = np.where(np.arange(N_BLOCKS) % 4 < 2, 0.7, 1.18)
    assert _order(_rows(share), lacking(3.0, 2.0))[0] == "seal_pressure_friction"
    # 150 N extending, 600 N retracting: no Stribeck level with its b meets both
    assert _order(_rows(share), lacking(150.0, 600.0))[0] == "seal_pressure_friction"


def test_a_balanced_law_leads_a_one_parameter_law_that_misses_the_balance():
    # a viscous force leads (Stribeck hidden, F_c 354 N: 466 / 526 N); b v through the
    # origin misses the two directions' forces, the Stribeck law with its b meets them
    share = np.where(np.arange(N_BLOCKS) % 4 < 2, 0.7, 1.18)
    rows = _rows(share)
    rows[0]["effect"] = "valve_dead_time+viscous_friction"
    for r in rows[1:]:
        r["effect"] = "valve_dead_time+" + r["effect"].rpartition("+")[2]
    assert _order(rows, lacking(466.0, 526.0))[0] == "stribeck_friction"
    # a viscous force hidden (b 2300 N s/m: 258 / 396 N): the viscous law keeps its place
    rows = _rows(share)
    rows[0]["effect"] = "valve_dead_time+viscous_friction"
    for r in rows[1:]:
        r["effect"] = "valve_dead_time+" + r["effect"].rpartition("+")[2]
    assert _order(rows, lacking(258.0, 396.0))[0] == "viscous_friction"


def _exchanged(best: dict, runners: list[dict]) -> list[str]:
    """The effects :func:`selection.exchange` tests against the round's choice ``best``."""
    state._PARTS = (None, np.ones(2 * N_BLOCKS), FIT, HELD)
    try:
        _, tests = exchange([best, *runners], best, best["bins"] * 1.5, ALL,
                            np.ones(2 * N_BLOCKS), np.random.default_rng(3),
                            DiagnoseOptions(bootstrap=200), False, lambda msg: None)
    finally:
        state._PARTS = None
    return [t["effects"] for t in tests]


def test_the_exchange_keeps_a_law_the_force_balance_chose_against_other_laws():
    # lumped seed 8 of the pairs: a Stribeck law under a pump slip, moved ahead by the
    # balance (1.1 N left), then exchanged for LuGre on 39.73 against 40.11 held out
    rows = _rows(np.full(N_BLOCKS, 1.0))
    stribeck, overlap = rows[2], rows[1]
    stribeck["balance_met"] = 1.1
    lugre = {"effect": "pump_volumetric_efficiency+lugre_friction", "refined": True,
             "bins": stribeck["bins"] * 0.98, "error_after": 39.73}
    overlap["error_after"] = 39.0
    tested = _exchanged(stribeck, [lugre, overlap])
    assert "pump_volumetric_efficiency+lugre_friction" not in tested
    assert "pump_volumetric_efficiency+valve_overlap" in tested  # (not a friction law)
    del stribeck["balance_met"]
    assert "pump_volumetric_efficiency+lugre_friction" in _exchanged(stribeck, [lugre])


def test_the_exchange_does_not_take_a_fit_on_a_bound_of_its_range():
    # lumped seed 12 of the pairs: a spool time constant chosen first, then exchanged for an
    # oil temperature at its upper bound (393.1 K), which hid the entrained air
    rows = _rows(np.full(N_BLOCKS, 1.0))
    choice, runner = rows[2], rows[1]
    runner["error_after"] = 30.0
    runner["at_bound"] = ["overlap"]
    assert _exchanged(choice, [runner]) == []
    del runner["at_bound"]
    assert _exchanged(choice, [runner]) == ["pump_volumetric_efficiency+valve_overlap"]
