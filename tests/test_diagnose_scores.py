"""The diagnosis' scores on hand-made bin sums: what they count and what they leave out."""

from __future__ import annotations

import numpy as np
import pytest
from hydraulic_sim_pkg.analysis.diagnose import consistency, gain, part_score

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

    from hydraulic_sim_pkg.analysis import diagnose

    base = np.full(8, 1e4)
    monkeypatch.setattr(diagnose, "_PARTS", (base, COUNTS, BLOCKS[::2], BLOCKS[1::2]))
    # two candidates whose held-out part scores differ only after the 4th decimal (the
    # ranking rows' rounding): the later one is better, and it must lead both the ranking
    # and the choice of the values applied (before, the rounded sort kept the earlier one)
    bins = [np.full(8, 1e4) * 0.01235, np.full(8, 1e4) * 0.01231]
    scores = [diagnose._held_score(b) for b in bins]
    assert round(scores[0], 4) == round(scores[1], 4) and scores[1] < scores[0]
    fits = [SimpleNamespace(best={"bins": b, "error_after": 1.0}) for b in bins]
    assert min(fits, key=diagnose._rank_key) is fits[1]
    # a forward-selection step judges against what the selection leaves, not the baseline
    left = np.full(8, 1e4) * 0.02
    assert diagnose._held_score(bins[1], left) > scores[1]
