"""Look-alikes: a runner-up the run cannot tell from the leader is named, on independent data.

LuGre friction hidden in the lumped truth generator (``tests/truthgen``; bench_identify's
first draw, seed 108: F_c 357 N, F_s 1169 N, sigma2 971 N s/m) and diagnosed with the project's
model, against the one friction law it is known to be confused with: a pressure-dependent
Coulomb seal force. The identification run moves at one speed per direction, and in it the
two laws differ only in the line transients (the retraction's start, the arrival at the
bottom): the static force moves the generator's pressures by at most 0.06 bar for 30 ms
(F_s 600 against 1500 N), and the model's by 0.005 bar (600 against 6000 N): the kernel's
LuGre breaks away at F_s (``tests/test_physics_lugre.py``), but here the pressure rises far
faster than sigma0 v_s and the rod is past v_s before its bristles deflect. Whichever leads,
the answer must be honest: LuGre leads, or it is named as a look-alike with what the run
says where the two fitted models differ. Measured 2026-12-22 with the bristle kernel: LuGre
leads (held-out part score 0.143 against 0.149; before it, the seal force led, 0.141 against
0.145), within the look-alike margin, with the seal force named and the samples where they
differ favouring the seal force (13.7e6 against 15.3e6 squared noise floors): a coin toss
either way, so the test keeps asserting either honest answer, not a winner.
"""

from __future__ import annotations

import pytest
from conftest import generator_diagnosis

SEED = 108  # bench_identify's first draw (seed * 101 + 7)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_lugre_leads_or_is_named_as_a_lookalike_of_the_seal_force():
    # a lighter fit than the default (no Nelder-Mead, shorter polish): the two laws' part
    # scores stay within a few per cent of each other either way
    _, opt, d = generator_diagnosis(["lugre_friction"], SEED,
                                    ("lugre_friction", "seal_pressure_friction"))
    leader = d.first_ranking[0]["effect"]
    print(d.summary, d.lookalikes, [(r["effect"], r["part_score"]) for r in d.first_ranking])
    assert d.selected and d.selected[0]["effect"] == leader, d.summary
    named = {a["effect"] for a in d.lookalikes}
    assert leader == "lugre_friction" or "lugre_friction" in named, (d.summary, d.ranking)
    for a in d.lookalikes:
        assert a["part_score_margin"] <= opt.lookalike_margin
        assert a["samples_where_they_differ"] > 0
        assert a["favours"] in (None, leader, a["effect"])
        assert set(a["held_out_sse_there"]) == {leader, a["effect"]}
        assert a["effect"] in d.summary and "cannot be told from" in d.summary
