"""Forward and stepwise selection: the test a candidate passes on top of the chosen effects,
the exchange of a round's choice for a runner-up, the swap of an earlier choice.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..physics.effects import registry
from . import state
from .candidate import Candidate, DiagnoseOptions, combine, physical
from .evaluation import SHIFT, _evaluate, _held_score
from .fitting import _search
from .significance import (
    consistency,
    gain,
    localized_evidence,
    lowering,
    outside_honoured,
    part_score,
    split_halves,
)
from .state import _change_bins

if TYPE_CHECKING:
    from .evaluation import _Sims


def _step(res: dict[str, Any], current_bins: np.ndarray, current_err: float,
          all_blocks: np.ndarray, counts: np.ndarray, rng: np.random.Generator,
          opt: DiagnoseOptions, first: bool = True) -> dict[str, Any]:
    """One forward-selection step's figures and decision for the fit ``res``.

    The confidence bounds resample all blocks (the fit has one to a few parameters against
    thousands of samples, so the fitted blocks are no optimistic sample; the held-out ones
    alone are too few for a stable bound).

    A strong gain (``strong_gain`` of the whole run's squared error removed) is significant
    whatever the part scores; in the first round with a lower bound of
    ``strong_gain_lower``, in later rounds with one above ``strong_gain_lower_next`` (0).
    On top of a first effect a compensation of the model's form removes up to about two
    thirds of what is left (69 bench runs of both truth generators, sessions 14-15: 146
    later steps; the largest gain of an effect not hidden that failed the tests 0.66, a
    chamber air on top of a pump slip and the hoses' friction, moc), while a true effect
    whose evidence lies in a few blocks (a leak at the end stops, a lag at the switchings)
    removes most of it with a wide bound: lumped pairs seed 10, a 5.6e-13 m^3/(s Pa)
    internal leak under a 59 ms dead time, 87 % (lower bound 30 %, part score upper 0.75);
    moc pairs seed 7, a 1.09e-12 leak on top of a dead time and a valve overlap, 90 %
    (9 %); lumped pairs seed 8, a 14 ms valve time constant on top of an external leak of
    7.05e-13 m^3/(s Pa) that neither passed alone (:func:`masked_pair`), 88 % (43 %).
    None was selected with the first round's bound of 50 %.

    Not a strong gain whose typical part outside the line transients keeps more than
    ``max_outside_growth`` times its error (``part_score_outside_transients``): the effect
    removes a large error in a few blocks and makes the quiet part of the run worse, so the
    data ask for an effect of its kind with another law (``other_form``; not tried again
    by :func:`_localized_step`). Lumped data, seed 11 of the singles bench: an external leak
    that opens above 48 bar (not in the library), taken up by ``external_leakage`` (96 %
    of the squared error, the typical part outside the transients 2.2 times worse) and
    reported "explained"; the true effects selected in 103 bench steps (sessions 14-16,
    both generators) kept at most 1.02 there."""
    g = {k: gain(current_bins, res["bins"], sel, rng, opt.bootstrap, opt.confidence)
         for k, sel in (("all", all_blocks), ("outside", all_blocks[:, :1]),
                        ("inside", all_blocks[:, 1:]))}
    score, upper = part_score(current_bins, res["bins"], counts, all_blocks, rng,
                              opt.bootstrap, opt.confidence)
    s_out, up_out = part_score(current_bins, res["bins"], counts, all_blocks[:, :1], rng,
                               opt.bootstrap, opt.confidence)
    cons = consistency(res.get("history", []), opt.consistency_tolerance)
    # (its own resampling stream: the selection's draws, and so its other bounds, stay as
    # they were)
    split = (split_halves(res, current_bins, state._PARTS[2], state._PARTS[3],
                          np.random.default_rng(54321), opt.bootstrap, opt.confidence,
                          opt.consistency_tolerance)
             if state._PARTS is not None else None)
    step = {"effects": res["effect"], "error_before": round(current_err, 4),
            "error_after": round(res["error_after"], 4),
            "part_score": round(score, 4), "part_score_upper": round(upper, 4),
            "part_score_outside_transients": round(s_out, 4),
            "part_score_outside_upper": round(up_out, 4),
            "gain": round(g["all"][0], 4), "gain_lower": round(g["all"][1], 4),
            "gain_outside_transients": round(g["outside"][0], 4),
            "gain_in_transients": round(g["inside"][0], 4), "consistency": cons,
            "split": split, "at_bound": list(res.get("at_bound", []))}
    # significant: the typical part of the run loses a share of its error, with confidence
    # (part_score), and so does the typical part outside the line transients, where the
    # model's form is good; or it removes most of the whole run's squared error, and half of
    # it with confidence (strong_gain: the compensations seen for a mismatched line model
    # remove 30-40 %)
    # after the first effect what is left is mostly the model's form, and a candidate
    # that absorbs a part of it removes up to ~40 % of a typical part's error (independent
    # data with hose friction: a valve dead time at its lower bound, then some air, upper
    # bounds 0.61 and 0.68); a second real effect leaves far less (a 1.3 bar offset under a
    # leak: upper bound 0.15), so later steps are held to the stricter bound
    limit = opt.max_part_score if first else opt.max_part_score_next
    step["part_score_limit"] = limit
    found = upper <= limit and g["all"][0] > 0.0
    outside = up_out <= limit
    # on top of a first effect a strong gain needs only a lower bound above zero (see the
    # docstring)
    strong = g["all"][0] >= opt.strong_gain and (
        g["all"][1] >= opt.strong_gain_lower if first
        else g["all"][1] > opt.strong_gain_lower_next)
    other_form = strong and s_out > opt.max_outside_growth
    if other_form:
        strong = False
        step["other_form"] = True
    step["significant"] = bool((found and outside) or strong)
    if not first and opt.held_split and not step["significant"]:
        _held_split(step, upper, up_out, g["all"][0], res, opt)
    # a gain whose bound fails: maybe evidence in a few windows (_localized_step). Not
    # only a strong one: where an effect acts in a few windows, the error elsewhere (the
    # model's form) sets the whole run's share, not the effect (a cushion fitted to 3 % on
    # lumped data removed 36 % of it)
    step["strong_point"] = bool(g["all"][0] >= opt.strong_gain)
    step["localized_point"] = bool(g["all"][0] > 0.0)
    if other_form and not step["significant"]:
        step["note"] = (f"another form: it removes {g['all'][0]:.0%} of the squared error, "
                        "in a few blocks, while outside the line transients the typical "
                        f"part keeps {s_out:.2f} times its error")
    elif found and not step["significant"]:
        step["note"] = ("compensation: it improves the line transients only"
                        + ("" if cons["consistent"] else ", and they ask for another value "
                           "than the rest of the run"))
    elif step["significant"] and not cons["consistent"]:
        step["note"] = ("the line transients ask for another value than the rest of the run "
                        f"({cons['best_inside']} against {cons['best_outside']}): its value "
                        "is set partly by the model's form")
    _unresolved_delay(step, res)
    return step


def _held_split(step: dict[str, Any], upper: float, up_out: float, g_all: float,
                res: dict[str, Any], opt: DiagnoseOptions) -> None:
    """A later effect that fails the stricter bound (``max_part_score_next``) but passes the
    first round's test (the typical part, and the typical part outside the line transients,
    keep at most ``max_part_score`` of their error, with confidence; the whole run's error
    falls) is significant when the held-out half of the run, which the fit never saw,
    loses error with confidence on its own (block bootstrap over those blocks alone,
    :func:`split_halves`) and no parameter of the effect it adds sits on a bound of its
    range (:func:`_new_at_bound`).

    Why not the part score alone: under a first effect, what is left is partly the model's
    form, and a true second effect can leave as much of the typical part as a compensation
    (lumped data: a 74 N seal friction under a valve overlap, seed 9, upper 0.61, 0.61
    outside the transients; a -2.8 % sensor gain under an external leak, seed 10, 0.54 and
    0.50). What told them apart on the runs measured (lumped pairs seeds 7-10, no-effect
    runs of both generators, seeds 7-8): the compensations on top of a first effect that
    came within the first round's bound lost nothing for sure on the held-out half (lower
    bounds -1.38 to -0.06: an offset or air on top of a lag and a friction, a dead time on
    top of the moc's line friction) or pinned a bound (LuGre's static excess, air); the
    true second effects 0.02-0.89 (the gain 0.07). (Whether the held-out half asks for the
    fitted value, ``held_share``, is recorded, not tested: a true offset under a dead time
    kept 0.52, the held-out half moving the dead time.)"""
    split = step.get("split")
    if split is None or g_all <= 0.0 or upper > opt.max_part_score \
            or up_out > opt.max_part_score or _new_at_bound(res):
        return
    if split["held_gain_lower"] > 0.0:
        step["significant"] = True
        step["held_split"] = True
        step["note"] = (f"the typical part keeps {step['part_score']:.2f} (upper {upper:.2f}) "
                        f"of its error, outside the line transients upper {up_out:.2f}; the "
                        f"held-out half loses {split['held_gain']:.0%} (lower "
                        f"{split['held_gain_lower']:.0%})")


def _new_at_bound(res: dict[str, Any]) -> list[str]:
    """The fitted parameters on a bound of their range that belong to the effect ``res``
    adds (the last of its names, :func:`.candidate.combine`): a compensation pins its own
    range (LuGre's static excess, air). An earlier choice's parameter on a bound was there
    when it was chosen and says nothing about the new one (moc data: the hoses'
    ``line_friction:frequency_factor`` sits on its bound in most fits, which switched this
    test off for every effect on top of it)."""
    new = res["effect"].split("+")[-1]
    return [k for k in res.get("at_bound", []) if k.partition(":")[0] == new
            or ":" not in k]


def within_time_resolution(effect: str, params: dict[str, Any], step: float) -> list[str]:
    """The fitted delays (``Effect.stepped_params``) of ``effect`` (``a+b``: each) that are
    at most one exchange ``step`` [s]: the model cannot tell such a delay from its own
    timing (each TLM coupling passes its waves on at whole exchange steps, so the model's
    responses after a switching are placed within a step of the data's, whatever the rig),
    so a gain from it is the model's discretisation and line form, not a finding (moc data
    with the config's line_friction, nothing hidden: a 0.5 ms dead time at its lower bound
    selected, 43 -> 32 noise floors)."""
    names = effect.split("+")
    out = []
    for key, value in params.items():
        name, _, param = key.rpartition(":")
        eff = name or names[0]
        if eff in registry.available() and param in registry.get(eff).stepped_params \
                and step > 0.0 and float(value) <= step * (1.0 + 1e-9):
            out.append(key)
    return out


def _unresolved_delay(step: dict[str, Any], res: dict[str, Any]) -> bool:
    """Mark ``step`` not significant when its fit is a delay within the model's time
    resolution (:func:`within_time_resolution`); True when it did."""
    h = float(state._TARGET.config.get("exchange_step", 0.0) or 0.0) if state._TARGET is not None \
        else 0.0
    short = within_time_resolution(res["effect"], res.get("params") or {}, h)
    if not short:
        return False
    step["significant"] = False
    step["note"] = (f"{', '.join(short)} fitted within one exchange step ({h:g} s): a delay "
                    "the model cannot resolve, not a finding")
    return True


def _localized_step(step: dict[str, Any], res: dict[str, Any], current_bins: np.ndarray,
                    ref_ev, counts: np.ndarray, opt: DiagnoseOptions) -> None:
    """A forward-selection step with a gain that failed the block bootstrap
    (``step["localized_point"]``) is judged by :func:`localized_evidence` on the windows
    the fitted effect acts in; it is then significant when that holds and the fit's value
    is the one the run outside the line transients asks for (:func:`outside_honoured`).
    ``ref_ev``: the current selection's model."""
    if step["significant"] or not step.get("localized_point") or ref_ev is None \
            or step.get("other_form") \
            or state._PARTS is None or _unresolved_delay(step, res):
        return
    step["outside_honoured"] = outside_honoured(res, opt.consistency_tolerance)
    if not step["outside_honoured"]:
        # the fitted blocks' value is not the one the run outside the line transients asks
        # for: the fit's point that the whole run asks for is judged instead (lumped seed
        # 13, an end cushion: fitted 71.3e3 at the command's timing 0, the run outside the
        # transients asks for 68.7e3 at -75 us, hidden 66.9e3; "not in library")
        refit = _footprint_refit(res, current_bins, ref_ev, counts, opt)
        if refit is not None:
            step["localized"] = refit
            _localized_holds(step, refit)
        return
    out = _evaluate(res["effect"], res["params"])
    change = _change_bins(out[3], ref_ev) if out is not None else None
    if change is None:
        return
    _, _, fit_blocks, held_blocks = state._PARTS
    loc = localized_evidence(current_bins, res["bins"], change, counts, fit_blocks,
                             held_blocks, opt)
    step["localized"] = loc
    if not loc["holds"] and unseen_footprint(change, counts, fit_blocks, held_blocks):
        refit = _footprint_refit(res, current_bins, ref_ev, counts, opt)
        if refit is not None:  # (the fitted value's evidence kept beside it)
            loc = step["localized"] = {**refit, "at_fitted_value": loc}
    _localized_holds(step, loc)


def _localized_holds(step: dict[str, Any], loc: dict[str, Any]) -> None:
    """Mark ``step`` significant when its localized evidence ``loc`` holds."""
    if loc["holds"]:
        step["significant"] = True
        step.pop("note", None)
        step["note"] = (f"localized: its evidence lies in {loc['footprint_bins']} bins where "
                        f"it acts ({loc['held_out_bins']} held out, where it removes "
                        f"{loc['removed_share']:.0%} of the error above the noise)"
                        + (f"; its value set on every window where it acts "
                           f"{loc['set_on_footprint']}" if "set_on_footprint" in loc else ""))


def unseen_footprint(change: np.ndarray, counts: np.ndarray, fit_blocks: np.ndarray,
                     held_blocks: np.ndarray) -> bool:
    """Did the fitted blocks see less of the fitted effect's footprint than the held-out
    ones? ``change``: its squared change of the model's outputs per bin (noise floors),
    summed over the footprint's bins (where it exceeds one noise floor per sample) of each.
    An effect that acts in a few windows (a sensor lag at the valve switchings) has its
    value set by the fitted blocks' windows alone; when the block grid puts most of them
    into held-out blocks, the fitted ones carry little of its signature and the value is
    set by the error of a model-form mismatch there instead (lumped data, seed 8: a
    6.5 ms sensor lag fitted at 13.2 ms, where the held-out switchings, 99.9 % of the
    footprint's error, ask for 6.3 ms)."""
    foot = change > counts
    fit_bins, held_bins = fit_blocks.ravel(), held_blocks.ravel()
    seen = float(change[fit_bins][foot[fit_bins]].sum())
    unseen = float(change[held_bins][foot[held_bins]].sum())
    return unseen > seen


def _footprint_refit(res: dict[str, Any], current_bins: np.ndarray, ref_ev,
                     counts: np.ndarray, opt: DiagnoseOptions) -> dict[str, Any] | None:
    """The localized evidence (:func:`localized_evidence`) of the point of the fit's history
    with the least error over the whole run, for a fit whose footprint the fitted blocks
    hardly saw (:func:`unseen_footprint`): its value set on every window where it acts,
    as a leader's applied values are (the selection's bootstrap, too, draws from all
    blocks: one to a few parameters against thousands of samples make no optimistic
    sample). That point must honour the run outside the line transients
    (:func:`outside_honoured`) and be no delay within the time resolution; when its
    evidence holds, it replaces the fit in ``res`` (values, bins, errors). None when there
    is no such other point."""
    history = res.get("history") or []
    if not history:
        return None
    values, bins = min(history, key=lambda h: float(np.sum(h[1])))
    if values == res["params"] or within_time_resolution(
            res["effect"], values, float(state._TARGET.config.get("exchange_step", 0.0) or 0.0)):
        return None
    alt = {**res, "params": dict(values), "bins": bins}
    if not outside_honoured(alt, opt.consistency_tolerance):
        return None
    out = _evaluate(res["effect"], values)
    change = _change_bins(out[3], ref_ev) if out is not None else None
    if change is None:
        return None
    _, _, fit_blocks, held_blocks = state._PARTS
    loc = localized_evidence(current_bins, bins, change, counts, fit_blocks, held_blocks,
                             opt)
    loc["set_on_footprint"] = {k: float(f"{v:.4g}") for k, v in values.items()}
    if loc["holds"]:
        res.update(params=dict(values), bins=bins, error_after=out[2],
                   error_all=out[3].error())
    return loc


def _entry(res: dict[str, Any], e_before_held: float) -> dict[str, Any]:
    """One row of the ranking, from a fit's result."""
    return {
        "effect": res["effect"],
        "error_before": round(e_before_held, 4),
        "error_after": round(res["error_after"], 4),
        "error_removed_percent": round(100 * (1 - res["error_after"] / e_before_held), 2)
        if e_before_held > 0 else 0.0,
        **({"part_score": round(res["part_score"], 4)} if "part_score" in res else {}),
        "params": {k: float(f"{v:.6g}") for k, v in physical(
            res["effect"], res["params"]).items() if k != SHIFT},
        "command_shift_s": float(f"{res['params'].get(SHIFT, 0.0):.4g}"),
        "uncertainty": {k: float(f"{v:.3g}") for k, v in res.get("uncertainty", {}).items()},
        "at_bound": res.get("at_bound", []),
        "refined": res["refined"],
        "sims": res["sims"],
        **({"params_applied": {k: float(f"{v:.10g}") for k, v in physical(
            res["effect"], res["applied"]["params"]).items() if k != SHIFT},
            "command_shift_applied_s": float(
                f"{res['applied']['params'].get(SHIFT, 0.0):.6g}"),
            "error_after_applied": round(res["applied"]["error_all"], 4)}
           if "applied" in res else {}),
        **({"nested": res["nested"]} if res.get("nested") else {}),
        **({"breakaway": res.get("applied", res).get("breakaway", res.get("breakaway"))}
           if res.get("breakaway") or res.get("applied", {}).get("breakaway") else {}),
        "seconds": res["seconds"],
        "explanation": res["explanation"],
        "signature": res["signature"],
    }


def without(current: Candidate, best: dict[str, float], drop: str,
            singles: dict[str, Candidate]) -> Candidate:
    """The selection ``current`` (a combined candidate, knobs ``"a:param"``) without the
    effect ``drop``: the other effects' knobs at their fitted ``best`` values, all of them
    refitted with whatever is combined onto it (:func:`combine`)."""
    keep = [n for n in current.effect.split("+") if n != drop]
    knobs = [replace(k, default=min(max(best.get(k.name, k.default), k.lo), k.hi))
             for k in current.knobs if k.name.rpartition(":")[0] in keep]
    return Candidate("+".join(keep), knobs,
                     "; and ".join(singles[n].explanation for n in keep),
                     "; ".join(singles[n].signature for n in keep), n_new=len(knobs))


def swap_test(res: dict[str, Any], current_res: dict[str, Any], kept_bins: np.ndarray | None,
              all_blocks: np.ndarray, counts: np.ndarray, rng: np.random.Generator,
              opt: DiagnoseOptions, first: bool = False) -> dict[str, Any]:
    """Does the joint fit ``res`` (the selection with one earlier choice replaced) explain
    the run better than the selection ``current_res``? (With ``first``: a first round's
    runner-up against its leader, ``kept_bins`` the baseline's.) Held (``better``):

    - ``lower``: its squared error over all blocks is lower (:func:`gain` against what the
      selection leaves), and so is the held-out error;
    - ``outside``: outside the line transients, where the model's form is good, it is lower
      with confidence (block bootstrap: lower bound > 0). Not over all blocks: in a few
      transients (water hammer after a valve switching) a lag that smooths them can leave
      much less than the true delay, and those decide the bootstrap of the whole run
      (seed 5 below: dead time and friction against the time constant, gain 0.85 with
      lower bound -0.43 over all blocks, 0.70 and 0.48 outside the transients); a
      compensation improves the transients only and fails here;
    - ``pays``: the replacing effect passes the forward selection's test on top of the
      choices kept (:func:`_step` against their own fit ``kept_bins``, the stricter bound of
      a later step): it is a finding there, not only a better joint fit.

    Why the squared error and not the part score (:func:`part_score`) that ranks: two
    look-alikes (a valve dead time and a spool time constant both put the rod behind the
    command) differ where they act, at the valve switchings; a lag that smooths every
    transient a little lowers the geometric mean over parts more than a delay that fixes
    the few parts it acts in (lumped data, seed 5: a 28.6 ms dead time under Stribeck
    friction left 142 noise floors held out against the time constant's 243, part scores
    0.37 against 0.24). Between two sets whose members each passed the selection's test,
    the one that leaves less error, and significantly less where the model's form is good,
    is the better explanation."""
    g_all = gain(current_res["bins"], res["bins"], all_blocks, rng, opt.bootstrap,
                 opt.confidence)
    g_out = gain(current_res["bins"], res["bins"], all_blocks[:, :1], rng, opt.bootstrap,
                 opt.confidence)
    out = {"effects": res["effect"], "replaces": current_res["effect"],
           "error_after": round(res["error_after"], 4),
           "error_after_selection": round(current_res["error_after"], 4),
           "gain": round(g_all[0], 4), "gain_lower": round(g_all[1], 4),
           "gain_outside_transients": round(g_out[0], 4),
           "gain_outside_lower": round(g_out[1], 4)}
    out["lower"] = bool(g_all[0] > 0.0 and res["error_after"] < current_res["error_after"])
    out["outside"] = bool(g_out[1] > 0.0)
    if kept_bins is not None:
        step = _step(res, kept_bins, math.nan, all_blocks, counts, rng, opt, first=first)
        out["pays"] = step["significant"]
        out["part_score_on_kept"] = step["part_score"]
        out["part_score_on_kept_upper"] = step["part_score_upper"]
    else:
        out["pays"] = False
    # or, in the first round (two single effects against the baseline), at most
    # ``exchange_dominant`` of the choice's held-out error: where the replacing
    # effect acts at the valve switchings and the model's form shifts what follows, the
    # bound outside the transients is the form's, not the effect's (lumped data, seed 11:
    # a 26.1 ms dead time fitted to 24.8 ms left 63.9 noise floors held out against the
    # spool lag's 241, 106 against 359 in the transients; outside them the dead-time
    # model's extension ran 0.4 mm behind the data, the oil its pump line spilled over the
    # relief while the valve was still shut (the two models' pump lines differ there), an
    # offset the lag, which never shuts the valve, does not make: gain outside -2.1)
    out["dominant"] = bool(first and res["error_after"]
                           <= opt.exchange_dominant * current_res["error_after"])
    out["better"] = bool(out["lower"] and (out["outside"] or out["dominant"]) and out["pays"])
    return out


def exchange(trial: list[dict[str, Any]], best: dict[str, Any] | None,
             current_bins: np.ndarray, all_blocks: np.ndarray, counts: np.ndarray,
             rng: np.random.Generator, opt: DiagnoseOptions, first: bool, log
             ) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """A selection round's choice tested against its refined runners-up that leave less
    held-out error (at most ``swap`` of them, least error first): one replaces the choice
    ``best`` when it passes the round's test itself and :func:`swap_test` against it (its
    squared error lower, and significantly so outside the line transients). With no
    choice (the round's two best by part score failed), the refined fit with the least
    held-out error is tested once, by the round's test alone.

    The rounds order by part score; where it and the held-out error disagree strongly the
    look-alike that removes the error where it acts may be the one the part score puts
    behind (lumped data, seed 5: a 28.6 ms valve dead time left 142 noise floors held out
    against the spool time constant's 243, part scores 0.37 and 0.24; the time constant was
    selected, and nothing passed on top of it). A friction law that the piston's force
    balance chose or found met (``balance_met``, :func:`.force_balance.prefer_balanced_law`)
    is not exchanged for another friction law on the same selection: where both carry the
    balance, what tells them apart is their transients, a share of the line model's form
    (lumped data, seed 8 of the pairs, a Stribeck law of F_c 148 N under a pump slip:
    balanced at F_c 153.5 N it left 40.11 noise floors held out, LuGre 39.73, and LuGre was
    chosen; the whole-run errors at the hidden values, at either fit and at a Stribeck law
    without its hump were 27.5-27.7). Nor a runner-up whose own parameter sits on a bound of
    its range (:func:`_new_at_bound`: a compensation pins its range; lumped data, seed 12 of
    the pairs, 0.59 % entrained air and a 24.5 ms spool time constant: the time constant
    was chosen first, then exchanged for an oil temperature of 393.1 K, its upper bound,
    248 against 271 held out, and nothing passed on top of it; kept, the air passed on top
    of the time constant and the pair left 50). Returns the choice (``best`` or the
    replacement) and the tests made."""
    tests: list[dict[str, Any]] = []
    if opt.swap <= 0:
        return best, tests
    ref_err = best["error_after"] if best is not None else math.inf
    # (not a richer law that nests the choice and was found not significantly better on
    # held-out data: nesting.prefer_nested's null hypothesis stands)
    richer = (best.get("nested") or {}).get("nested_in") if best is not None else None
    # (nor the friction law that the piston's force balance put behind it:
    # force_balance.prefer_balanced_law, a law whose steady curve cannot meet it)
    behind = best.get("balanced_over") if best is not None else None
    # (nor another friction law on the same selection when the choice is a law the balance
    # chose or found met: force_balance.prefer_balanced_law's ``balance_met``; the laws'
    # transients differ by a share of the line model's form, not by the friction's)
    law_kept = best is not None and best.get("balance_met") is not None
    runners = sorted((r for r in trial if r is not best and r.get("refined")
                      and r.get("bins") is not None and r["error_after"] < ref_err
                      and r["effect"] not in (richer, behind)
                      and not (law_kept and _same_law_slot(r["effect"], best["effect"]))
                      and not _new_at_bound(r)),
                     key=lambda r: r["error_after"])[: opt.swap if best is not None else 1]
    for res in runners:
        if best is not None:
            test = swap_test(res, best, current_bins, all_blocks, counts, rng, opt, first)
        else:
            step = _step(res, current_bins, math.nan, all_blocks, counts, rng, opt, first)
            test = {"effects": res["effect"], "replaces": None,
                    "error_after": round(res["error_after"], 4), "pays": step["significant"],
                    "part_score": step["part_score"],
                    "part_score_upper": step["part_score_upper"],
                    "better": step["significant"]}
        tests.append(test)
        figures = (f", gain {test['gain']:.3f} (lower {test['gain_lower']:.3f}, outside the "
                   f"transients {test['gain_outside_transients']:.3f}, lower "
                   f"{test['gain_outside_lower']:.3f})" if "gain" in test else "")
        log(f"exchange: {res['effect']} held-out {test['error_after']:.4g} against "
            f"{ref_err:.4g}{figures}, pays {test['pays']} -> "
            f"{'chosen' if test['better'] else 'not chosen'}")
        if test["better"]:
            return res, tests
    return best, tests


def _same_law_slot(effect: str, choice: str) -> bool:
    """``effect`` adds a friction law (``hints.FORCE_LAWS``) to the selection that
    ``choice`` adds one to."""
    from .hints import FORCE_LAWS

    rest, _, law = effect.rpartition("+")
    return law in FORCE_LAWS and rest == choice.rpartition("+")[0] \
        and choice.rpartition("+")[2] in FORCE_LAWS


def _chosen(res: dict[str, Any], joint: list[Candidate]) -> Candidate:
    """The joint candidate of a chosen alternative, its fitted values applied."""
    if "apply" in res:
        res.pop("apply")()
    return next(c for c in joint if c.effect == res["effect"])


@dataclass(frozen=True)
class RoundHooks:
    """What a selection round does besides the search to the candidates screened on top of
    a fit (``cand`` with its result ``res``), so that every round on top of a fit judges
    alike (``diagnose``'s rounds, :func:`exchange_path`, :func:`masked_pair`):
    ``hints(joint, cand, res)`` adds starting points (the friction laws' force hints,
    :func:`.force_balance._add_force_hints`), ``order(ordered, cand, res)`` returns the
    round's order with the friction laws judged by the piston's force balance
    (:func:`.force_balance.prefer_balanced_law` and its kin)."""

    hints: Callable[[list[Candidate], Candidate, dict[str, Any]], None]
    order: Callable[[list[dict[str, Any]], Candidate, dict[str, Any]], list[dict[str, Any]]]


def _on_top(alt: dict[str, Any], singles: dict[str, Candidate], pool_order: list[str],
            sims: _Sims, opt: DiagnoseOptions, log, all_blocks: np.ndarray, message: str,
            hooks: RoundHooks | None = None
            ) -> tuple[list[Candidate], list[dict[str, Any]]]:
    """Every other candidate screened on top of the fit ``alt`` as a selection round screens
    them (``second`` refined, ``hooks``): (the joint candidates, the best two that lower the
    error, in the round's order). ``message`` is logged with ``{n}``, the number screened.

    Without the round's force balance here a path's friction law was chosen by held-out
    error alone (lumped data, seed 9 of the pairs: a LuGre law of F_c 136 N and sigma2 2542
    N s/m under 0.63 % entrained air; on top of the air a viscous force, missing the
    balance by 36 and -22 N, left 53.9 noise floors held out against LuGre's 58.5 and
    was selected)."""
    others = [n for n in pool_order if n != alt["effect"]]
    cand = singles[alt["effect"]]
    joint = [combine(cand, alt["params"], singles[n]) for n in others]
    if hooks is not None:
        hooks.hints(joint, cand, alt)
    log(message.format(n=len(joint)))
    sub = DiagnoseOptions(**{**opt.__dict__, "refine": opt.second})
    trial = [r for r in _search(joint, sub, sims, log, alt["bins"]) if "params" in r]
    ordered = sorted(trial, key=lambda r: (r.get("order", math.inf),
                                           _held_score(r["bins"], alt["bins"])))
    if hooks is not None:
        ordered = hooks.order(ordered, cand, alt)
    return joint, lowering(ordered, alt["bins"], all_blocks)[:2]


def exchange_path(current_res: dict[str, Any], found: list[dict[str, Any]],
                  singles: dict[str, Candidate], pool_order: list[str], base_bins: np.ndarray,
                  sims: _Sims, opt: DiagnoseOptions, log, rng: np.random.Generator,
                  all_blocks: np.ndarray, counts: np.ndarray, hooks: RoundHooks | None = None
                  ) -> tuple[Candidate | None, dict[str, Any] | None, list[dict[str, Any]]]:
    """When nothing passes on top of a single first choice: the path through a first-round
    runner-up that leaves less held-out error and passes the first round's test itself (at
    most ``swap`` of them, least error first). Every other candidate is screened on top of
    it as a selection round does; the best that passes the round's test there makes a pair,
    and the pair replaces the single choice when it explains the run better
    (:func:`swap_test`: its squared error lower, and significantly so outside the line
    transients).

    Two look-alikes that each explain a part of the run alone are told apart by what a
    second effect adds to them: lumped data, seed 5, a 28.6 ms valve dead time with Stribeck
    friction: the spool time constant (held-out 243 noise floors) led the dead time (142) by
    part score and nothing passed on top of it; alone against each other neither is
    significantly better (the time constant absorbs the friction's part on the fitted
    blocks); on top of the dead time a friction force passes and the pair leaves 85."""
    tests: list[dict[str, Any]] = []
    lead = current_res["effect"]
    by_name = {r["effect"]: r for r in found}
    runners = sorted((r for r in found if r["effect"] != lead and r.get("refined")
                      and r.get("bins") is not None
                      and r["error_after"] < current_res["error_after"]),
                     key=lambda r: r["error_after"])
    tried = 0
    for i, alt in enumerate(runners):
        if tried >= opt.swap:
            break
        alone = _step(alt, base_bins, math.nan, all_blocks, counts, rng, opt)["significant"]
        if not alone and i > 0:
            continue
        # the runner-up that leaves the least held-out error is tried even when it fails
        # alone, as the two effects of a masked pair are (masked_pair): then it must also
        # pay on top of the other effect's own fit. Moc data, seed 13: a 41.9 ms valve dead
        # time left 354 noise floors held out alone (the spool lag 359, the valve overlap
        # that stood in for the hoses' friction 567) but failed the first round's test
        # beside the hoses' missing friction; the path went through the lag and read
        # "explained" by the lag
        tried += int(alone)
        joint, ordered = _on_top(alt, singles, pool_order, sims, opt, log, all_blocks,
                                 f"exchange path: {{n}} candidates screened on top of "
                                 f"{alt['effect']} (held-out {alt['error_after']:.4g} "
                                 f"against {lead}'s {current_res['error_after']:.4g})",
                                 hooks)
        for res in ordered:
            test = swap_test(res, current_res, alt["bins"], all_blocks, counts, rng, opt)
            if not alone:
                own = by_name.get(res["effect"].split("+")[-1])
                on_new = (_step(res, own["bins"], math.nan, all_blocks, counts, rng, opt,
                                first=False)
                          if own is not None and own.get("bins") is not None else None)
                test["runner_pays_on_second"] = bool(on_new and on_new["significant"])
                test["better"] = test["better"] and test["runner_pays_on_second"]
            tests.append(test)
            log(f"exchange path: {res['effect']} held-out {test['error_after']:.4g} against "
                f"{test['error_after_selection']:.4g}, pays {test['pays']} -> "
                f"{'chosen' if test['better'] else 'not chosen'}")
            if test["better"]:
                return _chosen(res, joint), res, tests
    return None, None, tests


def masked_pair(found: list[dict[str, Any]], singles: dict[str, Candidate],
                pool_order: list[str], base_bins: np.ndarray, sims: _Sims,
                opt: DiagnoseOptions, log, rng: np.random.Generator, all_blocks: np.ndarray,
                counts: np.ndarray, hooks: RoundHooks | None = None
                ) -> tuple[Candidate | None, dict[str, Any] | None, list[dict[str, Any]]]:
    """When nothing passes the first round: two effects hidden together, each judged alone
    against a residual the other dominates. Every other candidate is screened on top of the
    refined first-round fits that lower the whole run's error most (at most ``swap`` of
    them, least held-out error first); a pair is chosen when it passes the first round's
    test against the baseline as a set, and each of its effects passes a later round's
    test (the stricter bound; a strong gain with a lower bound above zero, :func:`_step`)
    on top of the other one's own fit: neither is a compensation riding on the other.

    Lumped data, seed 5, a 28.6 ms valve dead time with a -7.7 % sensor gain: the dead time
    alone leaves the least held-out error (234 noise floors against the time constant's
    320, the baseline's 539) but, fitted under the gain's error on every pressure sample,
    it leaves 1.7 times the typical part's error; the gain alone, part score 0.25, fails
    the bound outside the line transients (0.79 > 0.75) because the delay's error spreads
    it; the time constant (0.87) too. Nothing was selected."""
    tests: list[dict[str, Any]] = []
    by_name = {r["effect"]: r for r in found}
    total = float(base_bins[all_blocks].sum())
    runners = sorted((r for r in found if r.get("refined") and r.get("bins") is not None
                      and float(np.asarray(r["bins"])[all_blocks].sum()) < total),
                     key=lambda r: r["error_after"])[: opt.swap]
    for alt in runners:
        joint, ordered = _on_top(alt, singles, pool_order, sims, opt, log, all_blocks,
                                 f"masked pair: nothing passed alone; {{n}} candidates screened "
                                 f"on top of {alt['effect']} (held-out {alt['error_after']:.4g})",
                                 hooks)
        for res in ordered:
            new = res["effect"].split("+")[-1]
            alone = by_name.get(new)
            pair = _step(res, base_bins, math.nan, all_blocks, counts, rng, opt)
            on_alt = _step(res, alt["bins"], math.nan, all_blocks, counts, rng, opt,
                           first=False)
            on_new = (_step(res, alone["bins"], math.nan, all_blocks, counts, rng, opt,
                            first=False)
                      if alone is not None and alone.get("bins") is not None else None)
            test = {"effects": res["effect"], "replaces": None,
                    "error_after": round(res["error_after"], 4),
                    "part_score": pair["part_score"],
                    "part_score_upper": pair["part_score_upper"],
                    "part_score_on_first": on_alt["part_score"],
                    "part_score_on_first_upper": on_alt["part_score_upper"],
                    "part_score_on_second": on_new["part_score"] if on_new else None,
                    "part_score_on_second_upper": (on_new["part_score_upper"] if on_new
                                                   else None),
                    "pays": bool(on_alt["significant"] and on_new is not None
                                 and on_new["significant"])}
            test["better"] = bool(pair["significant"] and test["pays"])
            tests.append(test)
            log(f"masked pair: {res['effect']} held-out {test['error_after']:.4g}, part score "
                f"{pair['part_score']:.3f} (upper {pair['part_score_upper']:.3f}), on "
                f"{alt['effect']} {on_alt['part_score_upper']:.3f}, on {new} "
                f"{test['part_score_on_second_upper']} -> "
                f"{'chosen' if test['better'] else 'not chosen'}")
            if test["better"]:
                return _chosen(res, joint), res, tests
    return None, None, tests


def swap_step(current: Candidate, current_res: dict[str, Any], singles: dict[str, Candidate],
              fitted: dict[frozenset, dict[str, Any]], pool_order: list[str], sims: _Sims,
              opt: DiagnoseOptions, log, rng: np.random.Generator, all_blocks: np.ndarray,
              counts: np.ndarray) -> tuple[Candidate, dict[str, Any], list[dict[str, Any]]]:
    """Stepwise selection's exchange step, after a later round has added an effect: each
    earlier choice is replaced in turn by the ``swap`` best candidates of the first ranking
    that are not chosen (its look-alikes are among them: what the first round preferred
    against the baseline alone may be the wrong one once a second effect is in) and by as
    many more that act on the same component (:func:`_same_target`; moc data, seed 12 of the
    singles: a 23.4 ms valve dead time ranked 5th alone, behind the spool lag that the hoses'
    missing friction favours; the lag was chosen, then ``line_friction`` on top, and only
    the overlap and a viscous force were tried in its place), the set
    refitted jointly, and the better set kept (:func:`swap_test`). ``fitted``: fits of sets
    of effects by their names (the first round's, the later rounds' joint ones), for the
    test that a replacing effect pays on top of the choices kept. Returns the (possibly
    new) selection, its fit and the tests made."""
    chosen = current.effect.split("+")
    tests: list[dict[str, Any]] = []
    if len(chosen) < 2 or opt.swap <= 0:
        return current, current_res, tests
    for drop in chosen[:-1]:  # (the last one was chosen on top of all the others)
        alternatives = [n for n in pool_order if n not in chosen][: opt.swap]
        # and as many of those that act on the same valve or sensor (its look-alikes by
        # their physics, wherever the first ranking put them: a delay, a lag and a dead
        # band, or a lag, an offset and a gain; the cylinder's friction laws, leaks and
        # loads are told apart by the force balance and their footprints)
        alternatives += [n for n in pool_order if n not in chosen and n not in alternatives
                         and _same_target(n, drop)
                         and registry.get(drop).target in ("valve", "sensor")][: opt.swap]
        if not alternatives:
            break
        reduced = without(current, current_res["params"], drop, singles)
        joint = [combine(reduced, current_res["params"], singles[n]) for n in alternatives]
        log(f"swap: {drop} in {current.effect} replaced by {', '.join(alternatives)} in turn")
        sub = DiagnoseOptions(**{**opt.__dict__, "refine": len(joint),
                                 "hopeless": math.inf})
        trial = [r for r in _search(joint, sub, sims, log, current_res["bins"])
                 if "params" in r]
        kept = fitted.get(frozenset(reduced.effect.split("+")))
        kept_bins = kept["bins"] if kept is not None and kept.get("refined") else None
        for res in sorted(trial, key=lambda r: r["error_after"]):
            test = swap_test(res, current_res, kept_bins, all_blocks, counts, rng, opt)
            tests.append(test)
            log(f"swap: {res['effect']} held-out {test['error_after']:.4g} against "
                f"{test['error_after_selection']:.4g}, gain {test['gain']:.3f} (lower "
                f"{test['gain_lower']:.3f}, outside {test['gain_outside_transients']:.3f}), "
                f"pays {test['pays']} -> {'swapped' if test['better'] else 'kept'}")
            if test["better"]:
                if "apply" in res:  # its values on the whole run (_search)
                    res.pop("apply")()
                cand = next(c for c in joint if c.effect == res["effect"])
                return cand, res, tests
    return current, current_res, tests


def model_form_first(trial: list[dict[str, Any]], best: dict[str, Any],
                     current_bins: np.ndarray, current_err: float, all_blocks: np.ndarray,
                     counts: np.ndarray, rng: np.random.Generator, opt: DiagnoseOptions,
                     first: bool, log) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """A round's structural fit (``Effect.structural``: the hoses' wall friction, which
    every rig's hoses have) that passes the round's test as well as its choice ``best``
    is chosen first; the choice is screened again on top of it in the next round (where it
    stays when it is a finding, and drops out when it only stood in for the model's form).
    Returns the structural fit and its step's figures, or None.

    Moc data (hoses with wall friction, the model without): a fitted valve overlap of
    0.07-0.16 V takes up the hoses' pressure losses; chosen before the hoses' friction, it
    stays beside it (seed 11 of the singles, a 25.4 ms spool lag and then an overlap on top:
    "partly explained"; with the hoses' friction first the lag alone, "explained"; seed 12,
    a telescopic coupling fitted to 0.3 %, then the overlap on top; seed 7 of the pairs, an
    internal leak under a dead time beside an overlap of 0.08 V)."""
    from .hints import FORCE_LAWS
    from .model_form import is_structural

    new = best["effect"].rpartition("+")[2]
    # (not beside a friction law: in steady motion a line loss and a piston friction both
    # raise the pressure the motion needs, and what tells them apart is the piston's force
    # balance (force_balance), not the part score: lumped data, no hose friction, pairs seed
    # 11, an end cushion with a Stribeck law: line_friction went first beside the law and
    # took its place)
    if is_structural(new) or new in FORCE_LAWS:
        return None
    prefix = best["effect"].rpartition("+")[0]
    forms = [r for r in trial if r is not best and r.get("refined")
             and r.get("bins") is not None and r["effect"].rpartition("+")[0] == prefix
             and is_structural(r["effect"].rpartition("+")[2])]
    for res in sorted(forms, key=lambda r: r["error_after"]):
        step = _step(res, current_bins, current_err, all_blocks, counts, rng, opt, first)
        # (and the typical part loses error: a line loss acts on every part of the run; one
        # that makes the typical part worse stands in for something else: lumped data, no
        # hose friction, seed 12 of the singles: beside a seal friction it kept 1.15 of the
        # typical part's error on a strong gain, then the seal on top of it gained nothing
        # and the run was left at 140 noise floors against the seal's 40.8 alone; on moc
        # data 0.33-0.90)
        ok = step["significant"] and step["part_score"] <= 1.0
        log(f"model form first: {res['effect']} part score {step['part_score']:.3f} (upper "
            f"{step['part_score_upper']:.3f}), gain {step['gain']:.3f} -> "
            f"{'chosen before ' + new if ok else 'not first'}")
        if ok:
            if "apply" in res:  # its values on the whole run (_search)
                res.pop("apply")()
            step["model_form_first"] = best["effect"]
            return res, step
    return None


def _same_target(a: str, b: str) -> bool:
    """Effects ``a`` and ``b`` act on the same kind of component (``Effect.target``)."""
    known = registry.available()
    return a in known and b in known and registry.get(a).target == registry.get(b).target


def balanced_on_top(ordered: list[dict[str, Any]], rem: dict[str, Any] | None,
                    cfg_effects: dict[str, Any], opt: DiagnoseOptions, log=None
                    ) -> list[dict[str, Any]]:
    """A later round's friction laws (``hints.FORCE_LAWS``, among its best ``second``) when
    the best-ranked one has two steady parameters (``force_balance.STEADY_PARAMS``: a seal
    force's level and pressure coefficient, LuGre's F_c and sigma2, which meet any pair of
    forces) or one whose curve misses the balance by more than ``BALANCE_FLOORS`` noise
    floors of the force: a refined law with one steady parameter whose curve meets the force the
    current selection's piston balance lacks in both directions
    (:func:`.force_balance.balance_misfit` within ``BALANCE_FLOORS`` noise floors of the
    force; ``rem`` significant by :func:`.remainder.judge`) takes its place when the
    two-parameter law does not leave significantly less held-out error (block bootstrap
    over the held-out blocks: the lower bound of the share it removes from the
    one-parameter law's error is <= 0).

    :func:`.force_balance.prefer_balanced_law` asks for no more held-out error at all.
    That fits a first round, where the friction is most of the error; on top of a first
    effect what is left is mostly the model's form, and the second steady parameter takes
    a share of it that the balance does not ask for (lumped data, seed 8 of the bench, a
    hidden Stribeck law of F_c 148 N under a pump efficiency of 0.906: the balance lacks
    257 N extending and 315 N retracting; refined on top of the pump, the seal force left
    37.8 noise floors held out, the viscous and Stribeck laws 40.1, of 42.7; the seal force
    was selected; a Stribeck law of F_c 354 N under a valve dead time, seed 9: a viscous
    force, whose curve through the origin cannot meet the two directions' forces, was
    selected)."""
    from .force_balance import BALANCE_FLOORS, STEADY_PARAMS, _moved, balance_misfit
    from .hints import FORCE_LAWS
    from .remainder import judge

    if not rem or state._PARTS is None or not all(d in rem for d in ("extension",
                                                                      "retraction")):
        return ordered
    found = judge({k: dict(v) if isinstance(v, dict) else v for k, v in rem.items()},
                  opt.form_tolerance)
    if not found["significant"] or not found["against"] or found["localized"]:
        return ordered
    laws = [i for i, r in enumerate(ordered[: opt.second])
            if r["effect"].rpartition("+")[2] in FORCE_LAWS]
    if len(laws) < 2:
        return ordered
    first = laws[0]
    lead = ordered[first]
    prefix, _, law = lead["effect"].rpartition("+")
    limit = BALANCE_FLOORS * float(rem.get("sigma_force_n", 0.0))
    own = balance_misfit(law, rem, (cfg_effects or {}).get(law) or {})
    if STEADY_PARAMS.get(law) not in (1, 2) or lead.get("bins") is None or (
            own is not None and own <= limit):
        return ordered
    held = state._PARTS[3]
    rng = np.random.default_rng(24680)
    for i in laws[1:]:
        r = ordered[i]
        rest, _, name = r["effect"].rpartition("+")
        if rest != prefix or not r.get("refined") or r.get("bins") is None:
            continue
        m = balance_misfit(name, rem, (cfg_effects or {}).get(name) or {})
        if m is None or m > limit:
            continue
        g, lower = gain(np.asarray(r["bins"]), np.asarray(lead["bins"]), held, rng,
                        opt.bootstrap, opt.confidence)
        if lower > 0.0:
            continue
        out, moved = _moved(ordered, i, first)
        moved["balance_met"] = round(m, 1)
        moved["force_balance"] = (
            f"ahead of {lead['effect']} ("
            + ("two steady parameters, which meet any pair of forces" if own is None else
               f"its curve misses the balance by {own:.0f} N")
            + "): its steady curve meets the force the piston's balance lacks in both "
            f"directions within {m:.1f} N; {law} removes {g:.0%} of its held-out error, not "
            f"significantly (lower bound {lower:.0%})")
        if log is not None:
            log(f"force balance on top: {moved['effect']} {moved['force_balance']}")
        return out
    return ordered
