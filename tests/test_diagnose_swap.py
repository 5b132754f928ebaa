"""The forward selection's exchange step: an earlier choice replaced once a later one is in.

The first round chooses against the baseline alone; with a second effect in, a look-alike of
the first choice can explain the run better (a valve dead time and a spool time constant
both put the rod behind the command: on lumped data, seed 5, the time constant led the
first round and was selected under Stribeck friction although the hidden dead time's joint
fit left 142 noise floors held out against 243). ``selection.swap_step`` refits the set with
each earlier choice replaced and keeps the better set (``selection.swap_test``).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.analysis.diagnose import Candidate, DiagnoseOptions, Knob, combine, diagnose
from hydraulic_sim_pkg.analysis.selection import swap_test, without
from hydraulic_sim_pkg.sim.config import load_config

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen
    sys.path.insert(0, str(REPO))

from tests.truthgen.source import TruthGenerator

N_BLOCKS = 16
BLOCKS = np.array([[2 * k, 2 * k + 1] for k in range(N_BLOCKS)])  # (outside, inside) bins
COUNTS = np.full(2 * N_BLOCKS, 100.0)  # samples per bin
OPT = DiagnoseOptions(bootstrap=500)


def _bins(outside: float, inside: float, rng: np.random.Generator) -> np.ndarray:
    out = np.empty(2 * N_BLOCKS)
    out[0::2] = outside * rng.uniform(0.8, 1.2, N_BLOCKS)
    out[1::2] = inside * rng.uniform(0.8, 1.2, N_BLOCKS)
    return out


def _res(effect: str, bins: np.ndarray) -> dict:
    held = float(bins[BLOCKS[1::2]].sum()) / float(COUNTS[BLOCKS[1::2]].sum())
    return {"effect": effect, "bins": bins, "error_after": held, "history": []}


def test_a_set_that_leaves_less_error_where_its_effects_act_replaces_the_selection():
    rng = np.random.default_rng(3)
    kept = _bins(2000.0, 20000.0, rng)  # the friction alone: the delay's error is left
    selection = _res("valve_time_constant+stribeck_friction", kept * np.r_[[0.5, 0.5] * N_BLOCKS])
    # the dead time and the friction remove the transients' error the time constant leaves,
    # and a share of what it leaves outside them
    swapped = selection["bins"].copy()
    swapped[1::2] *= 0.3
    swapped[0::2] *= 0.7
    t = swap_test(_res("stribeck_friction+valve_dead_time", swapped), selection, kept,
                  BLOCKS, COUNTS, np.random.default_rng(0), OPT)
    assert t["lower"] and t["outside"] and t["pays"] and t["better"], t
    # the same set when it pays for the transients outside them: a compensation, kept out
    worse_outside = swapped.copy()
    worse_outside[0::2] = selection["bins"][0::2] * 1.3
    t = swap_test(_res("stribeck_friction+valve_dead_time", worse_outside), selection, kept,
                  BLOCKS, COUNTS, np.random.default_rng(0), OPT)
    assert not t["outside"] and not t["better"], t
    # a set that is better in a few transients only is no better explanation (there the
    # line model's form decides), however much it lowers the whole run's error
    few = selection["bins"].copy()
    few[[3, 7, 11]] *= 0.05  # (held-out blocks 1, 3, 5)
    t = swap_test(_res("stribeck_friction+valve_dead_time", few), selection, kept, BLOCKS,
                  COUNTS, np.random.default_rng(0), OPT)
    assert t["lower"] and not t["outside"] and not t["better"], t
    # without a fit of the choices kept, the replacing effect cannot show that it pays
    t = swap_test(_res("stribeck_friction+valve_dead_time", swapped), selection, None,
                  BLOCKS, COUNTS, np.random.default_rng(0), OPT)
    assert t["lower"] and not t["pays"] and not t["better"], t


def test_an_earlier_choice_is_removed_from_a_selection_keeping_the_others_fitted_values():
    a = Candidate("valve_time_constant", [Knob("time_constant", 1e-3, 0.1, 0.01, True)],
                  "lag", "a lag")
    b = Candidate("stribeck_friction", [Knob("coulomb_force", 10.0, 1e4, 300.0, True)],
                  "friction", "a force")
    c = Candidate("valve_dead_time", [Knob("dead_time", 1e-3, 0.1, 0.01, True)],
                  "delay", "a delay")
    pair = combine(a, {"time_constant": 0.02}, b)
    best = {"stribeck_friction:coulomb_force": 420.0, "valve_time_constant:time_constant": 0.03}
    singles = {x.effect: x for x in (a, b, c)}
    rest = without(pair, best, "valve_time_constant", singles)
    assert rest.effect == "stribeck_friction"
    assert [(k.name, k.default) for k in rest.knobs] == [
        ("stribeck_friction:coulomb_force", 420.0)]
    swapped = combine(rest, best, c)
    assert swapped.effect == "stribeck_friction+valve_dead_time"
    # the replacing effect is searched over its range, the kept one starts where it was
    assert swapped.n_new == 1 and swapped.knobs[0].name == "valve_dead_time:dead_time"
    assert swapped.knobs[1].default == 420.0


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_dead_time_under_friction_is_not_left_behind_a_spool_lag():
    # bench_identify --truth lumped --first-seed 5 --random-pairs 2: a 28.6 ms dead time
    # with Stribeck friction. The spool's time constant leads the first round by part score
    # (0.24 against 0.37) though the dead time leaves less held-out error (142 against 243
    # noise floors); nothing passes on top of the time constant, and alone neither is
    # significantly better than the other outside the line transients. On top of the dead
    # time a friction force passes (at one speed per direction the friction laws look
    # alike: here the viscous one), and the pair leaves 95: the path through the dead time
    # (exchange_path) replaces the time constant. Before: valve_time_constant alone.
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml")
    hidden, measured = TruthGenerator("lumped").draw_and_measure(
        ["valve_dead_time", "stribeck_friction"], 5 * 101 + 7)
    assert hidden["valve_dead_time"]["dead_time"] == pytest.approx(0.0286, abs=1e-4)
    # (the path test needs the viscous law's stand-in for Stribeck, which balance_fit
    # holds to the piston's force balance, where one steady parameter cannot carry it)
    opt = DiagnoseOptions(candidates=("valve_time_constant", "valve_dead_time",
                                      "viscous_friction"),
                          simplex=0, polish_rounds=2, passes=1, bootstrap=1000,
                          balance_fit=False)
    d = diagnose(measured, cfg, opt)
    print(d.summary, d.swaps)
    assert d.first_ranking[0]["effect"] == "valve_time_constant"  # (the part score's leader)
    assert d.steps[0]["effects"] == "valve_time_constant" and d.steps[0]["significant"]
    path = [t for t in d.swaps if t["replaces"] == "valve_time_constant" and t["better"]]
    assert path and path[0]["effects"] == "valve_dead_time+viscous_friction", d.swaps
    assert [s["effect"] for s in d.selected] == ["valve_dead_time", "viscous_friction"], \
        d.summary
    fitted = d.selected[0]["params"]["dead_time"]
    assert fitted == pytest.approx(hidden["valve_dead_time"]["dead_time"], rel=0.2)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_two_effects_that_mask_each_other_are_selected_as_a_pair():
    # bench_identify --truth lumped --first-seed 5 --random-pairs 2, the second pair: a
    # 28.6 ms valve dead time with a -7.7 % sensor gain. Alone, neither passes the first
    # round: the gain's bound outside the line transients is spread by the delay's error
    # (0.79 > 0.75), the dead time fitted under the gain's error leaves 1.7 times the
    # typical part's error though it leaves the least held-out error. Screened on top of
    # the dead time, the gain makes a pair that passes as a set, each effect on top of the
    # other (masked_pair). Before: nothing selected ("not in library").
    from conftest import generator_diagnosis

    hidden, _, d = generator_diagnosis(["valve_dead_time", "sensor_gain"], 5 * 101 + 7,
                                       ("valve_dead_time", "sensor_gain",
                                        "valve_time_constant"), bootstrap=1000)
    print(d.summary, d.steps, d.swaps)
    alone = [s for s in d.steps if "+" not in s["effects"]]
    assert alone and not any(s["significant"] for s in alone), alone  # (nothing alone)
    pair = [t for t in d.swaps if t["effects"] == "valve_dead_time+sensor_gain"]
    assert pair and pair[0]["better"], d.swaps
    # (a spool time constant follows on top: 6.7 ms beside a 23.4 ms dead time, the
    # generator's continuous spool lag, which the model lacks)
    assert {"valve_dead_time", "sensor_gain"} <= {s["effect"] for s in d.selected}, d.summary
    by = {s["effect"]: s["params"] for s in d.selected}
    assert by["sensor_gain"]["gain_error"] == pytest.approx(
        hidden["sensor_gain"]["gain_error"], rel=0.1)
    assert by["valve_dead_time"]["dead_time"] == pytest.approx(
        hidden["valve_dead_time"]["dead_time"], rel=0.25)
