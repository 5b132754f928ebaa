"""Diagnose: find the hidden effect, apply it, watch the error fall; no false alarms.

The identification cases hide every registered effect in turn (``identify.hideable``) with
random plausible parameters (``identify.PLAUSIBLE``), transducer noise, 12-bit quantisation
and a logger offset; every registered effect the config does not enable is then a candidate.
``bringup_scripts/bench_identify.py`` runs the same cases (same seed for its first draw) and
more seeds, and prints the rates.
"""

from __future__ import annotations

import json

import pytest
from conftest import BAGS_DIR, CONFIG_DIR
from hydraulic_sim_pkg.analysis.compare import CompareOptions, compare
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, apply, diagnose
from hydraulic_sim_pkg.analysis.identify import CHANNELS, hideable, run_case
from hydraulic_sim_pkg.analysis.measurement import load_measured
from hydraulic_sim_pkg.analysis.report import write_report
from hydraulic_sim_pkg.analysis.synthetic import measure
from hydraulic_sim_pkg.cli import main
from hydraulic_sim_pkg.sim.config import load_config

IDENT = CONFIG_DIR / "thesis_ident.yaml"
SEED = 108  # the seed bench_identify.py gives its first draw


@pytest.fixture(scope="module")
def ident_cfg():
    return load_config(IDENT)


@pytest.fixture(scope="module")
def cases(ident_cfg):
    return [run_case(ident_cfg, effect, seed=SEED) for effect in hideable(ident_cfg)]


@pytest.mark.slow
@pytest.mark.timeout(2400)
def test_hidden_effects_rank_first_and_their_fit_brings_the_error_to_the_noise(cases):
    table = "\n".join(f"{c.hidden:28s} rank {c.rank} {c.verdict:16s} before {c.error_before:9.3g}"
                      f" held-out {c.error_after} applied {c.error_applied}" for c in cases)
    print(table)
    assert len(cases) >= 18  # every registered effect but the config's own friction
    first = sum(c.rank == 1 for c in cases)
    assert first >= 0.9 * len(cases), table
    assert all(c.rank is not None and c.rank <= 3 for c in cases), table
    leaders = [c for c in cases if c.rank == 1]
    for c in leaders:
        assert c.error_applied is not None, table
        # (a hidden line_friction: "no effect found", reported as model form)
        assert c.explained, table
    # once applied, the error is within 1.5 noise floors for at least 90 % of the leaders
    # (measured: 19 of 19 with chamber_air, the 20th case, LuGre, ranks 3rd behind seal_pressure and
    # Stribeck; it was 85 % before two fixes):
    # valve_dead_time, a delay the valve counts in whole exchange steps, left a stepped error
    # that the polish stopped one step off (34.7 noise floors, 0.4 ms off); the diagnosis now
    # tries the whole steps around the best point (Effect.stepped_params): 1.23, 0.112 s
    # against 0.1122 s hidden (interpolating a fractional delay instead was rougher: 14-19
    # noise floors at 0.1 ms off, not monotone out to 1 ms). entrained_air's error was rough
    # since the pump took the aerated delivery at the last step's pressure (30.5 noise floors
    # at 5e-5 below the true fraction, 5.5 above); solved at the step's own pressure it is
    # smooth (5.5 and 5.6) and the fit lands 6e-6 off: 1.37 applied (5.0 before)
    within = sum(c.error_applied <= 1.5 for c in leaders)
    assert within >= 0.9 * len(leaders), table


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_data_from_a_finer_model_need_the_finer_step(ident_cfg):
    # the data's rig is simulated at 0.1 ms with the logger off the 1 ms grid: the 1 ms model
    # still names the leak, but its own discretisation stays in the residual; at 0.1 ms the
    # leak explains the run to the noise
    truth = load_config(IDENT, ["exchange_step=1e-4"])
    coarse = run_case(ident_cfg, "internal_leakage", seed=SEED, truth=truth)
    assert coarse.rank == 1
    assert coarse.error_applied > 5.0
    fine = run_case(truth, "internal_leakage", seed=SEED, truth=truth)
    assert fine.rank == 1 and fine.verdict == "explained"
    assert fine.error_applied <= 1.5
    fitted = fine.ranking[0]["params_applied"]["coefficient"]
    assert fitted == pytest.approx(fine.params["coefficient"], rel=1e-3)


def test_no_hidden_effect_is_no_false_alarm(ident_cfg):
    syn = measure(ident_cfg, {}, offset=0.17, seed=77, channels=CHANNELS)
    d = diagnose(syn.measured, ident_cfg)
    assert d.verdict == "adequate", d.summary
    assert d.ranking == []


@pytest.mark.slow
def test_an_effect_outside_the_library_is_reported_as_such(ident_cfg):
    # valve overlap hidden, but not among the candidates: nothing may claim to explain it
    syn = measure(ident_cfg, {"valve_overlap": {"overlap": 3.0}}, offset=0.12, seed=5,
                  channels=CHANNELS)
    opt = DiagnoseOptions(candidates=("internal_leakage", "sensor_offset", "viscous_friction",
                                      "valve_dead_time"))
    d = diagnose(syn.measured, ident_cfg, opt)
    assert d.verdict in ("not in library", "partly explained"), d.summary
    if d.verdict == "not in library":
        assert "not in the library" in d.summary


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_shipped_example_names_the_coupling_applies_it_and_the_error_falls(tmp_path):
    cfg = load_config(CONFIG_DIR / "thesis_rig.yaml")
    measured = load_measured(BAGS_DIR / "thesis_hidden_coupling.csv",
                             BAGS_DIR / "thesis_hidden_coupling_map.yaml")
    opt = DiagnoseOptions(candidates=("telescopic_coupling", "internal_leakage",
                                      "sensor_offset", "valve_dead_time"))
    d = diagnose(measured, cfg, opt)
    assert d.ranking[0]["effect"] == "telescopic_coupling"
    assert d.verdict == "explained"
    new = apply(cfg, d.ranking[0], tmp_path / "fixed.yaml")
    assert load_config(tmp_path / "fixed.yaml").enabled_effects() == [
        "coulomb_friction", "telescopic_coupling"]
    shift = d.ranking[0].get("command_shift_applied_s", d.ranking[0]["command_shift_s"])
    after = compare(measured, new, CompareOptions(command_shift=shift))
    assert after.metrics["error"] <= 1.5
    assert after.metrics["error"] < d.baseline.metrics["error"] / 100
    assert after.windows == []
    # what the thesis saw: 11 s in the model, 13 s measured; now the model agrees
    assert after.metrics["timing"]["extension_time_s_model"] == pytest.approx(
        after.metrics["timing"]["extension_time_s_measured"], abs=0.05)


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_diagnose_command_writes_ranking_ledger_and_report(tmp_path, capsys):
    rc = main(["diagnose", "--measured", str(BAGS_DIR / "thesis_hidden_coupling_bag"),
               "--config", str(CONFIG_DIR / "thesis_rig.yaml"), "--out", str(tmp_path),
               "--candidates", "telescopic_coupling", "sensor_offset", "--apply", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ranking"][0]["effect"] == "telescopic_coupling"
    for key in ("effect", "error_before", "error_after", "params", "params_applied",
                "error_after_applied", "uncertainty", "at_bound"):
        assert key in out["ranking"][0]
    assert out["ranking"][0]["at_bound"] == []  # both coupling parameters identified
    assert out["applied"]["error_after"] <= 1.5
    kinds = [json.loads(line)["kind"] for line in
             (tmp_path / "ledger.jsonl").read_text().splitlines()]
    assert kinds == ["compare", "compare", "diagnose"]
    report = write_report(tmp_path)
    html = report.read_text()
    assert html.count("<img") >= 3 and "telescopic_coupling" in html
