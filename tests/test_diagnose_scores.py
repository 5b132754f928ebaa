"""The diagnosis' scores on hand-made bin sums: what they count and what they leave out."""

from __future__ import annotations

import numpy as np
import pytest
from hydraulic_sim_pkg.analysis.significance import consistency, gain, part_score

BLOCKS = np.array([[0, 1], [2, 3], [4, 5], [6, 7]])  # (outside, inside) bins of 4 blocks
COUNTS = np.full(8, 100.0)  # samples per bin


def test_part_score_is_the_geometric_mean_over_parts_with_error_to_explain():
    base = np.array([1e4, 1e3, 1e4, 1e3, 1e4, 1e3, 150.0, 150.0])  # last block at the noise
    cand = np.array([1e2, 1e3, 1e2, 1e3, 1e2, 1e3, 150.0, 150.0])
    score, _ = part_score(base, cand, COUNTS, BLOCKS)
    out = (1e2 + 100) / (1e4 + 100)  # outside parts fall, inside parts stay
    assert score == pytest.approx(np.sqrt(out * 1.0))
    # the same improvement in a few huge transients and nothing elsewhere scores far worse
    # than in the plain sum of squares
    base2 = np.array([1e3, 1e6, 1e3, 1e3, 1e3, 1e3, 1e3, 1e3])
    cand2 = np.array([1e3, 1e4, 1e3, 1e3, 1e3, 1e3, 1e3, 1e3])
    s2, _ = part_score(base2, cand2, COUNTS, BLOCKS)
    g2, _ = gain(base2, cand2, BLOCKS, np.random.default_rng(0), 200, 0.95)
    assert g2 > 0.98 and s2 > 0.5


def test_bootstrap_bounds_bracket_the_point_estimates():
    rng = np.random.default_rng(1)
    base = rng.uniform(1e3, 1e4, 8)
    cand = base * rng.uniform(0.1, 0.9, 8)
    s, s_up = part_score(base, cand, COUNTS, BLOCKS, rng, 500, 0.95)
    g, g_lo = gain(base, cand, BLOCKS, rng, 500, 0.95)
    assert s <= s_up and g_lo <= g
    assert 0.0 < s < 1.0 and 0.0 < g < 1.0


def test_consistency_flags_a_value_the_rest_of_the_run_rejects():
    # outside parts want x = 1, inside parts x = 3: each is hurt by the other's choice
    hist = []
    for x in np.linspace(0, 4, 9):
        out = 100.0 + 1e4 * (x - 1.0) ** 2
        ins = 100.0 + 1e4 * (x - 3.0) ** 2
        hist.append(({"x": float(x)}, np.array([out, ins] * 4)))
    c = consistency(hist, 0.25)
    assert not c["consistent"]
    assert c["best_outside"]["x"] == 1.0 and c["best_inside"]["x"] == 3.0
    # one value serves both
    same = [(v, np.array([b[0], b[0]] * 4)) for v, b in hist]
    assert consistency(same, 0.25)["consistent"]


def test_ranking_and_applied_leader_share_one_unrounded_key(monkeypatch):
    from types import SimpleNamespace

    from hydraulic_sim_pkg.analysis import evaluation, state

    base = np.full(8, 1e4)
    monkeypatch.setattr(state, "_PARTS", (base, COUNTS, BLOCKS[::2], BLOCKS[1::2]))
    # two candidates whose held-out part scores differ only after the 4th decimal (the
    # ranking rows' rounding): the later one is better, and it must lead both the ranking
    # and the choice of the values applied (before, the rounded sort kept the earlier one)
    bins = [np.full(8, 1e4) * 0.01235, np.full(8, 1e4) * 0.01231]
    scores = [evaluation._held_score(b) for b in bins]
    assert round(scores[0], 4) == round(scores[1], 4) and scores[1] < scores[0]
    fits = [SimpleNamespace(best={"bins": b, "error_after": 1.0}) for b in bins]
    assert min(fits, key=evaluation._rank_key) is fits[1]
    # a forward-selection step judges against what the selection leaves, not the baseline
    left = np.full(8, 1e4) * 0.02
    assert evaluation._held_score(bins[1], left) > scores[1]


def _localized(current, cand, change, counts=COUNTS):
    from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions
    from hydraulic_sim_pkg.analysis.significance import localized_evidence

    return localized_evidence(np.asarray(current, float), np.asarray(cand, float),
                              np.asarray(change, float), counts, BLOCKS[::2], BLOCKS[1::2],
                              DiagnoseOptions())


def test_localized_evidence_holds_for_a_fit_that_predicts_one_held_out_window():
    # an end cushion: it acts in block 0 (fitted) and block 3 (held out) only, outside the
    # transients, and removes there what the model lacked; every other bin is untouched.
    # The block bootstrap over the four blocks cannot be sure of it; its footprint can.
    current = np.array([1e6, 200.0, 500.0, 300.0, 500.0, 300.0, 1e6, 200.0])
    cand = np.array([150.0, 200.0, 500.0, 300.0, 500.0, 300.0, 160.0, 200.0])
    change = np.array([1e6, 0.0, 0.0, 0.0, 0.0, 0.0, 1e6, 0.0])
    loc = _localized(current, cand, change)
    assert loc["held_out_bins"] == 1 and loc["fitted_bins"] == 1
    assert loc["predicted_share"] == pytest.approx(1.0, abs=1e-3)
    assert loc["holds"], loc
    g, g_lo = gain(current, cand, BLOCKS, np.random.default_rng(0), 2000, 0.95)
    assert g > 0.99 and g_lo < 0.5  # what the bootstrap says of the same fit


def test_localized_evidence_refuses_a_change_unrelated_to_what_is_left():
    # the same footprint, but the change is of another shape than the residual there: the
    # held-out window gains little of the squared change it was given (a compensation)
    current = np.array([1e6, 200.0, 500.0, 300.0, 500.0, 300.0, 1e6, 200.0])
    cand = np.array([150.0, 200.0, 500.0, 300.0, 500.0, 300.0, 8e5, 200.0])
    change = np.array([1e6, 0.0, 0.0, 0.0, 0.0, 0.0, 1e6, 0.0])
    loc = _localized(current, cand, change)
    assert loc["predicted_share"] < 0.5 and not loc["predicts"] and not loc["holds"]


def test_localized_evidence_refuses_a_fit_that_helps_one_window_and_hurts_another():
    current = np.array([1e6, 200.0, 500.0, 300.0, 500.0, 300.0, 1e6, 2e3])
    cand = np.array([150.0, 200.0, 500.0, 300.0, 500.0, 300.0, 160.0, 5e4])
    change = np.array([1e6, 0.0, 0.0, 0.0, 0.0, 0.0, 1e6, 5e4])  # acts in the transient too
    loc = _localized(current, cand, change)
    assert loc["worse_bins"] == [7] and not loc["holds"]
    # and one whose footprint is only in held-out blocks was not fitted where it is judged
    change = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e6, 0.0])
    current[0], cand[0] = 500.0, 500.0
    loc = _localized(current, cand, change)
    assert not loc["repeats"] and not loc["holds"]


def test_localized_evidence_holds_where_the_end_stops_line_transients_remain():
    # an end cushion fitted right on data of another line model: its windows hold the end
    # stops' water hammer too, which no cushion removes, so it takes ~70 % of the error
    # above the noise off them (lumped data, seed 4: 0.72), not the 0.75 of a strong gain
    current = np.array([1e6, 200.0, 500.0, 300.0, 500.0, 300.0, 1e6, 200.0])
    cand = np.array([3e5, 200.0, 500.0, 300.0, 500.0, 300.0, 3e5, 200.0])
    change = np.array([7e5, 0.0, 0.0, 0.0, 0.0, 0.0, 7e5, 0.0])
    loc = _localized(current, cand, change)
    assert 0.5 < loc["removed_share"] < 0.75 and loc["removes"] and loc["holds"], loc
    # a fit that takes a sixth off them (a cushion or a leak fitted to no-effect data:
    # 0.13-0.18) does not
    cand = np.array([8.3e5, 200.0, 500.0, 300.0, 500.0, 300.0, 8.3e5, 200.0])
    change = np.array([1.7e5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.7e5, 0.0])
    loc = _localized(current, cand, change)
    assert not loc["removes"] and not loc["holds"], loc


def test_localized_evidence_is_for_effects_that_act_in_a_few_windows():
    # a change in every bin with error: the block bootstrap judges it, not its footprint
    current = np.full(8, 1e6)
    cand = np.full(8, 2e5)
    change = np.full(8, 8e5)
    loc = _localized(current, cand, change)
    assert loc["predicts"] and loc["removes"] and loc["footprint_share"] == 1.0
    assert not loc["local"] and not loc["holds"]


def _history(best_out: float, best_in: float):
    """Points of a one-parameter fit: the bins outside the transients want ``best_out``,
    those inside ``best_in`` (squared error growing away from each)."""
    hist = []
    for x in np.linspace(0.0, 4.0, 9):
        out = 100.0 + 1e4 * (x - best_out) ** 2
        ins = 100.0 + 3e4 * (x - best_in) ** 2
        hist.append(({"x": float(x)}, np.array([out, ins] * 4)))
    return hist


def test_a_localized_fit_may_follow_the_run_outside_the_transients_only():
    from hydraulic_sim_pkg.analysis.significance import outside_honoured

    # the transients (where the line model's form is wrong) want x = 2, the rest x = 1:
    # consistency() calls that inconsistent; the fit at x = 1 follows the rest of the run
    hist = _history(1.0, 2.0)
    assert not consistency(hist, 0.25)["consistent"]
    at_one = {"history": hist, "bins": hist[2][1]}
    assert hist[2][0]["x"] == 1.0 and outside_honoured(at_one, 0.25)
    # a fit pulled to the transients' value: the rest of the run pays for it
    at_two = {"history": hist, "bins": hist[4][1]}
    assert hist[4][0]["x"] == 2.0 and not outside_honoured(at_two, 0.25)


def test_a_later_round_tests_the_fits_that_lower_what_is_left():
    from hydraulic_sim_pkg.analysis.significance import lowering

    left = np.full(8, 1e3)
    # best by part score first, but the first two raise the whole run's error
    trial = [{"effect": "a+worse", "bins": np.r_[np.full(7, 5e2), 1e4]},
             {"effect": "a+same", "bins": left.copy()},
             {"effect": "a+lower", "bins": np.full(8, 9e2)},
             {"effect": "a+none", "bins": None},
             {"effect": "a+lowest", "bins": np.full(8, 2e2)}]
    assert [r["effect"] for r in lowering(trial, left, BLOCKS)] == ["a+lower", "a+lowest"]



def test_the_first_round_tests_the_best_fits_that_lower_the_run_s_error():
    # lumped data, seed 8: the ranking's first two (by the typical part's error) raised the
    # whole run's error, and the hidden sensor lag, 3rd, was never tested
    from hydraulic_sim_pkg.analysis.significance import first_round

    base = np.full(8, 1e3)
    ranked = [{"effect": "oil", "bins": np.r_[np.full(7, 4e2), 1e4]},  # typical part down
              {"effect": "leak", "bins": np.r_[np.full(7, 9e2), 3e3]},
              {"effect": "lag", "bins": np.r_[np.full(7, 1e3), 2e2]},  # one transient
              {"effect": "offset", "bins": np.full(8, 9.9e2)},
              {"effect": "gain", "bins": np.full(8, 9.8e2)}]
    assert [r["effect"] for r in first_round(ranked, base, BLOCKS)] == ["lag", "offset"]
    # none lowers it: the first two all the same (the selection then looks for a pair)
    worse = [{"effect": n, "bins": np.full(8, 2e3)} for n in ("a", "b", "c")]
    assert [r["effect"] for r in first_round(worse, base, BLOCKS)] == ["a", "b"]


def test_a_footprint_the_fitted_blocks_hardly_saw_is_told():
    # lumped data, seed 8: the valve switchings where a sensor lag acts fell mostly into
    # held-out blocks; the lag was fitted on the one small switching the fitted blocks held
    from hydraulic_sim_pkg.analysis.selection import unseen_footprint

    fit, held = BLOCKS[0::2], BLOCKS[1::2]  # blocks 0, 2 fitted; 1, 3 held out
    change = np.zeros(8)
    change[[1, 3, 7]] = [2e2, 5e4, 8e4]  # transient bins of blocks 0, 1, 3
    assert unseen_footprint(change, COUNTS, fit, held)
    change[[1, 5]] = [9e4, 6e4]  # now most of it in fitted blocks 0 and 2
    assert not unseen_footprint(change, COUNTS, fit, held)
    # a change within one noise floor per sample is no footprint: the held-out blocks' four
    # bins of 90 (100 samples each) do not outweigh a fitted bin of 150
    faint = np.array([150.0, 0.0, 90.0, 90.0, 0.0, 0.0, 90.0, 90.0])
    assert not unseen_footprint(faint, COUNTS, fit, held)

def test_a_delay_within_one_exchange_step_is_no_finding(monkeypatch):
    # moc data with the config's line_friction and nothing hidden: a valve dead time of
    # 0.5 ms (its search range's lower bound) took a quarter of the error in the line
    # transients and was claimed; a delay within one exchange step is the model's own
    # timing (the couplings pass waves on at whole steps), not the rig's
    from types import SimpleNamespace

    from hydraulic_sim_pkg.analysis import diagnose as dg
    from hydraulic_sim_pkg.analysis import selection, state

    monkeypatch.setattr(state, "_TARGET", SimpleNamespace(config={"exchange_step": 1e-3}))
    base = np.full(8, 1e4)
    better = np.full(8, 2e2)  # every block loses most of its error: a strong gain
    opt = dg.DiagnoseOptions()

    def step(dead_time: float) -> dict:
        res = {"effect": "valve_dead_time", "params": {"dead_time": dead_time},
               "bins": better, "error_after": 3.0}
        return selection._step(res, base, 10.0, BLOCKS, COUNTS, np.random.default_rng(0), opt)

    assert step(0.05)["significant"], "a 50 ms dead time is a finding"
    short = step(5e-4)
    assert not short["significant"] and "exchange step" in short["note"]
    assert selection.within_time_resolution("valve_dead_time+sensor_offset",
                                     {"valve_dead_time:dead_time": 1e-3,
                                      "sensor_offset:offset": 1e3}, 1e-3) == [
        "valve_dead_time:dead_time"]
    assert not selection.within_time_resolution("valve_dead_time", {"dead_time": 2e-3}, 1e-3)
