"""The piston's force balance in steady motion (:mod:`.remainder`): friction hints after a
structural effect, the order of the friction laws, and the verdict when a force is left.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..physics.effects import registry
from . import state
from .candidate import EXCESS, _resolved, fmt_values
from .compare import Comparison
from .evaluation import _evaluate, _reference_ev
from .significance import part_score, stop_mask

if TYPE_CHECKING:
    from .candidate import Candidate, DiagnoseOptions, Knob
    from .evaluation import _Sims
    from .fitting import _Fit


def _add_force_hints(joint: list[Candidate], current: Candidate,
                     current_res: dict[str, Any], base: Comparison, events: np.ndarray,
                     opt: DiagnoseOptions, log=None) -> None:
    """Starting points for the friction laws screened on top of the current selection, from
    the force the current model lacks against the rod's motion
    (:func:`.remainder.force_remainder`, :func:`.hints.force_hints`): on top of a
    structural effect (``Effect.structural``: the hoses' wall friction) always, with the
    structural effect's knobs back at the config's values (its defaults: the configured
    hoses' laminar resistance); on top of any other selection when that force is a finding
    (:func:`.remainder.judge` with ``opt.form_tolerance``: significant, against the motion
    both ways, a level over the whole stroke), as for the first round
    (:func:`_add_baseline_force_hints`).

    On top of a non-structural first effect the laws started from their defaults only: a
    valve, leak, pump or sensor effect leaves the piston's steady force balance as it is
    (it moves the flows and the timing, not the force the chambers carry against the rod
    at a steady speed), so what the current model lacks there is the hidden friction's
    level at each direction's speed. Lumped data, pairs of seeds 7-10: a hidden Stribeck
    law (F_c 148-391 N) under a pump efficiency, a valve time constant or a dead time, and
    a LuGre law under entrained air: a viscous or seal force was selected beside the first
    effect, the Stribeck/LuGre fit on top of it never near the hidden level.

    A missing friction costs speed in the meter-out retraction, and the hose resistance
    fitted alone takes that speed (moc data with a hidden Stribeck law of F_c 153 N: a
    resistance factor of 1.18, where the no-effect runs fit about 1); from there, adding
    the right friction makes the fit worse (32.6 against 24.3 noise floors on the fitted
    blocks) and no point of the friction's global stage is better, so the law ranked 10th
    and was never refined. The force balance does not see the hoses (a line loss moves
    both port pressures so that it holds), so it gives the friction's level whatever the
    fitted resistance, and from the hoses' own resistance the joint fit starts where both
    are right (21.6). The hint only adds points (``_Fit.hint_search``)."""
    from .hints import force_hints
    from .remainder import force_remainder, judge

    structural = [n for n in current.effect.split("+") if registry.get(n).structural]
    ev = _reference_ev(base, current.effect, current_res)
    rem = force_remainder(ev, events) if ev is not None else None
    if not rem:
        return
    if not structural:
        found = judge({k: dict(v) if isinstance(v, dict) else v for k, v in rem.items()},
                      opt.form_tolerance)
        if not found["significant"] or not found["against"] or found["localized"]:
            return
    cfg = base.evaluation.target.config
    reset: dict[str, float] = {}
    for k in joint[0].knobs if joint else []:
        name, _, param = k.name.rpartition(":")
        if name in structural and not param.endswith("]"):
            reset[k.name] = float(_resolved(name, {}, cfg)[param])
    for c in joint:
        new = c.effect.split("+")[-1]
        entry = (cfg.get("effects") or {}).get(new) or {}
        names = {k.name for k in c.knobs}
        for hint in force_hints(new, rem, entry):
            point = {f"{new}:{p}": v for p, v in hint.items() if f"{new}:{p}" in names}
            if point:
                c.hints = [*c.hints, {**point, **{k: v for k, v in reset.items()
                                                   if k in names}}]
                if log is not None:
                    log(f"force hint {c.effect:30s} {point} (lacking "
                        + ", ".join(f"{d} {rem[d]['force_n']:.0f} N" for d in
                                    ("extension", "retraction") if d in rem) + ")")


def _add_baseline_force_hints(cands: list[Candidate], base: Comparison, events: np.ndarray,
                              opt: DiagnoseOptions, log=None) -> None:
    """Starting points for the first round's friction laws (``hints.FORCE_LAWS``) from the
    force the baseline lacks against the rod's motion in steady motion
    (:func:`.remainder.force_remainder`, :func:`.hints.force_hints`), when that force is a
    finding (:func:`.remainder.judge`: significant, against the motion both ways, a level
    over the whole stroke). As after a structural effect (:func:`_add_force_hints`), the
    balance gives a law's steady level whatever else the fit trades it against; the hint
    only adds points (``_Fit.hint_search``). Lumped data, seed 7 of the bench, a hidden
    Stribeck law of F_c 391 N: the balance lacks 500 N extending and 564 N retracting,
    i.e. F_c 389 N with Stribeck's b, met within 1.1 N; the fit without the hint ended at
    F_c 248 N with v_s at 1.3 mm/s, leaving 46.4 noise floors held out against the seal
    force's 40.7."""
    from .hints import FORCE_LAWS, force_hints
    from .remainder import force_remainder, judge

    rem = force_remainder(base.evaluation, events)
    if not rem:
        return
    found = judge({k: dict(v) if isinstance(v, dict) else v for k, v in rem.items()},
                  opt.form_tolerance)
    if not found["significant"] or not found["against"] or found["localized"]:
        return
    cfg = base.evaluation.target.config
    for c in cands:
        if c.effect not in FORCE_LAWS:
            continue
        entry = (cfg.get("effects") or {}).get(c.effect) or {}
        names = {k.name for k in c.knobs}
        for hint in force_hints(c.effect, rem, entry):
            point = {p: v for p, v in hint.items() if p in names}
            if point:
                c.hints = [*c.hints, point]
                if log is not None:
                    log(f"force hint {c.effect:30s} {point} (lacking "
                        + ", ".join(f"{d} {rem[d]['force_n']:.0f} N" for d in
                                    ("extension", "retraction") if d in rem) + ")")


def _moved(ordered: list[dict[str, Any]], pick: int, first: int
           ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """``ordered`` with its entry ``pick`` moved to place ``first`` (the others keep their
    order), and that entry."""
    out = list(ordered)
    moved = out.pop(pick)
    out.insert(first, moved)
    return out, moved


#: prefer_force_balance: a law leaving a mean force above this many noise floors of the
#: force (sigma_F per sample) is outranked by one that leaves at most a third of it (the
#: no-effect runs of both truth generators leave 0.3)
BALANCE_FLOORS = 1.0


def prefer_force_balance(ordered: list[dict[str, Any]], current: Candidate,
                         events: np.ndarray, opt: DiagnoseOptions, log=None
                         ) -> list[dict[str, Any]]:
    """A selection round on top of a structural effect (``Effect.structural``): the
    friction laws among its best ``second`` fits (``hints.FORCE_LAWS``)
    ordered by the force each leaves on the piston in steady motion
    (:func:`.remainder.force_remainder`, RMS over the two directions): when the best
    ranked law leaves more than ``BALANCE_FLOORS`` noise floors of the force, the best
    ranked one that leaves at most a third of that takes its place (the others keep their
    order).

    The held-out error cannot tell the laws apart there: what is left after the hoses'
    friction is mostly the line model's form, and the retraction's speed, which every
    force and the hoses' resistance move, dominates it (moc seed 5, hidden Stribeck F_c
    153 N: a viscous force of 2046 N s/m scores 0.200 on the held-out blocks and leaves 40
    N extending and -25 N retracting; the Stribeck law at the hidden values scores 0.288
    and leaves 0.5 and 1.1 N; the no-effect runs leave 1-3.6 N). The force balance is
    independent of the hoses, so it is the friction law's own signature. Measured limit
    (moc seed 5, all candidates): it did not put the hidden law first; the least squares pulls every
    refined law off the balance by the same retraction speed (the seal force fitted
    from its balanced start left 32 and 44 N), so the refined laws differ in it by less
    than a factor 3, and the viscous force (Stribeck hidden) or the seal force (LuGre
    hidden) was selected beside ``line_friction``. It decides a case (moc bench, seed 6 of
    the 2026-12-24 draws, seven friction cases instrumented: 15 rounds, one reordered): a
    hidden viscous force of 4526 N s/m, round 2 on top of ``line_friction``, the seal force
    ranked first leaving 13.0 / -11.3 N, the viscous law 3.2 / 2.1 N: the viscous law moved
    first and was selected (4526 fitted 4520)."""
    from .hints import FORCE_LAWS
    from .remainder import force_remainder

    if not any(registry.get(n).structural for n in current.effect.split("+")):
        return ordered
    laws = [i for i, r in enumerate(ordered[: opt.second])
            if r["effect"].split("+")[-1] in FORCE_LAWS]
    if len(laws) < 2:
        return ordered
    misfit: dict[int, float] = {}
    sigma = math.inf
    for i in laws:
        out = _evaluate(ordered[i]["effect"], ordered[i]["params"])
        rem = force_remainder(out[3], events) if out is not None else None
        forces = [rem[d]["force_n"] for d in ("extension", "retraction") if rem and d in rem]
        if forces:
            misfit[i] = float(np.sqrt(np.mean(np.square(forces))))
            sigma = rem["sigma_force_n"]
            ordered[i]["force_left_n"] = [rem[d]["force_n"] for d in ("extension",
                                                                     "retraction") if d in rem]
    first = laws[0]
    if first not in misfit or misfit[first] <= BALANCE_FLOORS * sigma:
        return ordered
    better = [i for i in laws if i in misfit and misfit[i] <= misfit[first] / 3.0]
    if not better:
        return ordered
    pick = better[0]
    out, moved = _moved(ordered, pick, first)
    moved["balanced_over"] = ordered[first]["effect"]  # (selection.exchange)
    moved["force_balance"] = (f"ahead of {ordered[first]['effect']}, which leaves "
                              f"{misfit[first]:.0f} N of the piston's force balance in "
                              f"steady motion (this one {misfit[pick]:.1f} N)")
    if log is not None:
        log(f"force balance: {moved['effect']} ({misfit[pick]:.1f} N left) ahead of "
            f"{ordered[first]['effect']} ({misfit[first]:.0f} N left)")
    return out


#: the friction laws' parameters that set their force in steady motion (the rest, a
#: breakaway level, a Stribeck velocity, bristles, act at the onsets; Stribeck's viscous
#: term is not fitted): a law with one is tested by the two directions' forces, a law with
#: two meets any pair of them
STEADY_PARAMS = {"coulomb_friction": 1, "viscous_friction": 1, "stribeck_friction": 1,
                 "lugre_friction": 2, "seal_pressure_friction": 2}


def balance_misfit(law: str, rem: dict[str, Any], entry: dict[str, Any] | None = None
                   ) -> float | None:
    """RMS over the two directions of steady motion of the force that ``law``'s steady curve
    through the force balance (its force hint, :func:`.hints.force_hints`) leaves of the
    force ``rem`` (:func:`.remainder.force_remainder`) lacks; None for a law with two
    steady parameters (``STEADY_PARAMS``: it meets both directions whatever the data) or
    without both directions or a hint."""
    from .hints import _spec_default, force_hints

    if STEADY_PARAMS.get(law) != 1 or not all(d in rem for d in ("extension", "retraction")):
        return None
    hints = force_hints(law, rem, entry)
    if not hints:
        return None
    h = hints[0]
    b = (h.get("coefficient", 0.0) if law == "viscous_friction" else
         _spec_default(law, "viscous_coefficient", entry or {})
         if law == "stribeck_friction" else 0.0)
    level = h.get("coulomb_force", 0.0)
    left = [rem[d]["force_n"] - (level + b * rem[d]["speed_m_s"])
            for d in ("extension", "retraction")]
    return float(np.sqrt(np.mean(np.square(left))))


def _carrying_law(ordered: list[dict[str, Any]], laws: list[int], prefix: str, limit: float,
                  misfit, opt: DiagnoseOptions) -> int | None:
    """:func:`prefer_balanced_law` when its leader has one steady parameter and misses the
    balance: the first other law of the round (the same selection before it, refined) that
    carries the force the balance lacks in both directions within ``limit`` (a law with one
    steady parameter by its curve, :func:`balance_misfit`; one with two by what its fitted
    model leaves, which :func:`balance_fit` set) and that the held-out data do not reject
    against the leader (the leader's held-out part score against it has an upper bound >= 1
    at ``opt.confidence``, as :func:`.nesting.lookalike_laws` groups them), else None."""
    from .remainder import force_remainder

    if state._PARTS is None or state._EVENTS is None:
        return None
    lead = ordered[laws[0]]
    for i in laws[1:]:
        r = ordered[i]
        if r["effect"].rpartition("+")[0] != prefix or not r.get("refined"):
            continue
        m = misfit(i)
        if m is None:  # two steady parameters: what the fitted model leaves
            out = _evaluate(r["effect"], r["params"])
            rem = force_remainder(out[3], state._EVENTS) if out is not None else None
            rows = _left(rem)
            m = float(np.sqrt(np.mean([f * f for f, _ in rows]))) if rows else None
        if m is not None and m <= limit and _not_rejected(r, lead, opt):
            return i
    return None


def _not_rejected(r: dict[str, Any], lead: dict[str, Any], opt: DiagnoseOptions) -> bool:
    """The held-out data do not reject ``r`` against ``lead``: the lead's held-out part
    score against it has an upper bound >= 1 at ``opt.confidence`` (block bootstrap), as
    :func:`.nesting.lookalike_laws` groups the friction laws."""
    if state._PARTS is None or r.get("bins") is None or lead.get("bins") is None:
        return False
    _, counts, _, held = state._PARTS
    _, upper = part_score(r["bins"], lead["bins"], counts, held, np.random.default_rng(4243),
                          opt.bootstrap, opt.confidence)
    return upper >= 1.0


def prefer_balanced_law(ordered: list[dict[str, Any]], rem: dict[str, Any] | None,
                        cfg_effects: dict[str, Any], opt: DiagnoseOptions, log=None
                        ) -> list[dict[str, Any]]:
    """A round's friction laws (``hints.FORCE_LAWS``, added to the same selection, among
    its best ``second``) judged by the piston's force balance in steady motion: when the
    reference model (the baseline, or the current selection) lacks a force against the
    motion (``rem``, :func:`.remainder.force_remainder`, significant by
    :func:`.remainder.judge`), a law with one steady parameter (``STEADY_PARAMS``) whose
    curve meets that force in both directions within ``BALANCE_FLOORS`` noise floors of
    the force (:func:`balance_misfit`) takes the place of the best-ranked law when that
    one is not such a law, and the balanced one leaves no more held-out error.

    On a rig that moves at one speed per direction the balance gives two forces: a law with
    two steady parameters (a seal force's level and pressure coefficient, LuGre's F_c and
    sigma2) meets any two, so they do not test it; a law with one (Coulomb, a viscous
    force, Stribeck with its given viscous term) is tested by the second and passes or
    fails. The held-out part score cannot tell these laws apart where the model's form
    differs from the rig: a second steady parameter that is free takes up some of the line
    model's form (moc data, seed 6 of the bench, a hidden Stribeck law of F_c 145.3 N, on
    top of ``line_friction``: the seal force at a pressure coefficient of 3.3e-6 N/Pa, a
    Coulomb level of 239 N with 87 N more in the retraction, led with part score 0.277
    against 0.299, held-out error 39.8 noise floors; the Stribeck law 39.0; the force
    balance asks for F_c 145.65 N with Stribeck's b and is met within 2 N, a viscous force
    misses it by ~27 N).

    The other way round (``opt.balance_fit``): a leading law with one steady parameter
    whose curve misses the balance by more than the limit gives way to the first law of
    the round that carries it and that the held-out data do not reject against the leader
    (:func:`_carrying_law`). Lumped data, seed 10 of the bench, a hidden LuGre law of F_c
    386 N and sigma2 2111 N s/m (617 N lacking at 0.109 m/s, 750 N at 0.174 m/s): Stribeck
    at F_c 541 N with its given b misses both by 34 N, yet led on held-out error (36.35
    against LuGre's 37.38 at F_c 395 N, sigma2 2040 N s/m, which carries the balance)."""
    from .hints import FORCE_LAWS
    from .remainder import judge

    if not rem or not all(d in rem for d in ("extension", "retraction")):
        return ordered
    found = judge(dict(rem), opt.form_tolerance)
    if not found["significant"] or not found["against"] or found["localized"]:
        return ordered

    def split(name: str) -> tuple[str, str]:
        rest, _, law = name.rpartition("+")
        return rest, law

    laws = [i for i, r in enumerate(ordered[: opt.second]) if split(r["effect"])[1] in FORCE_LAWS]
    if len(laws) < 2:
        return ordered
    first = laws[0]
    prefix = split(ordered[first]["effect"])[0]
    sigma = float(rem.get("sigma_force_n", 0.0))
    limit = BALANCE_FLOORS * sigma

    def misfit(i: int) -> float | None:
        law = split(ordered[i]["effect"])[1]
        return balance_misfit(law, rem, (cfg_effects or {}).get(law) or {})

    lead = misfit(first)
    if lead is not None and lead <= limit:
        ordered[first]["balance_met"] = round(lead, 1)  # (selection.exchange)
        return ordered
    if lead is not None and opt.balance_fit:  # (the leader cannot meet the balance)
        pick = _carrying_law(ordered, laws, prefix, limit, misfit, opt)
        if pick is not None:
            out, moved = _moved(ordered, pick, first)
            moved["balanced_over"] = ordered[first]["effect"]  # (selection.exchange)
            moved["balance_met"] = True
            moved["force_balance"] = (
                f"ahead of {ordered[first]['effect']}, whose steady curve cannot meet the "
                f"force the piston's balance lacks in both directions (it misses it by "
                f"{lead:.0f} N); this one carries it and is not significantly worse on "
                f"held-out data ({moved['error_after']:.4g} against "
                f"{ordered[first]['error_after']:.4g} noise floors)")
            if log is not None:
                log(f"force balance: {moved['effect']} {moved['force_balance']}")
            return out
    better = [i for i in laws[1:] if split(ordered[i]["effect"])[0] == prefix
              and ordered[i].get("refined")
              and (ordered[i]["error_after"] <= ordered[first]["error_after"]
                   or (opt.balance_fit and _not_rejected(ordered[i], ordered[first], opt)))
              and (m := misfit(i)) is not None and m <= limit]
    if not better:
        return ordered
    pick = better[0]
    out, moved = _moved(ordered, pick, first)
    moved["balanced_over"] = ordered[first]["effect"]  # (selection.exchange)
    moved["balance_met"] = round(misfit(pick), 1)
    moved["force_balance"] = (
        f"ahead of {ordered[first]['effect']}: its steady curve meets the force the piston's "
        f"balance lacks in both directions within {misfit(pick):.1f} N (one steady parameter; "
        f"{ordered[first]['effect']} "
        + (f"misses it by {lead:.0f} N" if lead is not None else "has two, which meet any "
           "pair") + f"), and the held-out data do not prefer the other significantly "
        f"({moved['error_after']:.4g} against {ordered[first]['error_after']:.4g} noise "
        "floors)")
    if log is not None:
        log(f"force balance: {moved['effect']} {moved['force_balance']}")
    return out


def structural_remainder(verdict: str, summary: str, selected: list[dict[str, Any]],
                         final_ev, events: np.ndarray, mismatch: dict[str, Any],
                         opt: DiagnoseOptions) -> tuple[str, str]:
    """The verdict once more where only structural effects were selected
    (``Effect.structural``: the hoses' wall friction, model form that every rig has).

    Such an effect explains a share of any run: that it was selected says nothing about
    whether something else is missing as well. What a line loss cannot explain is a force
    on the piston: in steady motion it moves both port pressures so that the piston's
    force balance holds (:mod:`.remainder`). So the force the final model lacks against
    the rod's motion (``mismatch["force_remainder"]``, recorded whenever something is selected) is
    judged (:func:`.remainder.judge`: above 3 noise floors of the force and 2 % of the
    force the chambers carry): where it is significant, an "explained" that rests on
    structural effects alone becomes *partly explained* (a level over the whole stroke: a
    friction or load that the library has, which the search did not fit), or *not in
    library* (a force over a part of the stroke only: no library effect gives one). On moc
    data with nothing hidden the force left is 1-3 N (0.3 noise floors, seeds 1-5), with a
    hidden Stribeck or LuGre law 240-330 N, with a friction band 650-950 N over 9 cm of
    the stroke; line transients (``events``, and the final model's own stops) are left
    out."""
    from .remainder import force_remainder, judge

    if final_ev is None:
        return verdict, summary
    rem = force_remainder(final_ev, events | stop_mask(final_ev, opt.event_window))
    if rem is None:
        return verdict, summary
    found = judge(rem, opt.form_tolerance)
    mismatch["force_remainder"] = {**rem, **found}
    names = [s["effect"] for s in selected]
    if verdict != "explained" or not names or not found["significant"] or not all(
            registry.get(n).structural for n in names):
        return verdict, summary
    what = " + ".join(names)
    parts_ = []
    for d in found["directions"]:
        r = rem[d]
        where = (f" over x = {r['stretch_m'][0]:.3g}-{r['stretch_m'][1]:.3g} m"
                 if "stretch_m" in r else "")
        peak = max((b[2] for b in r["bands"]), key=abs)
        parts_.append(f"{d} {r['force_n']:.0f} N on average ({r['noise_floors']:.3g} noise "
                      f"floors of the force; up to {peak:.0f} N{where}) at "
                      f"{1e3 * r['speed_m_s']:.0f} mm/s")
    lacking = "; ".join(parts_)
    left = mismatch.get("error_elsewhere")
    head = (f"{what} explains the hoses' share of the error, but a force on the piston that "
            f"no line loss gives remains ({left} noise floors outside the line transients): "
            f"in steady motion the measured pressures push against the rod's motion "
            f"harder than the model's: {lacking}")
    if found["localized"]:
        return ("not in library", head + "; it acts over a part of the stroke only, which "
                "no effect in the library gives (a friction band, a scored tube, a load from "
                "a position on): the missing effect is not in the library yet")
    kind = ("a friction against the motion (Coulomb, Stribeck, LuGre, viscous, seal) that "
            "the search did not fit" if found["against"] else
            "a force of one sign whichever way the rod moves: a load the model lacks, or "
            "an offset of a pressure transducer")
    return ("partly explained", head + f"; over the whole stroke: {kind}")


#: the knobs of each friction law that set its force in steady motion, and what each one
#: multiplies there (its regressor over the two directions of steady motion: 1 for a
#: level, the measured speed for a viscous coefficient, the gauge chamber pressures' sum
#: for a seal's pressure coefficient); the first is the level a one-direction solve keeps
STEADY_KNOBS = {"coulomb_friction": (("coulomb_force", "level"),),
                "viscous_friction": (("coefficient", "speed"),),
                "stribeck_friction": (("coulomb_force", "level"),),
                "lugre_friction": (("coulomb_force", "level"), ("viscous_coefficient", "speed")),
                "seal_pressure_friction": (("base_force", "level"),
                                           ("pressure_coefficient", "pressure"))}


def _left(rem: dict[str, Any] | None) -> list[tuple[float, dict[str, float]]] | None:
    """(force lacking against the motion [N], regressors) per direction of steady motion."""
    from ..units import P_ATM

    if not rem or not all(d in rem for d in ("extension", "retraction")):
        return None
    return [(rem[d]["force_n"], {"level": 1.0, "speed": rem[d]["speed_m_s"],
                                 "pressure": max(rem[d]["pressure_a_pa"] - P_ATM, 0.0)
                                 + max(rem[d]["pressure_b_pa"] - P_ATM, 0.0)})
            for d in ("extension", "retraction")]


def _balance_task(args: tuple[str | None, dict[str, float]]):
    """:func:`.evaluation._sim_task`, and the force the model still lacks in steady motion
    (:func:`_left`, outside the line transients ``state._EVENTS``) with its noise floor."""
    import time

    from .remainder import force_remainder
    from .state import _bin_sse

    t0 = time.process_time()
    out = _evaluate(*args)
    if out is None:
        return None
    r, e_fit, e_held, ev = out
    rem = force_remainder(ev, state._EVENTS)
    return ((r, e_fit, e_held, ev.error(), time.process_time() - t0, _bin_sse(ev)),
            _left(rem), float(rem["sigma_force_n"]) if rem else math.inf)


def _balanced_step(knobs: list[tuple[Knob, str]], point: dict[str, float],
                   left: list[tuple[float, dict[str, float]]]) -> dict[str, float]:
    """``point`` with its steady knobs moved by the least-squares increments that carry the
    force ``left`` lacks in both directions (exact for two knobs whose regressors differ by
    a fifth; else the first, a level or a slope, alone), within the knobs' bounds."""
    f = np.array([row[0] for row in left])
    cols = [np.array([row[1][reg] for row in left]) for _, reg in knobs]
    if len(cols) == 2 and abs(cols[1][0] - cols[1][1]) <= 0.2 * max(np.abs(cols[1])):
        knobs, cols = knobs[:1], cols[:1]
    step = np.linalg.lstsq(np.column_stack(cols), f, rcond=None)[0]
    out = dict(point)
    for (k, _), d in zip(knobs, step, strict=True):
        out[k.name] = min(max(float(point[k.name]) + float(d), k.lo), k.hi)
    return out


#: balance_fit: the local scans of the earlier selection's knobs, either side of their value,
#: as shares of each knob's range (in its search coordinate ``u``)
EARLIER_SPANS = (0.05, 0.01)


def _earlier_knobs(f: _Fit) -> list:
    """The knobs of the effects selected before the law (a joint fit on top of them), which
    the joint least squares moved together with the law's level off the balance."""
    if "+" not in f.cand.effect:
        return []
    return [k for k in f.cand.knobs[f.cand.n_new:] if k.name != "command_shift"]


def balance_fit(f: _Fit, sims: _Sims, log=None, scan: bool = True) -> None:
    """A friction law's fit held to the piston's force balance in steady motion.

    In steady motion the force a friction law adds is what the measured chamber pressures
    say the piston's balance lacks (:mod:`.remainder`; a line loss moves both ports so that
    it holds, whatever the line model), and the mean over thousands of samples measures it
    to about a newton. The pointwise least squares does not keep to it: the pressures'
    residual is dominated by the line transients, where the model's form differs from the
    rig, and the law's steady level is traded for a little less of that (lumped data, seed
    10 of the bench, a hidden Stribeck law of F_c 142 N: fitted F_c 43 N with v_s on its
    bound, leaving 51 and 92 N of the balance in the two directions, fitted-block error
    15.02 against 16.59 at the hidden values, held-out 38.14 against 37.23; the seal force
    and a viscous force likewise left 62-96 N). So where the fitted law leaves more than
    ``BALANCE_FLOORS`` noise floors of the force (RMS over the two directions), its steady
    knobs (``STEADY_KNOBS``) are set to carry what is left (:func:`_balanced_step`, twice:
    the model's speed moves a little), and with ``scan`` every other new knob but the
    breakaway level (the Stribeck velocity; ``breakaway.fit_breakaway`` places the static
    level from the ringing) is scanned over its range with the steady knobs balanced at
    each point, the best by the fit's objective kept; on top of a selection, the earlier
    effects' knobs (:func:`_earlier_knobs`) are then scanned locally (``EARLIER_SPANS``)
    with the steady knobs balanced at each point: the joint least squares moved them with
    the law's level off the balance (lumped data, a hidden Stribeck law of F_c 354 N under
    a valve dead time of 124.8 ms, seed 9 of the pairs: on top of the dead time the
    Stribeck law balanced at F_c 355.8 N kept the joint fit's dead time of 128.0 ms, whole
    run error 87.7 noise floors, 56.9 at 124.8 ms; a viscous force at 126.1 ms left 42.5
    held out against the Stribeck law's 76.6 and was selected). The law then carries what
    the balance measures and the search only chooses what the transients show; a law that
    cannot meet the two directions' forces (a viscous force through the origin where a level
    is lacking) keeps the least-squares compromise and the error that costs it. The fit's best
    is replaced (``balanced`` in its result) even though its objective is higher."""
    law = f.cand.effect.split("+")[-1]
    if not f.opt.balance_fit or law not in STEADY_KNOBS or state._EVENTS is None \
            or "params" not in f.best:
        return
    prefix = f"{law}:" if "+" in f.cand.effect else ""
    new = f.cand.knobs[: f.cand.n_new]
    by_name = {k.name: k for k in new}
    steady = [(by_name[prefix + p], reg) for p, reg in STEADY_KNOBS[law] if prefix + p in by_name]
    if not steady:
        return
    skip = {prefix + p for p in (*registry.get(law).breakaway_params, *[
        p + EXCESS for p in registry.get(law).breakaway_params])}
    held = {k.name for k, _ in steady} | skip
    others = [k for k in new if k.name not in held] if scan else []
    at = 3 if f.objective == "all" else 1  # the objective in _balance_task's first part

    def run(points: list[dict[str, float]]) -> list:
        tasks = [(f.cand.effect, p) for p in points]
        sims.count += len(tasks)
        outs = (list(sims.pool.map(_balance_task, tasks)) if sims.pool is not None
                else [_balance_task(t) for t in tasks])
        f.record(points, [o[0] if o is not None else None for o in outs])
        return outs

    def rms(o) -> float:
        return float(np.sqrt(np.mean([x[0] ** 2 for x in o[1]]))) if o and o[1] else math.inf

    def balanced(points: list[dict[str, float]], outs: list) -> list[tuple[dict, Any]]:
        pairs = list(zip(points, outs, strict=True))
        for _ in range(2):
            todo = [i for i, (p, o) in enumerate(pairs) if o is not None and o[1] is not None
                    and rms(o) > 0.1 * BALANCE_FLOORS * o[2]]
            if not todo:
                break
            pts = [_balanced_step(steady, pairs[i][0], pairs[i][1][1]) for i in todo]
            for i, p, o in zip(todo, pts, run(pts), strict=True):
                if o is not None and rms(o) < rms(pairs[i][1]):
                    pairs[i] = (p, o)
        return [(p, o) for p, o in pairs if o is not None]

    start = dict(f.best["params"])
    out0 = run([start])[0]
    if out0 is None or out0[1] is None or rms(out0) <= BALANCE_FLOORS * out0[2]:
        return
    cands = balanced([start], [out0])
    best = min(cands, key=lambda po: po[1][0][at], default=None)
    for k in others:
        if best is None:
            break
        pts = [{**best[0], k.name: k.from_u(float(u))}
               for u in np.linspace(k.to_u(k.lo), k.to_u(k.hi), f.opt.scan)]
        # (a point no worse balanced than the best so far: a law that cannot meet both
        # directions is not led back off the balance by its other knobs)
        limit = max(BALANCE_FLOORS * best[1][2], 1.1 * rms(best[1]))
        best = min([best, *[po for po in balanced(pts, run(pts)) if rms(po[1]) <= limit]],
                   key=lambda po: po[1][0][at])
    for k in _earlier_knobs(f) if scan else []:
        for width in EARLIER_SPANS:  # (a coarse then a fine local scan)
            if best is None:
                break
            u0 = k.to_u(best[0][k.name])
            span = width * (k.to_u(k.hi) - k.to_u(k.lo))
            pts = [{**best[0], k.name: k.from_u(float(u))}
                   for u in np.linspace(u0 - span, u0 + span, f.opt.local_scan)
                   if k.to_u(k.lo) <= u <= k.to_u(k.hi) and u != u0]
            limit = max(BALANCE_FLOORS * best[1][2], 1.1 * rms(best[1]))
            best = min([best, *[po for po in balanced(pts, run(pts)) if rms(po[1]) <= limit]],
                       key=lambda po: po[1][0][at])
    if best is None:
        return
    p, o = best
    _, e_fit, e_held, e_all, _, bins = o[0]
    kept = {"breakaway": f.best["breakaway"]} if "breakaway" in f.best else {}
    f.best = {"params": dict(p), "error_fit": e_all if f.objective == "all" else e_fit,
              "error_after": e_held, "error_all": e_all, "bins": bins, **kept,
              "balanced": {"left_before_n": [round(x[0], 1) for x in out0[1]],
                           "left_n": [round(x[0], 1) for x in o[1]],
                           "knobs": [k.name for k, _ in steady]}}
    if log is not None:
        log(f"force balance {f.cand.effect:26s} steady knobs to the balance: left "
            f"{f.best['balanced']['left_before_n']} -> {f.best['balanced']['left_n']} N, "
            f"error {e_held:.4g} held out at "
            + fmt_values(p))
