"""Which physical effects are missing? Fit every candidate, rank by held-out error, select.

Candidates are the registered effects (``physics.effects.registry``) that the config does not
enable and that have something to act on in the rig. For each:

1. **Global stage.** One fitted parameter: a scan over its physical range (``scan`` points;
   log-spaced when the range spans more than a decade) and ``steps`` parabolic steps (a
   parabola through the best three points; exact for a residual linear in the parameter,
   such as an offset or a gain). Several: a Latin hypercube over all their ranges (``lhs``
   points per parameter, and the library's defaults), so that no parameter is judged with
   the others at their defaults. Parameters the user marks ``unknown`` in the config's
   effect entry are fitted too (a tuple such as the telescopic stage areas element by
   element, from half to twice its value). An effect whose signature places one of its
   parameters in the run adds points there (:mod:`.hints`: the telescopic coupling's
   contact position, where the pressure steps up during the extension), from which each
   of its other parameters is scanned over its range in turn, closing in on the best.
   A level that physics bounds by another (``Effect.excess_params``: a static friction
   force is at least the sliding one) is searched as its excess over it (log space, >= 0),
   so no point is an inverted Stribeck curve and the nested law (no breakaway) is the
   excess' lower end; the ranking's rows give the parameter itself (:func:`physical`).
2. **Refine** the most promising candidates (``refine`` of them; once the best one is within
   ``clear`` noise floors, none ``refine_factor`` times worse than it): a finer scan of the first
   parameter over one coarse spacing either side of the best point (``local_scan``
   points), then bounded least squares
   (``scipy.optimize.least_squares``, trust-region reflective, forward differences, by at
   least 1.5 exchange steps for a delay the model counts in whole steps) over
   their ``fit_params``, started from the best scan point; then a grid polish that closes
   in on the best point, first along the Jacobian's principal directions, then parameter by
   parameter; Nelder-Mead when a multi-parameter fit is still above the noise (narrow
   diagonal valleys); then, when the command was
   replayed, its timing within one logger sample (the baseline parameter a 10 kHz logger
   leaves uncertain: the change happened somewhere in the sample interval before it was
   seen) is tried at a quarter, half and three quarters of a sample earlier.
   A static friction level (``Effect.breakaway_params``) is then taken from the energy of
   the ringing its breakaway excites at the motion onsets, among the values the pointwise
   fit does not reject (:func:`fit_breakaway`: the ringing's phase is the line model's, so
   point by point the true level fits no better than none).
3. **Score on held-out data.** The run is cut into blocks of ``block`` seconds; the fit sees
   the even blocks, the ranking the odd ones, so a candidate is credited only with error it
   removes on samples it was not fitted on. Each block is split into its line transients
   (``event_window`` seconds after a valve switching or an end stop) and the rest, and the
   ranking is by :func:`part_score`: the geometric mean over these parts of the squared
   error a candidate leaves, so that a few transients where the model's form is wrong
   (water hammer no effect removes) cannot outvote an effect that removes the error from
   every other part of the run, as they would in the plain sum of squares.
   A law that a richer one nests (``Effect.nests``: Coulomb in Stribeck, Stribeck and a
   viscous force in LuGre) is ranked ahead of it unless the richer one is significantly
   better on the held-out blocks (:func:`prefer_nested`); the summary names the richer one
   as a look-alike the run cannot separate. Before that, each of the two is tried at the
   other's fitted point (:func:`_nested_starts`).
4. **Uncertainty** of each fitted parameter from the Jacobian at the optimum,
   ``cov = s^2 (J^T J)^-1`` (in noise-floor units, so ``s^2`` is the residual variance).
5. **Values to apply.** The leader's parameters are polished once more on the whole run (the
   ranking stays on held-out data; an event that falls in a held-out block, such as the
   end-stop arrival, still deserves values that match it): ``params_applied`` and
   ``error_after_applied``; ``apply`` writes those.
6. **Forward selection.** A model is never exact, so "the leader's error is at the noise" is
   no test on real data. The leader is *selected* when the typical part of the run keeps at
   most ``max_part_score`` of its squared error at ``confidence`` (a block bootstrap over
   all blocks: the residual is correlated within a block, not across), the whole run's
   error falls, and either the typical part *outside* the line transients passes the same
   test (there the model's form is good: an effect that only helps in the transients may be
   absorbing the form's error), or it removes ``strong_gain`` of all the squared error (and
   ``strong_gain_lower`` with confidence; or, for an effect that acts in a few windows
   only, such as an end cushion, when that bound fails, whatever share of the whole run's
   error it removes (the model's form sets that share elsewhere):
   :func:`localized_evidence` on the bins it acts in, with a value that the run outside
   the line transients asks for, :func:`outside_honoured`). A fit that passes the first
   test but not the
   second is reported as *compensation*; a selected one whose value the transients and the
   rest of the run set differently (:func:`consistency`) carries a note saying so. Then
   every other candidate is screened again on top of the selection (against what it
   leaves), the best ``second`` refitted with all parameters of the chosen effects
   together, and the best is selected by the same test against what is left, with the
   stricter bound ``max_part_score_next`` (what is left is mostly the model's form, and
   compensating fits remove up to ~40 % of it), or with the first round's bound when the
   held-out half alone loses error with confidence and no parameter is on a bound
   (:func:`.selection._held_split`); up to ``max_effects`` effects.
   Stepwise, not only forward (``swap`` alternatives each): a round's choice gives way to
   a refined runner-up that leaves less held-out error, passes the round's test and leaves
   significantly less error outside the line transients (:func:`exchange`); when nothing
   passes on top of a single first choice, the path through such a first-round runner-up
   is screened (:func:`exchange_path`: two look-alikes that each explain a part of the run
   are told apart by what a second effect adds to them); when nothing passes the first
   round alone, pairs are screened on top of the refined fits that lower the run's error
   most (:func:`masked_pair`: two effects hidden together, each fitted alone under the
   other's error, pass as a set, each on top of the other); after a later round adds an
   effect, each earlier choice is tried replaced by the first ranking's best others, the
   set refitted jointly (:func:`swap_step`). The tests are in ``Diagnosis.swaps``.

Verdicts: the model is *adequate* when its error is within ``adequate`` noise floors and no
failure window is open. Otherwise the selected effects *explain* the run when their error is
within ``explained`` noise floors, or when every failure window that remains lies in the
line transients (``event_window`` seconds after a valve switching or an end stop, where hose
and valve dynamics differ most between any model and a rig), is numerical, or is within
``form_tolerance`` (2 %) of the signal's level (:func:`form_ratio`; the structural-mismatch
budget: two careful models of one rig differ by that much in steady levels and speeds):
"explained, with N noise floors of structural mismatch left". Selected effects that leave
failure windows of unknown kind elsewhere are *partly explained*. With nothing selected: *no
effect found* when what remains is of those structural kinds (model form, not a missing
effect), else *not in library* (see the failure windows for its signature). ``mismatch``
attributes every baseline failure window: explained by the selected effects, or remaining,
and of what kind. Where only structural effects (``Effect.structural``: the hoses' wall
friction) are selected, a force that the piston's balance in steady motion still lacks
(:mod:`.remainder`: no line loss gives one) makes it *partly explained* or *not in library*
(:func:`structural_remainder`); the same force starts the friction laws screened on top of
such an effect (:func:`_add_force_hints`) and orders them (:func:`prefer_force_balance`).
A selected structural effect is reported apart, as ``model_form`` (:mod:`.model_form`): the
missing effects (``selected``) and their ``ranking`` are those screened on top of it (the
first ranking against the baseline is ``first_ranking``), and with nothing else selected
"explained" becomes *no effect found* (the model lacks the hoses' losses; no missing effect
is claimed). The reported ranking leads with the selected effects, then the fits that lower
the held-out error (:func:`.model_form.reported`).

Parallel work: every stage hands all the simulations it can run at once to a process pool
(all candidates' scan points together; a local scan's points; a Jacobian's columns), and the
refined candidates run side by side in threads that share the pool, so the cores stay busy
while one candidate's least squares is sequential.

The parts, one module each: :mod:`.candidate` (options, knobs, the candidates),
:mod:`.state` (what the worker processes simulate against), :mod:`.evaluation` (one
simulation, the pool runner), :mod:`.fitting` (steps 1-2), :mod:`.breakaway` (a static
friction level from the onsets' ringing), :mod:`.significance` (the tests: part score,
block bootstrap, consistency, localized evidence), :mod:`.selection` (forward and stepwise
selection), :mod:`.nesting` (laws that contain each other), :mod:`.force_balance` (the
piston's force balance after a structural effect). This module holds the diagnosis itself,
the attribution of failure windows and the verdict.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Any

import numpy as np

from ..physics.effects import registry
from ..sim.config import RigConfig
from ..units import P_ATM
from . import state
from .breakaway import ONSET_WINDOW, _onsets
from .candidate import (  # the public API, with the rest
    Candidate,
    DiagnoseOptions,
    Knob,
    candidates,
    combine,
    parts,
    physical,
)
from .compare import CompareOptions, Comparison, Target, compare, failure_windows, phases
from .evaluation import SHIFT, _evaluate, _held_score, _reference_ev, _Sims, _values
from .fitting import _search
from .force_balance import (
    _add_baseline_force_hints,
    _add_force_hints,
    prefer_balanced_law,
    prefer_force_balance,
    structural_remainder,
)
from .model_form import alone_starts, is_structural, missing_ranking, reported, verdict_apart
from .nesting import _differ_note, _nested_summary, lookalikes
from .remainder import force_remainder
from .selection import (
    RoundHooks,
    _entry,
    _localized_step,
    _step,
    balanced_on_top,
    exchange,
    exchange_path,
    masked_pair,
    model_form_first,
    swap_step,
)
from .significance import event_mask, first_round, lowering, stop_mask
from .state import _bin_sse, _init

__all__ = ["Candidate", "DiagnoseOptions", "Diagnosis", "Knob", "apply", "candidates",
           "combine", "diagnose", "parts", "physical"]


    #                                   run's samples (an effect that acts nearly
    #                                   everywhere is judged by the block bootstrap)


def block_phase(onsets: list[float], block: float, margin: float = ONSET_WINDOW,
                steps: int = 50) -> float:
    """A shift ``phi`` in [0, ``block``) of the block grid ``floor((t - phi) / block)`` that puts
    the motion ``onsets`` alternately into fitted (even) and held-out (odd) blocks, each at
    least ``margin`` from a block edge where possible (its ringing in one block); the
    smallest such shift. With blocks from the record's start, the thesis profile's
    extension onset fell into a held-out block for every logger start in 0.05-0.25 s (98-100 %
    of what tells a Stribeck hump from a seal-friction level, on lumped-generator data): the
    friction laws were fitted on data without a breakaway and judged on the breakaways."""
    if not onsets:
        return 0.0
    t = np.sort(np.asarray(onsets, dtype=float))
    best, best_key = 0.0, None
    for phi in np.arange(steps) * block / steps:
        k = np.floor((t - phi) / block).astype(int)
        alternate = int(np.sum(k[1:] % 2 != k[:-1] % 2)) + int(k[0] % 2 == 0)
        edge = float(np.min(np.minimum((t - phi) - k * block, (k + 1) * block - (t - phi))))
        key = (alternate, edge >= margin, min(edge, margin))
        if best_key is None or key > best_key:
            best, best_key = float(phi), key
    return best


@dataclass
class Diagnosis:
    baseline: Comparison
    ranking: list[dict[str, Any]]
    verdict: str
    summary: str
    noise_floor: dict[str, float]
    timings: dict[str, Any] = field(default_factory=dict)
    #: the effects chosen by forward selection, fitted together (an empty list claims none)
    selected: list[dict[str, Any]] = field(default_factory=list)
    #: what is left once they are in: error in and outside the line transients, and each
    #: baseline failure window attributed (explained by, or remaining and of what kind)
    mismatch: dict[str, Any] = field(default_factory=dict)
    steps: list[dict[str, Any]] = field(default_factory=list)  # the forward selection
    #: the selected effects as one fit (``"a+b"``, knobs ``"a:param"``): what ``apply`` writes
    chosen: dict[str, Any] | None = None
    #: runners-up this run cannot tell from the leader (:func:`lookalikes`)
    lookalikes: list[dict[str, Any]] = field(default_factory=list)
    #: each forward-selection round's candidates, best first (the first round's is the
    #: ranking; a later round's names are "chosen+other", screened on top of the selection)
    rounds: list[list[str]] = field(default_factory=list)
    #: the exchange steps' tests (:func:`swap_step`): earlier choices replaced in turn
    swaps: list[dict[str, Any]] = field(default_factory=list)
    #: the candidates fitted alone against the baseline, best first (``ranking`` is this,
    #: or, where a structural effect was selected, the missing effects ranked on top of it)
    first_ranking: list[dict[str, Any]] | None = None
    #: the selected structural effects (:mod:`.model_form`: the hoses' wall friction that
    #: a lossless line model lacks): model form, not counted among the missing ``selected``
    model_form: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.first_ranking is None:
            self.first_ranking = self.ranking

    def as_dict(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict,
            "summary": self.summary,
            "selected": self.selected,
            "error_before": self.baseline.metrics["error"],
            "error_unit": self.baseline.metrics["error_unit"],
            "noise_floor": self.noise_floor,
            "mismatch": self.mismatch,
            "selection_steps": self.steps,
            "chosen": self.chosen,
            "lookalikes": self.lookalikes,
            "selection_rounds": self.rounds,
            "selection_swaps": self.swaps,
            "ranking": self.ranking,
            "model_form": self.model_form,
            "first_ranking": self.first_ranking,
            "failure_windows": self.baseline.windows,
            "timing": self.timings,
        }


def form_ratio(target: Target, labels: np.ndarray, r: np.ndarray, sel: np.ndarray,
               signal: str) -> float:
    """RMS of the residual ``r`` over the window ``sel`` relative to the RMS *level* of the
    measured signal there: a pressure's gauge level, or how far any other signal (the
    position) has moved since its phase began (a speed a few per cent off accumulates as
    a position error of that share of the travel)."""
    y = target.observed[signal]
    idx = np.flatnonzero(sel)
    if not idx.size:
        return math.inf
    if target.measured.signals[signal].unit == "Pa":
        level = y[idx] - P_ATM
    else:
        j = int(idx[0])
        while j > 0 and labels[j - 1] == labels[idx[0]]:
            j -= 1
        level = y[idx] - y[j]
    den = float(np.sqrt(np.nanmean(level * level)))
    num = float(np.sqrt(np.mean(r * r)))
    return num / den if den > 0.0 else math.inf


def persisting(ev, signal: str, late: np.ndarray, threshold: float,
               smooth: float = 0.05) -> bool:
    """True when the residual of ``signal`` keeps a slow deviation over the samples ``late``
    (a line transient's part after it should have settled): its mean over ``smooth``
    seconds (several periods of the hoses' ringing, 4-20 ms on the rig, so the ringing
    averages out) stays above ``threshold`` noise floors, RMS over ``late``, and ``late``
    spans at least ``smooth``. A hose's water hammer and a valve's switching transient
    decay within the settling time; a leak, a force or a gain that the model lacks does not."""
    target = ev.target
    g = target.grid
    if late.sum() * (g[1] - g[0]) < smooth:
        return False
    n = max(round(smooth / (g[1] - g[0])), 1)
    r = np.nan_to_num(ev.residual[signal]) / target.noise[signal]
    slow = np.convolve(r, np.ones(n) / n, mode="same")
    return float(np.sqrt(np.mean(slow[late] ** 2))) > threshold


def attribute(base: Comparison, ev, labels: np.ndarray, events: np.ndarray,
              numerical: float | None, explained_by: str | None,
              form_tolerance: float = 0.02, early: np.ndarray | None = None
              ) -> list[dict[str, Any]]:
    """Each baseline failure window: what the final model ``ev`` leaves of it (RMS over its
    span, in noise floors); explained when that is below the failure threshold, else
    remaining, and then of what kind: line dynamics after a valve switching or at an end
    stop (most of it lies in a line transient), numerical (the model's own discretisation
    error is as large), model form (what is left is within ``form_tolerance`` of the
    signal's level, :func:`form_ratio`: two careful, independent models of one rig with the
    same parameters differ by that much, in hose losses, integrator and friction
    regularisation, and no missing effect is claimed on it), or unknown.

    ``early`` (the first ``settle`` seconds of each line transient): where a window's slow
    deviation persists in the transient beyond them (:func:`persisting`), only ``early``
    counts as the transient, and the rest of the window is judged as any other part of the
    run (a threshold leak that lowers the held pressure after the valve closes is not the
    hose's water hammer, though it starts at the switching)."""
    target = base.evaluation.target
    g = target.grid
    threshold = target.options.threshold
    out = []
    for w in base.windows:
        item = {k: w[k] for k in ("signal", "t_start", "t_end", "phase", "noise_floors")}
        sel = (g >= w["t_start"]) & (g <= w["t_end"]) & ev.mask()
        r = ev.residual[w["signal"]][sel]
        left = float(np.sqrt(np.mean(r * r)) / target.noise[w["signal"]]) if r.size else 0.0
        item["noise_floors_left"] = round(left, 3)
        if left <= threshold:
            item["status"] = f"explained by {explained_by}" if explained_by else "gone"
        else:
            # what lies in the line transients is judged by its share of the window's
            # squared residual (a long window can end in an end stop's spike); the rest of
            # the window by what it leaves outside them
            transient = events
            if early is not None and persisting(ev, w["signal"], sel & events & ~early,
                                                threshold):
                transient = early
            ev_in = transient[sel]
            share = float(np.sum(r[ev_in] ** 2) / np.sum(r * r)) if np.any(r) else 0.0
            rest = sel & ~transient
            r_rest = ev.residual[w["signal"]][rest]
            left_rest = (float(np.sqrt(np.mean(r_rest ** 2)) / target.noise[w["signal"]])
                         if r_rest.size else 0.0)
            ratio = form_ratio(target, labels, r_rest, rest, w["signal"])
            if share >= 0.5 or left_rest <= threshold:
                kind = ("line dynamics at an end stop" if w["phase"] in ("end of stroke",
                                                                          "impact")
                        else "line dynamics after a valve switching")
            elif numerical is not None and numerical >= 0.5 * left_rest:
                kind = "numerical (the model's step)"
            elif ratio <= form_tolerance:
                kind = f"model form ({100.0 * ratio:.2g} % of the level)"
            else:
                kind = "unknown"
            item.update(status="remaining", kind=kind,
                        share_of_level=round(ratio, 5) if math.isfinite(ratio) else None)
        out.append(item)
    return out


def _add_hints(cands: list[Candidate], ev) -> None:
    """Each candidate's starting points read off the baseline ``ev`` (:mod:`.hints`)."""
    from .hints import scan_hints

    for c in cands:
        c.hints = scan_hints(c.effect, ev)


def diagnose(measured, cfg: RigConfig, options: DiagnoseOptions | None = None,
             compare_options: CompareOptions | None = None, progress: bool = False
             ) -> Diagnosis:
    """Fit every candidate effect to ``measured``, rank them, select the missing ones
    (see the module doc)."""
    with _one_blas_thread():
        return _diagnose(measured, cfg, options, compare_options, progress)


@contextmanager
def _one_blas_thread():
    """This process' linear algebra (the least squares of the refined fits, in threads) on
    one BLAS thread: OpenBLAS' own threads spin while they wait and take the cores from the
    simulation workers (moc seed 12, a sensor offset, 2 cores, alternating A/B: this
    process' CPU 21 s -> 8 s, the diagnosis 36.1 and 37.7 s -> 28.6 and 29.0 s, the same
    3305 simulations). Without threadpoolctl (bringup_scripts/requirements.txt) nothing is
    limited."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _diagnose(measured, cfg: RigConfig, options: DiagnoseOptions | None,
              compare_options: CompareOptions | None, progress: bool) -> Diagnosis:
    opt = options or DiagnoseOptions()
    t_start = time.perf_counter()
    base = compare(measured, cfg, compare_options)
    target = base.evaluation.target
    blocks = np.floor(target.grid / opt.block).astype(int)
    if opt.block_phase and blocks.size:
        phase = block_phase(_onsets(base.evaluation), opt.block)
        blocks = np.floor((target.grid - phase) / opt.block).astype(int)
        blocks -= 2 * (int(blocks.min()) // 2)  # from 0 or 1, parity kept
    masks = (blocks % 2 == 0, blocks % 2 == 1)
    events = event_mask(base.evaluation, base.labels, opt.event_window)
    bins = 2 * blocks + events.astype(int)
    _init(target, masks, bins)
    e_before_held = base.evaluation.error(masks[1])
    cands = candidates(cfg, opt)
    _add_hints(cands, base.evaluation)
    noise = {n: v for n, v in target.noise.items()}
    adequate = base.metrics["error"] <= opt.adequate and not base.windows
    workers = opt.workers or os.cpu_count() or 1

    def log(msg: str) -> None:
        if progress:
            print(f"  {time.perf_counter() - t_start:6.1f} s  {msg}", file=sys.stderr,
                  flush=True)

    log(f"baseline error {base.metrics['error']:.3g} noise floors; {len(cands)} candidates, "
        f"{workers} workers")
    if adequate:  # nothing to explain: no candidate is fitted
        return Diagnosis(base, [], "adequate",
                         f"the model is adequate: its error is {base.metrics['error']:.3g} "
                         "noise floors and no failure window is open; no candidate was fitted",
                         noise, {"total_s": round(time.perf_counter() - t_start, 2),
                                 "workers": workers, "candidates": len(cands),
                                 "simulations": 0})
    _add_baseline_force_hints(cands, base, events, opt, log)
    n_blocks = int(blocks.max()) + 1
    held_blocks = np.array([[2 * k, 2 * k + 1] for k in range(1, n_blocks, 2)])
    fit_blocks = np.array([[2 * k, 2 * k + 1] for k in range(0, n_blocks, 2)])
    all_blocks = np.array([[2 * k, 2 * k + 1] for k in range(n_blocks)])
    counts = np.bincount(bins[base.evaluation.mask()], minlength=2 * n_blocks) * len(
        target.names)
    base_bins = _bin_sse(base.evaluation)
    state._PARTS = (base_bins, counts, fit_blocks, held_blocks)
    state._EVENTS = events  # (the friction laws' force balance: force_balance.balance_fit)
    pool = (ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork"),
                                initializer=_init, initargs=(target, masks, bins))
            if workers > 1 else None)
    try:
        sims = _Sims(pool)
        scans = _search(cands, opt, sims, log)
        found = [r for r in scans if "params" in r]
        for r in found:  # ranked by what they leave of every part of the run
            r["part_score"] = _held_score(r["bins"])
        # unrounded, as _search chose its leader (and a nested law first: prefer_nested)
        found.sort(key=lambda r: (r.get("order", math.inf), r["part_score"]))
        found = prefer_balanced_law(found, force_remainder(base.evaluation, events),
                                    cfg.get("effects") or {}, opt, log)
        for pos, r in enumerate(found):  # (the selection's rounds sort by it)
            r["order"] = pos
        ranking = [_entry(r, e_before_held) for r in found]
        by_name = {r["effect"]: r for r in found}
        cand_by_name = {c.effect: c for c in cands}
        # -- forward selection: add an effect while it removes a significant share of the
        # held-out error that is left, refitting all chosen effects together
        rng = np.random.default_rng(12345)
        current_bins, current_err = base_bins, e_before_held
        current: Candidate | None = None
        current_res: dict[str, Any] | None = None
        steps: list[dict[str, Any]] = []
        rounds: list[list[str]] = []
        swaps: list[dict[str, Any]] = []
        pathed = False  # (exchange_path: once)
        round_of: dict[str, tuple[list[dict[str, Any]], np.ndarray]] = {}

        def order_laws(ordered: list[dict[str, Any]], cand: Candidate,
                       res: dict[str, Any]) -> list[dict[str, Any]]:
            ordered = prefer_force_balance(ordered, cand, events, opt, log)
            ref_ev = _reference_ev(base, cand.effect, res)
            rem = force_remainder(ref_ev, events) if ref_ev is not None else None
            ordered = prefer_balanced_law(ordered, rem, cfg.get("effects") or {}, opt, log)
            ordered = balanced_on_top(ordered, rem, cfg.get("effects") or {}, opt, log)
            # (a later round's look-alike laws: _round_rows)
            round_of.update({r["effect"]: (list(ordered), res["bins"]) for r in ordered})
            return ordered

        def round_hints(joint: list[Candidate], cand: Candidate, res: dict[str, Any]) -> None:
            _add_force_hints(joint, cand, res, base, events, opt, log)
            alone_starts(joint, cand, by_name, cfg, log)

        hooks = RoundHooks(round_hints, order_laws)
        beside = None  # the round on top of a structural first choice (model_form)
        pool_order = [r["effect"] for r in ranking]
        # fits of sets of effects by their names, for the exchange step (swap_step)
        fitted: dict[frozenset, dict[str, Any]] = {frozenset([r["effect"]]): r
                                                   for r in found}
        for _ in range(opt.max_effects):
            if current is None:  # the ranking's best two that lower the run's error
                trial = first_round([by_name[n] for n in pool_order], current_bins,
                                    all_blocks)
            else:
                # every other candidate is screened again on top of the selection (the
                # first ranking was made against the baseline, where the first effect's
                # error hid the second's: a 1 bar offset under a leak ranks near the end)
                others = [n for n in pool_order if n not in current.effect.split("+")]
                joint = [combine(current, current_res["params"], cand_by_name[n])
                         for n in others]
                if not joint:
                    break
                cand_by_name.update({c.effect: c for c in joint})
                hooks.hints(joint, current, current_res)
                log(f"on top of {current.effect}: {len(joint)} candidates screened again")
                sub = DiagnoseOptions(**{**opt.__dict__, "refine": opt.second})
                trial = [r for r in _search(joint, sub, sims, log, current_bins)
                         if "params" in r]
                fitted.update({frozenset(r["effect"].split("+")): r for r in trial})
            if not trial:
                break
            best, step = None, None
            ordered = sorted(trial, key=lambda r: (r.get("order", math.inf),
                                                   _held_score(r["bins"], current_bins)))
            if current is not None:  # (a friction law that balances the piston's forces)
                ordered = hooks.order(ordered, current, current_res)
            rounds.append([r["effect"] for r in ordered])
            if current is not None and beside is None and is_structural(current.effect):
                beside = (current.effect, list(ordered), current_err)
            if current is not None:  # the two best that lower what is left
                ordered = lowering(ordered, current_bins, all_blocks)
            ordered = ordered[:2]
            for res in ordered:
                step = _step(res, current_bins, current_err, all_blocks, counts, rng, opt,
                             first=current is None)
                if step["localized_point"] and not step["significant"]:
                    _localized_step(step, res, current_bins, _reference_ev(
                        base, current.effect if current else None, current_res), counts, opt)
                steps.append(step)
                log(f"selection: {res['effect']} part score {step['part_score']:.3f} "
                    f"(upper {step['part_score_upper']:.3f}), gain {step['gain']:.3f}; "
                    f"consistent {step['consistency']['consistent']} -> "
                    f"{'kept' if step['significant'] else 'not kept'}")
                if step["significant"]:
                    best = res
                    if "apply" in best:  # its values on the whole run (_search)
                        best.pop("apply")()
                    break
                # (the next one is judged too: its point score is higher, but its bound can
                # be lower; on MOC data a leak's was, behind a line_friction of wide bound)
            # exchange: a runner-up of this round that leaves significantly less error
            refined = [r for r in found if r.get("refined")] if current is None else trial
            form = (model_form_first(refined, best, current_bins, current_err, all_blocks,
                                     counts, rng, opt, current is None, log)
                    if best is not None and opt.model_form_first else None)
            if form is not None:  # (its own kind: not exchanged for a look-alike)
                best = form[0]
                steps.append(form[1])
            else:
                best, tests = exchange(refined, best, current_bins, all_blocks, counts, rng,
                                       opt, current is None, log)
                swaps += tests
            pathed_now = False
            if best is None and current is not None and "+" not in current.effect \
                    and not pathed:  # nothing on top of the first choice: another path
                pathed = pathed_now = True
                alt, best, tests = exchange_path(current_res, found, cand_by_name, pool_order,
                                                 base_bins, sims, opt, log, rng, all_blocks,
                                                 counts, hooks)
                swaps += tests
                if alt is not None:
                    cand_by_name[alt.effect] = alt
            elif best is None and current is None and not pathed:  # nothing alone: a pair
                pathed = pathed_now = True  # whose effects mask each other (masked_pair)
                alt, best, tests = masked_pair(found, cand_by_name, pool_order, base_bins,
                                               sims, opt, log, rng, all_blocks, counts, hooks)
                swaps += tests
                if alt is not None:
                    cand_by_name[alt.effect] = alt
            if best is None:
                break
            if "apply" in best:  # (a replacement's values on the whole run)
                best.pop("apply")()
            current, current_res = cand_by_name[best["effect"]], best
            if "+" in best["effect"] and not pathed_now:  # exchange step: does an earlier
                # choice still belong? (a pair from exchange_path was compared already)
                current, current_res, tests = swap_step(
                    current, current_res, cand_by_name, fitted, pool_order, sims, opt, log,
                    rng, all_blocks, counts)
                swaps += tests
                cand_by_name[current.effect] = current
                best = current_res
            current_bins, current_err = best["bins"], best["error_after"]
            if current_err <= 2.0 * opt.explained:  # what is left is about the noise: an
                break  # effect of plausible size leaves far more than that
        selected_entry = _entry(current_res, e_before_held) if current_res else None
        later = (_round_rows(current_res, round_of, e_before_held)
                 if current_res is not None else [])
        final_ev = None
        if selected_entry is not None:
            out = _evaluate(selected_entry["effect"], _values(selected_entry))
            final_ev = out[3] if out is not None else None
    finally:
        state._PARTS = state._EVENTS = None
        if pool is not None:
            pool.shutdown()
    # which baseline failure windows the leading candidates fix
    for entry in ranking[: opt.refine]:
        out = _evaluate(entry["effect"], _values(entry))
        if out is None:
            continue
        ev = out[3]
        fixed = []
        new_windows = failure_windows(ev, phases(ev), signatures=False)  # (open or not)
        for i, w in enumerate(base.windows):
            still = any(n["signal"] == w["signal"] and n["t_start"] <= w["t_end"]
                        and n["t_end"] >= w["t_start"] for n in new_windows)
            if not still:
                fixed.append(i)
        entry["fixes_windows"] = fixed
        entry["error_after_full_run"] = round(ev.error(), 4)
    verdict, summary, selected, mismatch = _verdict(
        base, opt, ranking, selected_entry, final_ev, events, e_before_held)
    verdict, summary = structural_remainder(verdict, summary, selected, final_ev, events,
                                            mismatch, opt)
    kin = next((st for st in steps if st.get("other_form")), None)
    if verdict == "not in library" and kin is not None:  # (selection._step: another form)
        summary += (f"; {kin['effects']} removes {kin['gain']:.0%} of the squared error, in "
                    "a few blocks, but leaves the typical part outside the line transients "
                    f"{kin['part_score_outside_transients']:.2f} times its error: the missing "
                    "effect may be of its kind with another law")
    alike = lookalikes(ranking, opt) if selected and ranking and \
        ranking[0]["effect"] == selected[0]["effect"] else []
    if not alike and selected and later:  # a friction law chosen on top of other effects
        alike = [{**a, "effect": a["effect"].rpartition("+")[2],
                  "on_top_of": a["effect"].rpartition("+")[0]} for a in lookalikes(later, opt)]
    if alike:
        summary += "; on this run it cannot be told from " + ", ".join(
            f"{a['effect']}{' on top of the same effects' if a.get('on_top_of') else ''} "
            f"(held-out part score within {a['part_score_margin']:.0%}, the "
            f"two fitted models {a['distance']:.3g} noise floors apart{_differ_note(a)})"
            for a in alike) + (
            ": at one speed per direction the two laws meet the piston's force balance "
            "alike; a run at a second speed tells them apart (`hydrig diagnose --advise` "
            "proposes one for the laws alone)" if alike[0].get("on_top_of") else
            ": `hydrig diagnose --advise` proposes a test run that separates them")
    if selected:
        summary += _nested_summary(ranking, opt)
    timings = {"total_s": round(time.perf_counter() - t_start, 2), "workers": workers,
               "candidates": len(cands),
               "simulations": sims.count,
               "simulations_ranking": sum(r["sims"] for r in ranking)}
    # a structural effect (the hoses' wall friction) is model form, reported apart (model_form)
    verdict, summary, missing, form = verdict_apart(
        verdict, summary, selected, e_before_held,
        selected_entry["error_after"] if selected_entry else None)
    shown = reported(missing_ranking(ranking, [s["effect"] for s in form], beside)
                     if form else ranking, missing)
    return Diagnosis(base, shown, verdict, summary, noise, timings, missing, mismatch,
                     steps, selected_entry if selected else None, alike, rounds, swaps,
                     first_ranking=ranking, model_form=form)


def _round_rows(chosen: dict[str, Any], round_of: dict[str, tuple[list[dict[str, Any]],
                                                                  np.ndarray]],
                e_before_held: float) -> list[dict[str, Any]]:
    """The later round that added the friction law ``chosen`` ends with (``hints.FORCE_LAWS``)
    as a ranking for :func:`.nesting.lookalikes`: ``chosen`` first, then the round's other
    refined friction laws on top of the same effects by their held-out part score against
    what the round started from, but for those that nest it (LuGre nests Stribeck and a
    viscous force: the nested rule chose the simpler law on purpose,
    :func:`.nesting.prefer_nested`); empty when ``chosen`` did not end with a friction
    law added in a later round.

    On a rig that moves at one speed per direction, two friction laws with two steady
    parameters each meet the force balance alike (lumped data, pairs of seed 9: a LuGre law
    under 0.63 % entrained air; on top of the air the seal force left 58.0 noise floors held
    out, LuGre 58.5, and the seal force was selected): the first round's look-alike test
    then names the other as one this run cannot tell apart, and a later round's choice
    gets the same."""
    from ..physics.effects.base import nested_effects
    from .hints import FORCE_LAWS

    prefix, _, law = chosen["effect"].rpartition("+")
    if not prefix or law not in FORCE_LAWS or chosen["effect"] not in round_of:
        return []
    results, ref_bins = round_of[chosen["effect"]]
    rows = []
    for r in results:
        rest, _, other = r["effect"].rpartition("+")
        if r["effect"] == chosen["effect"] or (rest == prefix and other in FORCE_LAWS
                                               and law not in nested_effects(other)
                                               and r.get("refined")
                                               and r.get("bins") is not None):
            rows.append({**_entry(r, e_before_held),
                         "part_score": _held_score(r["bins"], ref_bins)})
    rows.sort(key=lambda e: (e["effect"] != chosen["effect"], e["part_score"]))
    return rows if rows and rows[0]["effect"] == chosen["effect"] else []


def _verdict(base: Comparison, opt: DiagnoseOptions, ranking: list[dict[str, Any]],
             chosen: dict[str, Any] | None, final_ev, events: np.ndarray,
             e_before_held: float) -> tuple[str, str, list[dict[str, Any]], dict[str, Any]]:
    """The verdict from the forward selection (module doc, "Verdicts")."""
    numerical = base.metrics.get("numerical_error")
    ev0 = base.evaluation
    labels = base.labels
    if chosen is None or final_ev is None:
        early = event_mask(ev0, labels, opt.settle)
        attr = attribute(base, ev0, labels, events, numerical, None, opt.form_tolerance,
                         early)
        unknown = [w for w in attr if w.get("kind") == "unknown"]
        mismatch = {"error": base.metrics["error"],
                    "error_in_line_transients": round(ev0.error(events), 3),
                    "error_elsewhere": round(ev0.error(~events), 3), "windows": attr}
        best = ranking[0] if ranking else None
        if unknown or not attr:
            summary = ("no candidate removes a significant share of the error: the missing "
                       "effect is not in the library yet (see the failure windows for its "
                       "signature)")
            if best:
                summary += f"; the best candidate, {best['effect']}, is not significant"
            return "not in library", summary, [], mismatch
        return ("no effect found",
                f"no candidate removes a significant share of the error; what remains "
                f"({base.metrics['error']:.3g} noise floors of structural mismatch) lies in "
                "the line transients after valve switchings and end stops, is numerical, or "
                f"is within {100 * opt.form_tolerance:.2g} % of the signals' levels (the "
                "model's form: hoses, line losses, integrator): no missing effect is claimed",
                [], mismatch)
    names = chosen["effect"].split("+")
    params = parts(chosen["effect"], _values(chosen))
    selected = [{"effect": n, "params": {k: v for k, v in params[n].items() if k != SHIFT},
                 "explanation": registry.get(n).explanation} for n in names]
    # the final model's own mid-stroke stops (a telescopic stage engaging) ring the lines
    # as the end stops do: line transients too, for the attribution
    events = events | stop_mask(final_ev, opt.event_window)
    early = event_mask(base.evaluation, base.labels, opt.settle) | stop_mask(final_ev,
                                                                             opt.settle)
    attr = attribute(base, final_ev, phases(final_ev), events, numerical, " + ".join(names),
                     opt.form_tolerance, early)
    err_all = round(final_ev.error(), 3)
    mismatch = {"error": err_all, "error_in_line_transients": round(final_ev.error(events), 3),
                "error_elsewhere": round(final_ev.error(~events), 3), "windows": attr}
    unknown = [w for w in attr if w.get("kind") == "unknown"]
    # the missing effects by name; a structural one is model form (.model_form says so)
    said = [s for s in selected if not is_structural(s["effect"])] or selected
    what = " + ".join(s["effect"] for s in said)
    expl = "; ".join(f"{s['effect']}: {s['explanation']}" for s in said)
    if err_all <= opt.explained or min(chosen["error_after"], chosen.get(
            "error_after_applied", math.inf)) <= opt.explained:
        return ("explained", f"missing: {what} ({expl}); it brings the held-out error from "
                f"{e_before_held:.3g} to {chosen['error_after']:.3g} noise floors",
                selected, mismatch)
    if not unknown:
        return ("explained", f"missing: {what} ({expl}); the held-out error falls from "
                f"{e_before_held:.3g} to {chosen['error_after']:.3g} noise floors, with "
                f"{err_all:.3g} noise floors of structural mismatch left (in the line "
                "transients after valve switchings and end stops, numerical, or within "
                f"{100 * opt.form_tolerance:.2g} % of the signals' levels)",
                selected, mismatch)
    return ("partly explained", f"{what} ({expl}) removes a significant share of the "
            f"error (held-out {e_before_held:.3g} -> {chosen['error_after']:.3g} noise "
            f"floors), but {len(unknown)} failure window(s) of unknown kind remain outside "
            "the line transients: something else is missing as well", selected, mismatch)


def apply(cfg: RigConfig, entry: dict[str, Any], path) -> RigConfig:
    """``cfg`` with the effect(s) of ``entry`` (a ranking row, or ``Diagnosis.chosen``)
    enabled at their fitted values, written to ``path``."""
    values = entry.get("params_applied", entry["params"])
    new = cfg
    for name, params in parts(entry["effect"], values, cfg).items():
        new = new.with_effect(name, True, **params)
    notes = new.raw.get("notes") or []
    notes = [*list(notes), f"{entry['effect']} enabled by hydrig diagnose --apply "
             f"(fitted: {values})"]
    new.raw["notes"] = notes
    new.dump(path)
    new.source = str(path)
    return new
