"""The thesis' missing effect, the telescopic coupling, found in data the model did not make.

The independent truth generator (``tests/truthgen``, lumped form: its own chamber law in
reference volume, RK4, base air in every volume) hides the coupling at a stage geometry and
return conductance of its own draw, not the library's defaults. The diagnosis must rank it
first and read "explained" (what is left is the line transients after valve switchings, end
stops and the stages engaging, or within 2 % of the levels). The geometry is what a user
reads off the telescopic cylinder's drawing (the config's entry carries it); the contact
position and the return path's conductance are fitted. A few confounders keep it short;
``bringup_scripts/bench_identify.py --truth lumped --effects telescopic_coupling --set
'effects.telescopic_coupling.unknown=[stage_areas, stage_strokes]'`` fits the geometry too.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.analysis.compare import compare
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions, candidates
from hydraulic_sim_pkg.analysis.hints import pressure_steps, scan_hints
from hydraulic_sim_pkg.analysis.identify import run_case
from hydraulic_sim_pkg.sim.config import load_config

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen
    sys.path.insert(0, str(REPO))

from tests.truthgen.hidden import DEFAULTS
from tests.truthgen.source import TruthGenerator

SEED = 5  # stages 91, 26, 12 cm^2 x 111, 113, 84 mm; K_r 7.2e-8 m^3/(s Pa^0.5); contact 40 mm
#: bench_identify.py's draws (seed * 101 + 7) for seeds 1-3: stages 75/27/14, 97/22/13 and
#: 97/31/14 cm^2, contacts 42.8, 14.3 and 25.9 mm
BENCH_SEEDS = (108, 209, 310)


def _measured(seed: int, truth: str = "lumped"):
    gen = TruthGenerator(truth)
    rng = np.random.default_rng(seed)
    hidden = gen.draw("telescopic_coupling", rng)
    offset = float(rng.uniform(0.05, 0.25))  # as identify.run_case draws it
    return hidden, gen.measure({"telescopic_coupling": hidden}, seed, offset)


@pytest.mark.slow
@pytest.mark.parametrize("seed", BENCH_SEEDS)
def test_the_contact_is_read_off_the_baseline_where_the_pressure_steps_up(seed):
    """The hint for the global stage (analysis.hints): on the model without the coupling,
    the first sustained rise of the port-A residual during the extension lies at the
    hidden contact position, at three drawn geometries (a V-shaped error a few mm wide
    that a Latin hypercube over three decades of contact position can miss: seed 3 was
    fitted at 141 mm for 25.9 mm), and the strokes of the two stages pushed in first
    between it and the next steps."""
    hidden, measured = _measured(seed)
    base = compare(measured, load_config(CONFIG_DIR / "thesis_ident.yaml"))
    steps = pressure_steps(base.evaluation)
    assert steps, "no pressure step found"
    (hint,) = scan_hints("telescopic_coupling", base.evaluation)
    assert hint["contact_position"] == pytest.approx(hidden["contact_position"], abs=1.5e-3)
    assert hint["contact_position"] == steps[0][1]
    # the stages pushed in first (the smallest, then the middle one: the config entry's
    # default areas are in the drawn ones' order) end at the next steps
    for i in (2, 1):
        assert hint[f"stage_strokes[{i}]"] == pytest.approx(hidden["stage_strokes"][i],
                                                            abs=2e-3)
    # the geometry marked unknown: the areas of the two stages pushed in first from their
    # force and speed, at the entry's K_r (the areas carry it: A_k / K_r^(2/3) is seen)
    unknown = load_config(CONFIG_DIR / "thesis_ident.yaml",
                          ["effects.telescopic_coupling.unknown=[stage_areas, stage_strokes]"])
    (hint,) = scan_hints("telescopic_coupling", compare(measured, unknown).evaluation)
    seen = (5.3e-8 / hidden["return_conductance"]) ** (2.0 / 3.0)
    for i in (2, 1):
        assert hint[f"stage_areas[{i}]"] == pytest.approx(hidden["stage_areas"][i] * seen,
                                                          rel=0.02)
    # nothing hidden: no step to read
    gen = TruthGenerator("lumped")
    none = gen.measure({}, seed, 0.1)
    assert scan_hints("telescopic_coupling", compare(
        none, load_config(CONFIG_DIR / "thesis_ident.yaml")).evaluation) == []


def test_with_the_areas_unknown_the_conductance_is_not_fitted_beside_them():
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml",
                      ["effects.telescopic_coupling.unknown=[stage_areas, stage_strokes]"])
    (cand,) = [c for c in candidates(cfg) if c.effect == "telescopic_coupling"]
    names = [k.name for k in cand.knobs]
    # A_k^3 / K_r^2 is what the push force sees: the areas carry K_r
    assert "return_conductance" not in names and names[0] == "contact_position"
    assert {f"stage_areas[{i}]" for i in range(3)} <= set(names)
    plain = next(c for c in candidates(load_config(CONFIG_DIR / "thesis_ident.yaml"))
                 if c.effect == "telescopic_coupling")
    assert [k.name for k in plain.knobs] == ["contact_position", "return_conductance"]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_the_coupling_at_a_drawn_geometry_is_found_first_and_explained():
    gen = TruthGenerator("lumped")
    hidden = gen.draw("telescopic_coupling", np.random.default_rng(SEED))
    default = DEFAULTS["telescopic_coupling"]
    assert tuple(hidden["stage_areas"]) != default["stage_areas"]
    assert tuple(hidden["stage_strokes"]) != default["stage_strokes"]
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml")
    cfg = cfg.with_effect("telescopic_coupling", False,
                          stage_areas=list(hidden["stage_areas"]),
                          stage_strokes=list(hidden["stage_strokes"]))
    opt = DiagnoseOptions(candidates=("telescopic_coupling", "end_cushion", "external_leakage",
                                      "seal_pressure_friction"))
    case = run_case(cfg, "telescopic_coupling", seed=SEED, options=opt, truth=gen)
    assert case.params == hidden  # the same draw as above
    assert case.ranks["telescopic_coupling"] == 1, case.top3
    assert case.verdict == "explained", case.summary
    assert case.selected == ["telescopic_coupling"], case.summary
    fit = case.fitted["telescopic_coupling"]
    true_x0, x0 = fit["contact_position"]
    assert x0 == pytest.approx(true_x0, abs=3e-3)
    true_k, k = fit["return_conductance"]
    assert k == pytest.approx(true_k, rel=0.05)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_coupling_whose_contact_a_hypercube_missed_is_fitted_from_the_hint():
    """bench_identify's seed 3 (contact 25.9 mm, K_r 7.8e-8, geometry known): without the
    hint the search ended at 141 mm and 1.64e-8 ("partly explained", 437 noise floors
    held out); two candidates keep it CI-sized."""
    gen = TruthGenerator("lumped")
    hidden = gen.draw("telescopic_coupling", np.random.default_rng(BENCH_SEEDS[2]))
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml")
    opt = DiagnoseOptions(candidates=("telescopic_coupling", "end_cushion"))
    case = run_case(cfg, "telescopic_coupling", seed=BENCH_SEEDS[2], options=opt, truth=gen,
                    known={"telescopic_coupling": ("stage_areas", "stage_strokes")})
    assert case.params == hidden
    assert case.ranks["telescopic_coupling"] == 1, case.top3
    assert case.verdict == "explained", case.summary
    fit = case.fitted["telescopic_coupling"]
    true_x0, x0 = fit["contact_position"]
    assert x0 == pytest.approx(true_x0, abs=2e-3)
    true_k, k = fit["return_conductance"]
    assert k == pytest.approx(true_k, rel=0.05)


def _fit_on(measured, cfg, hints=()):
    """A telescopic candidate's fit on the whole run of ``measured`` (the values applied),
    with the diagnosis' blocks and bins set up as ``diagnose`` does."""
    from hydraulic_sim_pkg.analysis import diagnose as D
    from hydraulic_sim_pkg.analysis import evaluation, fitting, significance, state

    base = compare(measured, cfg)
    target, opt = base.evaluation.target, D.DiagnoseOptions()
    blocks = np.floor(target.grid / opt.block).astype(int)
    events = significance.event_mask(base.evaluation, base.labels, opt.event_window)
    state._init(target, (blocks % 2 == 0, blocks % 2 == 1), 2 * blocks + events.astype(int))
    (cand,) = [c for c in candidates(cfg) if c.effect == "telescopic_coupling"]
    cand.hints = list(hints)
    return fitting._Fit(cand, opt, objective="all"), evaluation._Sims(None)


@pytest.mark.timeout(300)
def test_a_contact_near_the_stroke_start_is_moved_off_the_valley_with_the_stage_ends():
    """bench_identify's seed 4 geometry (stages 110/32/19 cm^2) with the contact at 3 mm,
    the geometry unknown: the rod reaches it 30 ms after the motion starts, in the first
    held-out block, so the fit on the even blocks sees only the later steps at contact +
    strokes, and ended at 10.8 mm with the smallest stroke 8 mm short (held-out 69.8 noise
    floors; the true point leaves less). The values applied scan the contact on the whole
    run with the stage ends held (``_Fit.place_scan``). Data of the converged generator
    (5e-6 s: at 2e-5 s its rod, nearly stalled against the largest stage, goes into a
    numerical limit cycle, 26 instead of 20.5 mm/s, that the contact then absorbs)."""
    gen = TruthGenerator("lumped", dt=5.0e-6)
    rng = np.random.default_rng(4 * 101 + 7)
    hidden = {**gen.draw("telescopic_coupling", rng), "contact_position": 0.003}
    measured = gen.measure({"telescopic_coupling": hidden}, 411, float(rng.uniform(0.05, 0.25)))
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml",
                      ["effects.telescopic_coupling.unknown=[stage_areas, stage_strokes]"])
    fit, sims = _fit_on(measured, cfg)
    # where the fit on the even blocks left it (before the place scan; the areas carry K_r:
    # about A_k (K_entry / K_r)^(2/3), 8.6, 2.5, 1.5 cm^2 for 11.0, 3.2, 1.9)
    start = {"contact_position": 0.01081,
             "stage_areas[0]": 0.0087, "stage_areas[1]": 0.00251, "stage_areas[2]": 0.00153,
             "stage_strokes[0]": 0.09236, "stage_strokes[1]": 0.14314,
             "stage_strokes[2]": 0.15164}
    first = int(np.argmin(hidden["stage_areas"]))
    assert start["contact_position"] + start[f"stage_strokes[{first}]"] == pytest.approx(
        0.003 + hidden["stage_strokes"][first], abs=1e-3)  # on the valley
    fit.run(sims, [start])
    before = fit.best["error_fit"]
    fit.place_scan(sims)
    x0 = fit.best["params"]["contact_position"]
    assert x0 == pytest.approx(0.003, abs=1.5e-3)
    # the stage end kept: the first stroke took up the move
    end = x0 + fit.best["params"][f"stage_strokes[{first}]"]
    assert end == pytest.approx(0.003 + hidden["stage_strokes"][first], abs=1.5e-3)
    assert fit.best["error_fit"] < before
