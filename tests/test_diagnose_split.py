"""A later effect between the stricter part-score bound and the first round's, told from a
compensation by the held-out half of the run alone (selection._held_split,
significance.split_halves), on hand-made bin sums."""

from __future__ import annotations

import numpy as np
import pytest
from hydraulic_sim_pkg.analysis import state
from hydraulic_sim_pkg.analysis.candidate import DiagnoseOptions
from hydraulic_sim_pkg.analysis.selection import _step

N_BLOCKS = 16
ALL = np.array([[2 * k, 2 * k + 1] for k in range(N_BLOCKS)])
FIT, HELD = ALL[0::2], ALL[1::2]
COUNTS = np.full(2 * N_BLOCKS, 500.0)


def _run(held_wants: float, at_bound: list[str] | None = None, held_split: bool = True
         ) -> tuple[dict, dict]:
    """A second effect ``x`` whose fitted blocks ask for x = 1 and held-out blocks for
    ``held_wants``: outside the line transients each part's error falls to ~0.3 at the
    right value, in the transients (the model's form) it stays; what the selection leaves
    (``current``) is the same in every block, with a spread from block to block."""
    rng = np.random.default_rng(3)
    current = np.empty(2 * N_BLOCKS)
    current[0::2] = 5000.0 * rng.uniform(0.8, 1.2, N_BLOCKS)  # outside the transients
    current[1::2] = 20000.0 * rng.uniform(0.5, 1.5, N_BLOCKS)  # the line transients

    def bins(x: float) -> np.ndarray:
        out = current.copy()
        fit_o, held_o = FIT[:, 0], HELD[:, 0]
        out[fit_o] = current[fit_o] * (0.3 + 0.7 * min((x - 1.0) ** 2, 1.0))
        out[held_o] = current[held_o] * (0.3 + 0.7 * min((x - held_wants) ** 2, 1.0))
        return out

    history = [({"b:x": float(x)}, bins(float(x))) for x in np.linspace(0.0, 4.0, 17)]
    res = {"effect": "a+b", "bins": bins(1.0), "error_after": 1.0, "history": history,
           "params": {"b:x": 1.0}, "at_bound": at_bound or []}
    opt = DiagnoseOptions(bootstrap=500, held_split=held_split)
    state._PARTS = (current, COUNTS, FIT, HELD)
    try:
        step = _step(res, current, 2.0, ALL, COUNTS, np.random.default_rng(0), opt,
                     first=False)
    finally:
        state._PARTS = None
    return step, res


def test_split_halves_tells_a_value_the_held_out_half_shares_from_one_it_does_not():
    step, _ = _run(held_wants=1.0)
    assert step["split"]["held_honoured"] and step["split"]["held_gain_lower"] > 0.0
    drift, _ = _run(held_wants=2.5)
    assert not drift["split"]["held_honoured"]
    assert drift["split"]["held_best"]["b:x"] == pytest.approx(2.5)


def test_a_later_effect_near_the_bound_passes_on_both_halves_of_the_run():
    step, _ = _run(held_wants=1.0)
    # the typical part keeps more than the stricter bound of its error (the transients keep
    # all of theirs), less outside them: the part score alone rejects it
    assert 0.5 < step["part_score_upper"] <= 0.75 and step["part_score_outside_upper"] <= 0.5
    assert step["significant"] and step.get("held_split")
    off, _ = _run(held_wants=1.0, held_split=False)
    assert not off["significant"]


def test_a_compensation_near_the_bound_stays_out():
    # the held-out half asks for another value than the fitted one: at the fitted value it
    # loses nothing there for sure (the fitted half alone carries the gain)
    drift, _ = _run(held_wants=2.5)
    assert drift["split"]["held_gain_lower"] <= 0.0
    assert not drift["significant"]
    # or the fit pins a bound of its range
    pinned, _ = _run(held_wants=1.0, at_bound=["b:x"])
    assert not pinned["significant"]


def test_an_earlier_choice_on_a_bound_does_not_switch_the_test_off():
    # the selection's own parameter (moc: line_friction's frequency factor) on its bound was
    # there before; only the new effect's parameters pinned on a bound mark a compensation
    earlier, _ = _run(held_wants=1.0, at_bound=["a:y"])
    assert earlier["significant"] and earlier.get("held_split")
    pinned, _ = _run(held_wants=1.0, at_bound=["a:y", "b:x"])
    assert not pinned["significant"]
