"""What remains once only a structural effect is selected: the piston's force balance.

On the distributed-line generator (``tests/truthgen``, ``moc``: hoses with laminar and
frequency-dependent wall friction) the model without ``line_friction`` selects it on every
run, and it removes ~90 % of the error whatever else is missing. A line loss moves both port
pressures so that the piston's force balance in steady motion holds
(``analysis.remainder``); a friction or a load the model lacks does not. So a run with a
force left beside ``line_friction`` alone is not "explained" (``diagnose.
structural_remainder``), and a friction law screened on top of it starts from that force
(``hints.force_hints``). The generator's draws of the bench's seed 5 (``seed * 101 + 7``);
one or two candidates each keep CI short.
"""

from __future__ import annotations

import sys

import pytest
from balance_helpers import lacking
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions
from hydraulic_sim_pkg.analysis.hints import force_hints
from hydraulic_sim_pkg.analysis.identify import run_case
from hydraulic_sim_pkg.sim.config import load_config

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen
    sys.path.insert(0, str(REPO))

from tests.truthgen.source import TruthGenerator

SEED = 5 * 101 + 7


@pytest.fixture(scope="module")
def cfg():
    return load_config(CONFIG_DIR / "thesis_ident.yaml")


def test_friction_laws_start_from_the_force_balance():
    # the force the model lacks against the motion at two speeds (moc seed 5 with a hidden
    # Stribeck law, F_c 153 N, its viscous term 1000 N s/m): 262 N at 0.109 m/s extending,
    # 326 N at 0.172 m/s retracting
    rem = {"extension": {"force_n": 262.4, "speed_m_s": 0.1086, "pressure_a_pa": 4.3e5,
                         "pressure_b_pa": 4.3e5},
           "retraction": {"force_n": 326.0, "speed_m_s": 0.1717, "pressure_a_pa": 9.9e6,
                          "pressure_b_pa": 1.64e7}}
    (stribeck,) = force_hints("stribeck_friction", rem)
    assert stribeck["coulomb_force"] == pytest.approx(153.2, abs=2.0)
    (lugre,) = force_hints("lugre_friction", rem)  # a level and a slope through both
    assert lugre["coulomb_force"] == pytest.approx(153.2, abs=2.0)
    assert lugre["viscous_coefficient"] == pytest.approx(1000.0, rel=0.02)
    (viscous,) = force_hints("viscous_friction", rem)
    assert 1500.0 < viscous["coefficient"] < 2500.0
    # nothing missing against the motion: no hint
    none = {d: {**v, "force_n": -2.0} for d, v in rem.items()}
    assert force_hints("stribeck_friction", none) == []
    assert force_hints("internal_leakage", rem) == []


def test_a_law_with_one_steady_parameter_that_meets_the_force_balance_leads():
    # moc seed 6 of the bench on top of line_friction, a hidden Stribeck law (F_c 145.3 N,
    # b 1000 N s/m): the balance lacks 254 N extending, 318 N retracting; the seal force
    # (level and pressure coefficient: two steady parameters, it meets any two forces) led
    # by part score, held-out error 39.84 against Stribeck's 39.00 and viscous 38.75
    from hydraulic_sim_pkg.analysis.force_balance import balance_misfit, prefer_balanced_law

    rem = lacking(254.0, 318.0)
    assert balance_misfit("stribeck_friction", rem) == pytest.approx(2.0, abs=1.5)
    assert balance_misfit("viscous_friction", rem) > 20.0  # b v cannot meet both
    assert balance_misfit("seal_pressure_friction", rem) is None  # meets any pair
    rows = [{"effect": f"line_friction+{n}", "error_after": e, "refined": True}
            for n, e in (("seal_pressure_friction", 39.84), ("viscous_friction", 38.75),
                         ("stribeck_friction", 39.00), ("lugre_friction", 38.17))]
    opt = DiagnoseOptions()
    out = prefer_balanced_law([dict(r) for r in rows], rem, {}, opt)
    assert [r["effect"] for r in out][:2] == ["line_friction+stribeck_friction",
                                              "line_friction+seal_pressure_friction"]
    assert "one steady parameter" in out[0]["force_balance"]
    # not when it leaves more held-out error than the leader
    worse = [dict(r, error_after=40.5) if "stribeck" in r["effect"] else dict(r) for r in rows]
    assert [r["effect"] for r in prefer_balanced_law(worse, rem, {}, opt)] == [
        r["effect"] for r in rows]
    # a viscous force hidden (b 2300 N s/m: 258 / 396 N): the viscous law, not Stribeck
    rem = lacking(258.0, 396.0)
    rows = [{"effect": n, "error_after": e, "refined": True}
            for n, e in (("stribeck_friction", 43.98), ("seal_pressure_friction", 43.36),
                         ("viscous_friction", 42.55))]
    assert prefer_balanced_law([dict(r) for r in rows], rem, {}, opt)[0]["effect"] == \
        "viscous_friction"
    # nothing lacking (a no-effect run leaves ~3 N): the order stays
    rows = [{"effect": n, "error_after": e, "refined": True}
            for n, e in (("seal_pressure_friction", 40.0), ("stribeck_friction", 39.0))]
    assert [r["effect"] for r in prefer_balanced_law(rows, lacking(3.0, 2.0), {}, opt)] == [
        "seal_pressure_friction", "stribeck_friction"]


def _fit(effect: str, err: float, params: dict) -> dict:
    return {"effect": effect, "error_after": err, "params": params, "refined": True,
            "sims": 10, "seconds": 1.0, "explanation": "", "signature": ""}


def test_a_structural_effect_is_reported_apart_and_the_rest_ranked_on_top_of_it():
    from hydraulic_sim_pkg.analysis.model_form import missing_ranking, verdict_apart
    from hydraulic_sim_pkg.analysis.selection import _entry

    first = [_entry(_fit("line_friction", 40.0, {"resistance_factor": 1.2}), 300.0),
             _entry(_fit("valve_overlap", 120.0, {"overlap": 0.1}), 300.0),
             _entry(_fit("sensor_gain", 150.0, {"gain_error": 0.03}), 300.0)]
    beside = ("line_friction", [
        _fit("line_friction+sensor_gain", 5.0, {"sensor_gain:gain_error": 0.028,
                                                "line_friction:resistance_factor": 1.1}),
        _fit("line_friction+valve_overlap", 35.0, {"valve_overlap:overlap": 0.01,
                                                   "line_friction:resistance_factor": 1.2})],
        40.0)
    rows = missing_ranking(first, ["line_friction"], beside)
    assert [r["effect"] for r in rows] == ["sensor_gain", "valve_overlap"]
    assert rows[0]["params"] == {"gain_error": 0.028}
    assert rows[0]["model_form"] == {"line_friction:resistance_factor": 1.1}
    assert rows[0]["error_before"] == 40.0 and rows[0]["error_removed_percent"] == 87.5
    assert "span" in rows[0]["explanation"]  # the effect's own, not the pair's
    # no round on top of it (nothing left to screen): the first ranking without it
    assert [r["effect"] for r in missing_ranking(first, ["line_friction"], None)] == [
        "valve_overlap", "sensor_gain"]
    form = {"effect": "line_friction", "params": {"resistance_factor": 1.1},
            "explanation": "wall friction"}
    gain = {"effect": "sensor_gain", "params": {"gain_error": 0.028}, "explanation": "gain"}
    # only model form selected: no missing effect is claimed
    v, summary, missing, model_form = verdict_apart("explained", "missing: line_friction",
                                                    [form], 300.0, 40.0)
    assert v == "no effect found" and missing == [] and model_form == [form]
    assert "model form: the model lacks line_friction" in summary
    # beside a missing effect the verdict stays, and both are named
    v, summary, missing, model_form = verdict_apart("explained", "missing: sensor_gain",
                                                    [form, gain], 300.0, 5.0)
    assert v == "explained" and missing == [gain] and model_form == [form]
    assert summary.startswith("missing: sensor_gain") and "line_friction" in summary
    # a force no line loss gives (structural_remainder): something else is missing
    v, *_ = verdict_apart("partly explained", "a force remains", [form], 300.0, 40.0)
    assert v == "partly explained"


def test_the_reported_ranking_leads_with_the_selection_then_the_fits_that_lower_the_error():
    from hydraulic_sim_pkg.analysis.model_form import reported

    rows = [{"effect": "oil_temperature", "error_before": 97.0, "error_after": 132.0},
            {"effect": "external_leakage", "error_before": 97.0, "error_after": 90.0},
            {"effect": "sensor_lag", "error_before": 97.0, "error_after": 41.0},
            {"effect": "valve_overlap", "error_before": 97.0, "error_after": 97.0}]
    lag = {"effect": "sensor_lag"}
    assert [r["effect"] for r in reported(rows, [lag])] == [
        "sensor_lag", "external_leakage", "oil_temperature", "valve_overlap"]
    assert [r["effect"] for r in reported(rows, [])][:2] == ["external_leakage", "sensor_lag"]


def test_a_friction_laws_steady_knobs_are_moved_to_carry_what_the_balance_lacks():
    # what a fitted law leaves of the balance (lumped seed 10, a hidden Stribeck law fitted at
    # F_c 43 N: 51 N extending at 0.109 m/s, 92 N retracting at 0.175 m/s)
    from hydraulic_sim_pkg.analysis.candidate import Knob
    from hydraulic_sim_pkg.analysis.force_balance import _balanced_step, _left

    left = _left(lacking(51.0, 92.0))
    level = Knob("coulomb_force", 0.0, 3000.0, 300.0, False)
    slope = Knob("viscous_coefficient", 0.0, 3e4, 500.0, False)
    # a level alone: the mean of the two (no slope to meet both)
    point = _balanced_step([(level, "level")], {"coulomb_force": 43.0}, left)
    assert point["coulomb_force"] == pytest.approx(43.0 + 71.5)
    # a level and a slope (LuGre's F_c, sigma2): both forces met exactly
    point = _balanced_step([(level, "level"), (slope, "speed")],
                           {"coulomb_force": 43.0, "viscous_coefficient": 500.0}, left)
    b = (92.0 - 51.0) / (0.172 - 0.112)
    assert point["viscous_coefficient"] == pytest.approx(500.0 + b)
    assert point["coulomb_force"] == pytest.approx(43.0 + 51.0 - b * 0.112)
    # within the knob's bounds (a law with too much friction is not taken below zero)
    point = _balanced_step([(level, "level")], {"coulomb_force": 20.0},
                           _left(lacking(-60.0, -40.0)))
    assert point["coulomb_force"] == 0.0
    assert _left({"extension": lacking(1.0, 1.0)["extension"]}) is None  # one direction


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_nothing_hidden_beside_line_friction_claims_nothing(cfg):
    # the hoses' wall friction the model lacks is selected and reported as model form
    # (analysis.model_form), not as a missing effect: "no effect found"
    case = run_case(cfg, None, SEED, DiagnoseOptions(candidates=("line_friction",)),
                    truth=TruthGenerator("moc"))
    assert case.beside == ["line_friction"] and case.selected == [], case.summary
    assert case.verdict == "no effect found" and not case.claims, case.summary
    assert "model form: the model lacks line_friction" in case.summary


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_friction_band_beside_line_friction_is_not_in_library(cfg):
    # a friction band (not in the library) of 1-2 kN over a part of the stroke: before,
    # line_friction alone was selected and the verdict was "explained"
    case = run_case(cfg, "friction_band", SEED, DiagnoseOptions(candidates=("line_friction",)),
                    truth=TruthGenerator("moc"))
    assert case.beside == ["line_friction"] and case.selected == [], case.summary
    assert case.verdict == "not in library", case.summary
    assert "part of the stroke" in case.summary


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_missing_effect_is_ranked_on_top_of_the_model_form(cfg):
    # moc data with a hidden sensor gain error: the hoses' friction the model lacks leads
    # the first ranking; it is reported as model form and the gain error leads the ranking
    # of the missing effects, fitted on top of it (analysis.model_form)
    opt = DiagnoseOptions(candidates=("line_friction", "sensor_gain", "valve_overlap",
                                      "sensor_offset"))
    case = run_case(cfg, "sensor_gain", SEED, opt, truth=TruthGenerator("moc"),
                    own_streams=True)
    assert case.beside == ["line_friction"], case.summary
    assert case.rank == 1 and case.leader == "sensor_gain", (case.ranking, case.summary)
    assert case.rank_first_round and case.rank_first_round > 1, "line_friction led"
    assert case.selected == ["sensor_gain"] and case.verdict == "explained", case.summary
    assert "line_friction" not in [r["effect"] for r in case.ranking]
    hidden, fitted = case.fitted["sensor_gain"]["gain_error"]
    assert fitted == pytest.approx(hidden, rel=0.2)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_dead_time_behind_the_lag_is_tried_in_its_place_once_the_model_form_is_in(cfg):
    # moc seed 12 of the singles bench: a 23.4 ms valve dead time. Without the hoses'
    # friction the spool lag leads the first round (the dead time ranks behind the overlap
    # and the friction laws), line_friction is added on top of it, and the exchange step
    # tried only the first ranking's two best in the lag's place: the lag was reported
    # "explained". selection.swap_step: the effects on the same component are tried too
    opt = DiagnoseOptions(candidates=("valve_time_constant", "valve_dead_time",
                                      "line_friction", "valve_overlap", "viscous_friction",
                                      "seal_pressure_friction", "lugre_friction"))
    _explained_beside_the_model_form(cfg, "valve_dead_time", "dead_time", 12, opt)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_runner_up_that_fails_alone_beside_the_missing_hose_friction_gets_its_path(cfg):
    # moc seed 13 of the singles bench: a 41.9 ms valve dead time. A valve overlap (a
    # stand-in for the hoses' friction) is chosen first; the dead time leaves less held-out
    # error alone (354 noise floors) than the spool lag (359) but fails the first round's
    # test, so the exchange path went through the lag alone: the lag was reported
    # "explained" (selection.exchange_path: the least-error runner-up is tried too, and must
    # pay on top of the second effect's own fit)
    opt = DiagnoseOptions(candidates=("valve_dead_time", "valve_time_constant",
                                      "valve_overlap", "line_friction"))
    case = _explained_beside_the_model_form(cfg, "valve_dead_time", "dead_time", 13, opt)
    assert case.rank == 1, case.ranking


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_beside_the_model_form_a_flow_effect_also_starts_from_its_own_fit(cfg):
    # moc seed 13 of the singles bench: a pump slip (efficiency 0.916). The hoses' friction
    # fitted alone takes 3.5 times the laminar resistance (the rod slower both ways) and is
    # chosen first as the model form; the slip's fit on top of it, that resistance held
    # through the global stage, ended at 3.45, leaving 215 noise floors held out against the
    # slip's 107 alone, and a valve overlap was selected beside the slip
    # (model_form.alone_starts: the slip's own fit with the hoses at their laminar value)
    opt = DiagnoseOptions(candidates=("pump_volumetric_efficiency", "line_friction",
                                      "valve_overlap", "hose_compliance"))
    case = _explained_beside_the_model_form(cfg, "pump_volumetric_efficiency",
                                            "efficiency_at_rated", 13, opt)
    true, fitted = case.fitted["pump_volumetric_efficiency"]["efficiency_at_rated"]
    assert 1.0 - fitted == pytest.approx(1.0 - true, rel=0.05)  # the slip itself


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_model_form_goes_first_when_it_passes_beside_the_first_choice(cfg):
    # moc seed 11 of the singles bench: a 25.4 ms spool time constant. Alone it leads the
    # first round, and line_friction passes there as well; a valve overlap was then chosen
    # on top of the lag, standing in for the hoses' friction, and the run read "partly
    # explained". Chosen first (selection.model_form_first), the hoses' friction is
    # reported as model form and the lag is ranked and refitted on top of it
    opt = DiagnoseOptions(candidates=("valve_time_constant", "line_friction",
                                      "valve_overlap", "valve_dead_time"))
    case = _explained_beside_the_model_form(cfg, "valve_time_constant", "time_constant", 11,
                                            opt)
    assert [s.get("model_form_first") for s in case.steps[:2]] == [
        None, "valve_time_constant"]
    assert case.rank == 1 and case.error_after < 60.0, case.ranking


def _explained_beside_the_model_form(cfg, hidden: str, param: str, seed: int, opt):
    """The moc generator's run of ``hidden`` (bench seed ``seed``) diagnosed with ``opt``:
    ``line_friction`` reported as model form, ``hidden`` alone selected and "explained",
    its ``param`` fitted within 10 %."""
    case = run_case(cfg, hidden, seed * 101 + 7, opt, truth=TruthGenerator("moc"),
                    own_streams=True)
    assert case.beside == ["line_friction"], case.summary
    assert case.selected == [hidden] and case.verdict == "explained", case.summary
    true, fitted = case.fitted[hidden][param]
    assert fitted == pytest.approx(true, rel=0.1)
    return case
