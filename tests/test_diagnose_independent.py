"""The diagnosis on data the model did not make: verdicts that survive model-form mismatch.

The data come from the independent truth generator (``tests/truthgen``: hoses lumped into the
volumes, RK4, its own friction, air, end-stop and valve laws), written as logger exports and
read back through the HYDAC reader. Against it the model is never exact (some tens of noise
floors, nearly all in the line transients after valve switchings and end stops), so these
tests hold the diagnosis to what it must say on real measurements: nothing claimed when
nothing is hidden, the hidden effect selected and "explained, with the structural mismatch
left" when one is, and the same answer from a noisy analogue command channel. A few
confounding candidates each keep CI short; ``bringup_scripts/bench_identify.py --truth
lumped`` runs every candidate and every effect.
"""

from __future__ import annotations

import sys

import pytest
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions
from hydraulic_sim_pkg.analysis.identify import run_case
from hydraulic_sim_pkg.sim.config import load_config

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen
    sys.path.insert(0, str(REPO))

from tests.truthgen.source import TruthGenerator

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1200)]

COMPLIANCE_AND_LOSSES = ("entrained_air", "hose_compliance", "line_friction",
                         "valve_time_constant")


@pytest.fixture(scope="module")
def cfg():
    return load_config(CONFIG_DIR / "thesis_ident.yaml")


def test_no_hidden_effect_claims_none_despite_the_mismatch(cfg):
    opt = DiagnoseOptions(candidates=(*COMPLIANCE_AND_LOSSES, "sensor_offset",
                                      "internal_leakage"))
    case = run_case(cfg, None, seed=11, options=opt, truth=TruthGenerator("lumped"))
    assert case.error_before > 5.0, "the two model forms differ: there is mismatch"
    assert not case.claims and case.selected == [], (case.verdict, case.summary)
    # and says so: what is left is the model's form (line transients, numerical, or within
    # 2 % of the signals' levels), not an effect missing from the library
    assert case.verdict == "no effect found", case.summary


def test_an_effect_the_library_lacks_is_not_taken_for_model_form(cfg):
    # a position-dependent friction band (+1.5-2 kN over a part of the stroke) leaves, in the
    # extension's low pressure, a residual of tens of per cent of the level: "not in library"
    opt = DiagnoseOptions(candidates=("viscous_friction", "coulomb_friction", "line_friction",
                                      "sensor_offset"))
    case = run_case(cfg, "friction_band", seed=1, options=opt, truth=TruthGenerator("lumped"))
    assert case.selected == [] and case.verdict == "not in library", (case.verdict,
                                                                      case.summary)


def test_a_lowered_hold_pressure_is_not_excused_as_line_dynamics(cfg):
    # a leak that opens above a threshold pressure (not in the library) lowers the pressure
    # held after the valve closes at the end of the extension: the deviation starts at the
    # switching but persists past any line transient (moc data, the bench's seed 1: 4,700
    # noise floors over the 0.44 s hold, threshold 90.6 bar), so it is not the hoses' water
    # hammer; before, the whole hold lay in the 0.4 s transient window and the verdict was
    # "no effect found" (as it still is with DiagnoseOptions(settle=0.4))
    opt = DiagnoseOptions(candidates=("oil_temperature", "chamber_air", "internal_leakage"))
    case = run_case(cfg, "threshold_leak", seed=108, options=opt, truth=TruthGenerator("moc"))
    assert case.selected == [] and case.verdict == "not in library", (case.verdict,
                                                                      case.summary)


@pytest.mark.parametrize("analog", [False, True], ids=["logged command", "analogue command"])
def test_a_sensor_offset_is_selected_and_explained_with_the_mismatch_left(cfg, analog):
    opt = DiagnoseOptions(candidates=("sensor_offset", "sensor_gain", *COMPLIANCE_AND_LOSSES))
    case = run_case(cfg, "sensor_offset", seed=3, options=opt,
                    truth=TruthGenerator("lumped", analog_command=analog))
    assert case.selected == ["sensor_offset"], (case.verdict, case.summary)
    # "explained", with a few tens of noise floors of structural mismatch left (line
    # transients, and within 2 % of the levels); the mismatch biases the fit a little
    assert case.verdict == "explained", case.summary
    hidden, fitted = case.fitted["sensor_offset"]["offset"]
    assert fitted == pytest.approx(hidden, rel=0.2)


def test_an_internal_leak_is_selected_against_its_confounders(cfg):
    opt = DiagnoseOptions(candidates=("internal_leakage", "external_leakage",
                                      "pump_volumetric_efficiency", "entrained_air"))
    case = run_case(cfg, "internal_leakage", seed=3, options=opt,
                    truth=TruthGenerator("lumped"))
    assert case.ranks["internal_leakage"] == 1
    assert "internal_leakage" in case.selected, (case.verdict, case.summary)
    hidden, fitted = case.fitted["internal_leakage"]["coefficient"]
    assert fitted == pytest.approx(hidden, rel=0.25)


def test_two_hidden_effects_are_both_selected(cfg):
    # a 1.3 bar offset under a leak ten times the plausible minimum: against the baseline
    # the offset ranks near the end (the leak's error hides it), so the forward selection
    # must screen every candidate again on top of the leak to find it
    opt = DiagnoseOptions(candidates=("internal_leakage", "sensor_offset", "sensor_gain",
                                      "viscous_friction", "valve_overlap", "line_friction",
                                      "pump_volumetric_efficiency"))
    case = run_case(cfg, "internal_leakage+sensor_offset", seed=1, options=opt,
                    truth=TruthGenerator("lumped"))
    assert set(case.selected) == {"internal_leakage", "sensor_offset"}, (case.verdict,
                                                                         case.summary)
    assert case.claims, case.summary


LOCALIZED = ("end_cushion", "valve_dead_time", "sensor_lag", "external_leakage")


def _diagnosed(cfg, hidden, seed, candidates):
    """The generator's run with ``hidden`` (drawn as ``identify.run_case`` draws it) and
    the whole diagnosis (its selection steps too)."""
    from hydraulic_sim_pkg.analysis.diagnose import diagnose

    drawn, measured = TruthGenerator("lumped").draw_and_measure(hidden, seed)
    return drawn, diagnose(measured, cfg, DiagnoseOptions(candidates=candidates))


def test_an_end_cushion_is_selected_on_the_windows_it_acts_in(cfg):
    # the cushions act in the last centimetres of each stroke: one end's arrival falls in a
    # fitted block, the other's in a held-out one, and the block bootstrap's bound on the
    # gain (0.97 point, 0.06 bound) does not see it; the localized test does
    drawn, diag = _diagnosed(cfg, ["end_cushion"], 310, LOCALIZED)
    assert [s["effect"] for s in diag.selected] == ["end_cushion"], diag.summary
    assert diag.verdict == "explained", diag.summary
    step = diag.steps[0]
    assert step["gain_lower"] < 0.5 and step["localized"]["holds"], step
    fitted = diag.selected[0]["params"]["damping"]
    assert fitted == pytest.approx(drawn["end_cushion"]["damping"], rel=0.1)


def test_an_end_cushion_that_removes_a_part_of_the_error_is_explained(cfg):
    # a cushion fitted right on data whose end stops ring otherwise: it removes 76 % of
    # the run's squared error (bound 0.23) and 72 % of its windows' error above the noise;
    # the rest there is the end stops' line transients, which also pull the damping to
    # another value (52.5e3 against 65.8e3 outside them: consistency() fails). Before,
    # "not in library", with the damping fitted to 3 %
    drawn, diag = _diagnosed(cfg, ["end_cushion"], 411, LOCALIZED)
    assert [s["effect"] for s in diag.selected] == ["end_cushion"], diag.summary
    assert diag.verdict == "explained", diag.summary
    step = diag.steps[0]
    assert not step["consistency"]["consistent"] and step["localized"]["holds"], step
    fitted = diag.selected[0]["params"]["damping"]
    assert fitted == pytest.approx(drawn["end_cushion"]["damping"], rel=0.1)



def test_an_end_cushion_fitted_at_another_command_timing_is_judged_where_the_run_asks(cfg):
    # the bench's lumped seed 13 (66.9e3 N s/m): the fitted blocks set the damping to
    # 71.3e3 at the command's timing 0, where the run outside the line transients asks for
    # 68.7e3 at -75 us (outside_honoured fails: 0.84 of the squared error removed, bound
    # 0.26), and the localized test was not tried: "not in library". Judged at the fit's
    # point that the whole run asks for (selection._footprint_refit), it holds
    case = run_case(cfg, "end_cushion", 13 * 101 + 7, DiagnoseOptions(candidates=LOCALIZED),
                    truth=TruthGenerator("lumped"), own_streams=True)
    assert case.selected == ["end_cushion"] and case.verdict == "explained", case.summary
    step = case.steps[0]
    assert not step["outside_honoured"] and step["localized"]["holds"], step
    hidden, fitted = case.fitted["end_cushion"]["damping"]
    assert fitted == pytest.approx(hidden, rel=0.1)


def test_a_sensor_lag_whose_switchings_were_held_out_is_selected(cfg):
    # the bench's lumped seed 8 (6.5 ms): the valve switchings where a lag acts fell into
    # held-out blocks but one small one, the fitted blocks set it to 13.2 ms, and it failed
    # the localized test there (nothing selected); set on every window where it acts, the
    # held-out switchings' own choice, it holds
    case = run_case(cfg, "sensor_lag", 8 * 101 + 7, DiagnoseOptions(candidates=LOCALIZED),
                    truth=TruthGenerator("lumped"), own_streams=True)
    assert case.selected == ["sensor_lag"] and case.verdict == "explained", case.summary
    step = case.steps[0]
    assert step["localized"]["holds"] and "set_on_footprint" in step["localized"], step
    assert not step["localized"]["at_fitted_value"]["holds"], step
    hidden, fitted = case.fitted["sensor_lag"]["time_constant"]
    assert fitted == pytest.approx(hidden, rel=0.1)

def test_nothing_hidden_gives_no_localized_claim(cfg):
    _, diag = _diagnosed(cfg, [], 310, LOCALIZED)
    assert diag.selected == [] and diag.verdict == "no effect found", diag.summary
    assert not any(s.get("localized", {}).get("holds") for s in diag.steps)


def test_a_dead_time_under_a_pump_slip_is_not_read_as_a_spool_lag(cfg):
    # under a pump slip the dead time trades against the slip (both put the rod behind);
    # the least squares saw no Jacobian column for a delay counted in whole exchange steps
    # and left it at its scan point, and the spool's time constant was selected instead
    opt = DiagnoseOptions(candidates=("pump_volumetric_efficiency", "valve_dead_time",
                                      "valve_time_constant"))
    case = run_case(cfg, "pump_volumetric_efficiency+valve_dead_time", seed=108, options=opt,
                    truth=TruthGenerator("lumped"))
    assert sorted(case.selected) == ["pump_volumetric_efficiency", "valve_dead_time"], \
        case.summary
    assert case.verdict == "explained", case.summary


FRICTION_LAWS = ("stribeck_friction", "viscous_friction", "lugre_friction",
                 "seal_pressure_friction")


def test_a_stribeck_law_under_a_dead_time_is_not_taken_for_a_viscous_force(cfg):
    # lumped seed 9 of the pairs bench: a Stribeck law (F_c 354 N) under a 124.8 ms valve
    # dead time. On top of the dead time the Stribeck law held to the force balance kept
    # the joint least squares' dead time of 128 ms (whole-run error 87.7 noise floors, 56.9
    # at 124.8 ms) and a viscous force, which misses the balance by ~80 N, was selected;
    # force_balance.balance_fit now chooses the dead time again with the law balanced
    opt = DiagnoseOptions(candidates=("valve_dead_time", "valve_time_constant",
                                      *FRICTION_LAWS))
    case = run_case(cfg, "stribeck_friction+valve_dead_time", 9 * 101 + 7, options=opt,
                    truth=TruthGenerator("lumped"), own_streams=True)
    assert sorted(case.selected) == ["stribeck_friction", "valve_dead_time"], case.summary
    hidden, fitted = case.fitted["stribeck_friction"]["coulomb_force"]
    assert fitted == pytest.approx(hidden, rel=0.1)
    hidden, fitted = case.fitted["valve_dead_time"]["dead_time"]
    assert fitted == pytest.approx(hidden, rel=0.02)


def _assert_both_explained(case, fits: dict[str, tuple[str, float]]) -> None:
    """Exactly the hidden effects selected, "explained", each ``effect: (param, rel)``
    fitted within ``rel`` of its hidden value."""
    assert sorted(case.selected) == sorted(fits), case.summary
    assert case.verdict == "explained", case.summary
    for effect, (param, rel) in fits.items():
        hidden, fitted = case.fitted[effect][param]
        assert fitted == pytest.approx(hidden, rel=rel), (effect, param)


def test_two_effects_that_mask_each_other_alone_are_selected_as_a_pair(cfg):
    # lumped seed 8 of the pairs bench: an external leak (7.05e-13 m^3/(s Pa)) with a valve
    # time constant of 14.0 ms. Alone each removes 25 % and 8 % of the error, neither
    # significantly; the pair removes 91 % (lower bound 81 %), but the time constant on top
    # of the leak's own fit "only" 88 % with a lower bound of 43 %, under the later rounds'
    # strong-gain bound of 50 %: nothing was selected ("not in library").
    # selection._step: a later step with a strong gain needs a lower bound above zero only
    opt = DiagnoseOptions(candidates=("external_leakage", "valve_time_constant",
                                      "valve_dead_time", "chamber_air", "internal_leakage"))
    case = run_case(cfg, "external_leakage+valve_time_constant", 8 * 101 + 7, options=opt,
                    truth=TruthGenerator("lumped"), own_streams=True)
    _assert_both_explained(case, {"external_leakage": ("coefficient_a", 0.1),
                                  "valve_time_constant": ("time_constant", 0.1)})
    masked = [s for s in case.swaps if s.get("part_score_on_second") is not None]
    assert any(s["better"] for s in masked), masked


def test_a_lugre_law_under_air_is_selected_or_named_beside_the_seal_force(cfg):
    # lumped seed 9 of the pairs bench: LuGre (F_c 136 N, sigma2 2542 N s/m) under 0.63 %
    # entrained air. On top of the air the seal force and LuGre both meet the force balance
    # (two steady parameters each, one speed per direction) and leave 58.0 and 58.5 noise
    # floors held out; the seal force was selected with no word of LuGre. Either answer is
    # honest only with the other named: diagnose._round_rows gives the later round's laws
    # to the look-alike test
    opt = DiagnoseOptions(candidates=("entrained_air", "chamber_air", "valve_time_constant",
                                      *FRICTION_LAWS))
    case = run_case(cfg, "lugre_friction+entrained_air", 9 * 101 + 7, options=opt,
                    truth=TruthGenerator("lumped"), own_streams=True)
    air = {"entrained_air", "chamber_air"} & set(case.selected)
    assert air and len(case.selected) == 2, case.summary
    law = (set(case.selected) - air).pop()
    assert law in FRICTION_LAWS, case.summary
    if law != "lugre_friction":
        assert "cannot be told from lugre_friction on top of the same effects" in \
            case.summary, case.summary


def test_a_small_leak_under_a_dead_time_is_selected_on_its_strong_gain(cfg):
    # lumped seed 10 of the pairs bench: an internal leak of 5.6e-13 m^3/(s Pa) under a
    # 59 ms valve dead time. On top of the dead time the leak removes 87 % of what is left,
    # but its evidence lies in a few blocks (lower bound 30 %, part score upper 0.75): the
    # dead time alone was selected. selection._step: a later step's strong gain needs a
    # lower bound above zero only (DiagnoseOptions.strong_gain_lower_next)
    opt = DiagnoseOptions(candidates=("valve_dead_time", "valve_time_constant",
                                      "internal_leakage", "external_leakage",
                                      "hose_compliance"))
    case = run_case(cfg, "internal_leakage+valve_dead_time", 10 * 101 + 7, options=opt,
                    truth=TruthGenerator("lumped"), own_streams=True)
    _assert_both_explained(case, {"internal_leakage": ("coefficient", 0.2),
                                  "valve_dead_time": ("dead_time", 0.02)})


def test_a_dead_time_that_leaves_a_quarter_of_the_lags_error_replaces_it(cfg):
    # lumped seed 11 of the singles bench: a 26.1 ms valve dead time. The spool lag leads
    # the first round on the typical part (0.13 against 1.31) but leaves 241 noise floors
    # held out against the dead time's 64; outside the transients the dead-time model's
    # extension runs 0.4 mm behind the data (the oil the two models' pump lines spill over
    # the relief while the valve is shut differs), so the exchange's bound there failed and
    # the lag was reported "explained". selection.swap_test: DiagnoseOptions.exchange_dominant
    opt = DiagnoseOptions(candidates=("valve_dead_time", "valve_time_constant",
                                      "valve_overlap", "hose_compliance"))
    case = run_case(cfg, "valve_dead_time", 11 * 101 + 7, options=opt,
                    truth=TruthGenerator("lumped"), own_streams=True)
    assert case.selected == ["valve_dead_time"], case.summary
    assert case.verdict == "explained", case.summary
    hidden, fitted = case.fitted["valve_dead_time"]["dead_time"]
    assert fitted == pytest.approx(hidden, rel=0.1)


def test_a_leak_of_another_law_is_not_explained_by_the_librarys_leak(cfg):
    # lumped seed 11 of the not-in-library bench: an external leak that opens above 48 bar.
    # external_leakage removes 96 % of the squared error, in a few blocks, and leaves the
    # typical part outside the line transients 2.2 times its error; it was selected on its
    # strong gain and reported "explained". selection._step: DiagnoseOptions.max_outside_growth
    opt = DiagnoseOptions(candidates=("external_leakage", "oil_temperature", "sensor_gain"))
    case = run_case(cfg, "threshold_leak", 11 * 101 + 7, options=opt,
                    truth=TruthGenerator("lumped"), own_streams=True)
    assert case.verdict == "not in library", case.summary
    assert "external_leakage removes" in case.summary and "another law" in case.summary
