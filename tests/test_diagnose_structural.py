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


def _lacking(ext: float, ret: float) -> dict:
    """A force remainder (remainder.force_remainder) of ``ext`` / ``ret`` N against the
    motion at the rig's two speeds, a level over the whole stroke."""
    out: dict = {"sigma_force_n": 10.0}
    for d, f, v, pa, pb, level in (("extension", ext, 0.112, 4.3e5, 4.3e5, 1.7e3),
                                   ("retraction", ret, 0.172, 9.9e6, 1.64e7, 9.8e4)):
        out[d] = {"force_n": f, "speed_m_s": v, "pressure_a_pa": pa, "pressure_b_pa": pb,
                  "force_level_n": level,
                  "bands": [[0.05 * i, 0.05 * (i + 1), f] for i in range(8)]}
    return out


def test_a_law_with_one_steady_parameter_that_meets_the_force_balance_leads():
    # moc seed 6 of the bench on top of line_friction, a hidden Stribeck law (F_c 145.3 N,
    # b 1000 N s/m): the balance lacks 254 N extending, 318 N retracting; the seal force
    # (level and pressure coefficient: two steady parameters, it meets any two forces) led
    # by part score, held-out error 39.84 against Stribeck's 39.00 and viscous 38.75
    from hydraulic_sim_pkg.analysis.force_balance import balance_misfit, prefer_balanced_law

    rem = _lacking(254.0, 318.0)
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
    rem = _lacking(258.0, 396.0)
    rows = [{"effect": n, "error_after": e, "refined": True}
            for n, e in (("stribeck_friction", 43.98), ("seal_pressure_friction", 43.36),
                         ("viscous_friction", 42.55))]
    assert prefer_balanced_law([dict(r) for r in rows], rem, {}, opt)[0]["effect"] == \
        "viscous_friction"
    # nothing lacking (a no-effect run leaves ~3 N): the order stays
    rows = [{"effect": n, "error_after": e, "refined": True}
            for n, e in (("seal_pressure_friction", 40.0), ("stribeck_friction", 39.0))]
    assert [r["effect"] for r in prefer_balanced_law(rows, _lacking(3.0, 2.0), {}, opt)] == [
        "seal_pressure_friction", "stribeck_friction"]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_friction_laws_steady_knobs_are_moved_to_carry_what_the_balance_lacks():
    # what a fitted law leaves of the balance (lumped seed 10, a hidden Stribeck law fitted at
    # F_c 43 N: 51 N extending at 0.109 m/s, 92 N retracting at 0.175 m/s)
    from hydraulic_sim_pkg.analysis.candidate import Knob
    from hydraulic_sim_pkg.analysis.force_balance import _balanced_step, _left

    left = _left(_lacking(51.0, 92.0))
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
                           _left(_lacking(-60.0, -40.0)))
    assert point["coulomb_force"] == 0.0
    assert _left({"extension": _lacking(1.0, 1.0)["extension"]}) is None  # one direction


def test_nothing_hidden_beside_line_friction_stays_explained(cfg):
    case = run_case(cfg, None, SEED, DiagnoseOptions(candidates=("line_friction",)),
                    truth=TruthGenerator("moc"))
    assert case.selected == ["line_friction"] and case.verdict == "explained", case.summary


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_friction_band_beside_line_friction_is_not_in_library(cfg):
    # a friction band (not in the library) of 1-2 kN over a part of the stroke: before,
    # line_friction alone was selected and the verdict was "explained"
    case = run_case(cfg, "friction_band", SEED, DiagnoseOptions(candidates=("line_friction",)),
                    truth=TruthGenerator("moc"))
    assert case.selected == ["line_friction"], case.summary
    assert case.verdict == "not in library", case.summary
    assert "part of the stroke" in case.summary
