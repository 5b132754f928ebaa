"""Nested friction laws: a richer law is named only when held-out data show what it adds.

Coulomb is Stribeck with ``static_force = coulomb_force``; Stribeck is LuGre with rigid
bristles; Coulomb is the seal force without its pressure term (``Effect.nests``). A richer
law fits more parameters and so always gains on the blocks it is fitted on; the diagnosis
(``nesting.prefer_nested``) ranks the simpler one first unless the richer one leaves less
of the typical held-out part's error with confidence (block bootstrap), and names the
richer one as a look-alike the run cannot separate from it.

On the identification run (one speed per direction) a Stribeck breakaway shows only at the
start of the extension, as the energy of the oil column's ringing (lumped truth, F_s 1200
N: 1.3 bar RMS over 50 ms, the model at the true F_s 1.6 bar, at F_s = F_c 0.23 bar); the
ringing's phase is the line model's, so point by point the true F_s fits no better than
none, and neither do LuGre's bristles: the nested law must come first. The static level is
taken from the ringing's energy (``breakaway.fit_breakaway``).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR, generator_diagnosis
from hydraulic_sim_pkg.analysis import diagnose as D
from hydraulic_sim_pkg.analysis import evaluation, nesting, state
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions
from hydraulic_sim_pkg.physics.effects.base import nested_effects
from hydraulic_sim_pkg.sim.config import load_config

SEED = 108  # bench_identify's first draw (seed * 101 + 7)


def test_the_friction_laws_declare_what_they_nest():
    # LuGre's fitted knobs (F_c, F_s, v_s, sigma2) hold Stribeck's curve (whose b is not
    # fitted: it holds no viscous law) and, at F_c = F_s = 0, a viscous force
    assert nested_effects("lugre_friction") == {"stribeck_friction", "coulomb_friction",
                                                "viscous_friction"}
    assert nested_effects("stribeck_friction") == {"coulomb_friction"}
    assert nested_effects("seal_pressure_friction") == {"coulomb_friction"}
    assert nested_effects("coulomb_friction") == set()
    assert nesting._nests("lugre_friction", "stribeck_friction")
    assert nesting._nests("lugre_friction", "coulomb_friction")  # transitively
    assert nesting._nests("a+lugre_friction", "a+stribeck_friction")  # a forward-selection step
    assert not nesting._nests("stribeck_friction", "lugre_friction")
    assert not nesting._nests("seal_pressure_friction", "stribeck_friction")
    assert "rigid bristles" in nesting._nest_limit("lugre_friction", "coulomb_friction")
    assert "F = sigma2 v" in nesting._nest_limit("lugre_friction", "viscous_friction")


def test_each_of_two_nested_laws_starts_at_the_others_fitted_point():
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml")
    names = ("viscous_friction", "stribeck_friction", "lugre_friction",
             "seal_pressure_friction")
    cands = {c.effect: c for c in D.candidates(cfg, DiagnoseOptions(candidates=names))}
    lugre, stribeck = cands["lugre_friction"], cands["stribeck_friction"]
    # the richer law at the nested one's limit: a viscous force is LuGre without a Coulomb
    # level (at the knobs' lower ends) and sigma2 = b; the command timing goes along
    viscous_fit = {"coefficient": 3826.0, evaluation.SHIFT: 1e-4}
    point = nesting.nest_point(viscous_fit, "viscous_friction", lugre, cfg)
    low = {k.name: k.lo for k in lugre.knobs}
    assert point["viscous_coefficient"] == 3826.0 and point[evaluation.SHIFT] == 1e-4
    assert point["coulomb_force"] == low["coulomb_force"]
    assert point["static_force_excess"] == low["static_force_excess"]
    # a Stribeck fit in LuGre: the same curve, sigma2 = the Stribeck law's own b (1000)
    stribeck_fit = {"coulomb_force": 216.0, "static_force_excess": 889.0,
                    "stribeck_velocity": 0.0015}
    assert nesting.nest_point(stribeck_fit, "stribeck_friction", lugre, cfg) == {
        **stribeck_fit, "viscous_coefficient": 1000.0}
    # and back: the nested law at the richer one's curve (its own limit values dropped)
    lugre_fit = {"coulomb_force": 375.0, "static_force_excess": 1213.0,
                 "stribeck_velocity": 0.054, "viscous_coefficient": 69.0}
    assert nesting.nest_point(lugre_fit, "lugre_friction", stribeck, cfg) == {
        "coulomb_force": 375.0, "static_force_excess": 1213.0, "stribeck_velocity": 0.054}
    assert nesting.nest_point(lugre_fit, "lugre_friction", cands["viscous_friction"], cfg) == {
        "coefficient": 69.0}
    # laws that do not nest each other have no such point
    assert nesting.nest_point(stribeck_fit, "stribeck_friction",
                        cands["seal_pressure_friction"], cfg) is None


def _with_parts(n_blocks: int, base: np.ndarray):
    counts = np.full(2 * n_blocks, 100.0)
    blocks = np.array([[2 * k, 2 * k + 1] for k in range(n_blocks)])
    return (base, counts, blocks[0::2], blocks[1::2])


def test_a_richer_law_must_be_significantly_better_on_held_out_blocks(monkeypatch):
    rng = np.random.default_rng(1)
    n = 16
    simple = 1000.0 * (1.0 + rng.random(2 * n))
    # a little better on average, much worse in one held-out block: not significant
    noisy = simple * 0.97
    noisy[2 * 3] = simple[2 * 3] * 1.6
    # better in every held-out block: significant
    better = simple * 0.6
    monkeypatch.setattr(state, "_PARTS", _with_parts(n, simple * 2.0))
    opt = DiagnoseOptions(bootstrap=500)
    fits = [("lugre_friction", noisy, 0.50), ("stribeck_friction", simple, 0.51)]
    order = nesting.prefer_nested(fits, None, opt)
    assert [o[0] for o in order] == ["stribeck_friction", "lugre_friction"]
    note = order[0][1]
    assert note["nested_in"] == "lugre_friction" and note["part_score_upper"] >= 1.0
    fits = [("lugre_friction", better, 0.3), ("stribeck_friction", simple, 0.51)]
    logged: list[str] = []
    order = nesting.prefer_nested(fits, None, opt, logged.append)
    assert [o[0] for o in order] == ["lugre_friction", "stribeck_friction"]
    assert all(o[1] is None for o in order)
    # the held-out score of the pair is logged when the richer law earns its place too
    # (on independent data it did, against a Stribeck fit stuck at the wrong v_s)
    assert len(logged) == 1 and "significantly better" in logged[0]
    assert "part score 0.6" in logged[0]
    # the richer law goes behind the simpler one; a third law between them keeps its place
    fits = [("lugre_friction", noisy, 0.50), ("seal_pressure_friction", better, 0.505),
            ("stribeck_friction", simple, 0.51)]
    assert [o[0] for o in nesting.prefer_nested(fits, None, opt)] == [
        "seal_pressure_friction", "stribeck_friction", "lugre_friction"]
    # laws that do not nest each other and that the part score cannot tell apart go by the
    # held-out squared error (nesting.lookalike_laws: noisy leaves more in one block)
    fits = [("seal_pressure_friction", noisy, 0.50), ("stribeck_friction", simple, 0.51)]
    assert [o[0] for o in nesting.prefer_nested(fits, None, opt)] == [
        "stribeck_friction", "seal_pressure_friction"]
    # ... but keep the part-score order when the better one is so with confidence
    fits = [("seal_pressure_friction", better, 0.3), ("stribeck_friction", simple, 0.51)]
    assert [o[0] for o in nesting.prefer_nested(fits, None, opt)] == [
        "seal_pressure_friction", "stribeck_friction"]


def test_lookalike_friction_laws_go_by_the_held_out_squared_error(monkeypatch):
    # two friction laws that are the same model but in a few windows (the motion onsets,
    # where a breakaway or a speed-proportional force shows): one scores a little better by
    # the part score (the geometric mean over parts, which discounts a few windows), the
    # other leaves clearly less error in the few held-out bins where they differ. Lumped
    # data, seed 8: Stribeck hidden, the seal force at its pressure coefficient's bound
    # (a Coulomb level) led by part score 0.376 against 0.382, held-out error 43.4 against
    # 42.7 noise floors
    rng = np.random.default_rng(2)
    n = 16
    base = 4000.0 * (1.0 + rng.random(2 * n))
    onsets = [2 * k + 1 for k in (1, 5)]  # two held-out onsets: transients, large errors
    base[onsets] *= 30.0
    coulomb = 0.4 * base  # nearly the same model everywhere ...
    breakaway = coulomb * 1.03
    breakaway[onsets] = 0.85 * coulomb[onsets]  # ... but at the onsets, where it removes more
    monkeypatch.setattr(state, "_PARTS", _with_parts(n, base))
    opt = DiagnoseOptions(bootstrap=500)
    score = {name: evaluation.part_score(base, bins, *state._PARTS[1:2], state._PARTS[3])[0]
             for name, bins in (("seal", coulomb), ("stribeck", breakaway))}
    assert score["seal"] < score["stribeck"]  # the part score alone puts the seal force first
    fits = [("valve_overlap", 0.2 * base, 0.2),  # a better non-friction candidate keeps its
            ("seal_pressure_friction", coulomb, score["seal"]),  # place
            ("internal_leakage", 0.41 * base, 0.41),
            ("stribeck_friction", breakaway, score["stribeck"])]
    logged: list[str] = []
    order = [o[0] for o in nesting.prefer_nested(fits, None, opt, logged.append)]
    assert order == ["valve_overlap", "stribeck_friction", "internal_leakage",
                     "seal_pressure_friction"]
    assert any("look-alike laws: stribeck_friction ahead of seal_pressure_friction" in m
               for m in logged)
    # the same two after a selection (a later round's joint candidates), ordered alike;
    # laws on top of another selection are not in the group
    fits = [("line_friction+seal_pressure_friction", coulomb, score["seal"]),
            ("line_friction+stribeck_friction", breakaway, score["stribeck"]),
            ("valve_overlap+viscous_friction", 0.1 * coulomb, score["seal"] * 1.5)]
    order = [o[0] for o in nesting.prefer_nested(fits, None, opt)]
    assert order == ["line_friction+stribeck_friction", "line_friction+seal_pressure_friction",
                     "valve_overlap+viscous_friction"]
    # a richer law with less squared error but not significantly better stays behind the
    # law it nests (the nested rule has the last word)
    fits = [("stribeck_friction", coulomb, score["seal"]),
            ("lugre_friction", breakaway, score["stribeck"])]
    order = nesting.prefer_nested(fits, None, opt)
    assert [o[0] for o in order] == ["stribeck_friction", "lugre_friction"]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_stribeck_in_independent_data_is_not_taken_for_lugre():
    # (the nested rule on the laws as the least squares fits them: held to the force
    # balance, balance_fit, this light fit's Stribeck gets F_c 354 N for 357 but leaves
    # 38.69 held-out noise floors against 36.96, and LuGre leads by a hair, upper bound 0.998)
    hidden, _, d = generator_diagnosis(["stribeck_friction"], SEED,
                                       ("stribeck_friction", "lugre_friction"),
                                       bootstrap=1000, balance_fit=False)
    print(d.summary, [(r["effect"], r["part_score"], r.get("nested")) for r in d.first_ranking])
    first, second = d.first_ranking[0], d.first_ranking[1]
    assert first["effect"] == "stribeck_friction", d.summary
    if second["part_score"] < first["part_score"]:  # LuGre scored better, yet not enough
        assert first["nested"]["nested_in"] == "lugre_friction"
        assert first["nested"]["part_score_upper"] >= 1.0
        assert "nested in lugre_friction" in d.summary and "--advise" in d.summary
    assert d.selected and d.selected[0]["effect"] == "stribeck_friction"
    # the breakaway found from the ringing at the extension's start (pointwise the fit
    # landed on 151 N for the hidden 1169 N)
    fit = first["params"]
    assert first["breakaway"]["param"] == "static_force", first
    assert 1.5 * fit["coulomb_force"] < fit["static_force"] < 3.0 * hidden[
        "stribeck_friction"]["static_force"], fit


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_viscous_force_is_not_taken_for_lugre():
    # bench_identify's lumped draw of seed 5 (b = 4199 N s/m): LuGre at F_c ~ 0 is a viscous
    # force, and fitted with its Coulomb and breakaway levels free it scored 0.0767 against
    # the viscous law's 0.0768 (held-out part score of the pair 0.998, upper bound 1.075):
    # before LuGre declared that it nests the viscous law, it was named
    hidden, _, d = generator_diagnosis(["viscous_friction"], 5 * 101 + 7,
                                       ("viscous_friction", "lugre_friction"))
    print(d.summary, [(r["effect"], r["part_score"], r.get("nested")) for r in d.first_ranking])
    first = d.first_ranking[0]
    assert first["effect"] == "viscous_friction", d.summary
    assert d.selected and d.selected[0]["effect"] == "viscous_friction"
    b = hidden["viscous_friction"]["coefficient"]
    assert 0.7 * b < first["params"]["coefficient"] < 1.3 * b, first["params"]
