"""Laws that contain each other (``Effect.nests``): each tried at the other's fitted point,
the simpler preferred unless the richer is significantly better, look-alikes named.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..physics.effects import registry
from ..sim.config import RigConfig
from . import state
from .candidate import EXCESS, _resolved, parts
from .evaluation import SHIFT, _evaluate, _values
from .significance import part_score

if TYPE_CHECKING:
    from .candidate import Candidate, DiagnoseOptions
    from .evaluation import _Sims
    from .fitting import _Fit


def _nests(rich: str, simple: str) -> bool:
    """Does the (combined) candidate ``rich`` nest ``simple``: the same effects but one,
    and that one of ``rich`` nests (``Effect.nests``, transitively) that one of ``simple``
    (``a+lugre_friction`` nests ``a+stribeck_friction``)."""
    from ..physics.effects.base import nested_effects

    a, b = rich.split("+"), simple.split("+")
    if len(a) != len(b):
        return False
    extra_a, extra_b = [n for n in a if n not in b], [n for n in b if n not in a]
    return len(extra_a) == len(extra_b) == 1 and extra_b[0] in nested_effects(extra_a[0])


def nest_point(values: dict[str, float], effect: str, to: Candidate,
               config: RigConfig) -> dict[str, float] | None:
    """The knobs of candidate ``to`` at the fitted ``values`` of ``effect``, where one of
    the two nests the other (:func:`_nests`): the richer law at the nested one's point (its
    limit, ``Effect.nest_values``: LuGre at a viscous fit is sigma2 = b with no Coulomb
    level), or the nested law at the richer one's point projected onto it (a Stribeck curve
    at LuGre's steady curve); clipped to the knobs' ranges. None when they do not nest."""
    if _nests(effect, to.effect):
        rich, simple, up = effect, to.effect, False
    elif _nests(to.effect, effect):
        rich, simple, up = to.effect, effect, True
    else:
        return None
    r = next(n for n in rich.split("+") if n not in simple.split("+"))
    s = next(n for n in simple.split("+") if n not in rich.split("+"))
    src = {n: _resolved(n, given, config) for n, given in
           parts(effect, {k: v for k, v in values.items() if k != SHIFT}, config).items()}
    own = src.pop(r if not up else s)
    link = registry.get(r).nest_values.get(s, {})
    if up:  # the richer law's parameters from the nested one's
        mapped = {n: (own[v] if isinstance(v, str) else v) for n, v in link.items()}
        names = registry.get(r).Params.specs()
    else:  # the nested law's from the richer one's (its limit values dropped)
        mapped = {v: own[n] for n, v in link.items() if isinstance(v, str)}
        names = registry.get(s).Params.specs()
    to_name = r if up else s  # (what the source leaves open: as the config gives it)
    src[to_name] = _resolved(to_name, {**{n: v for n, v in own.items() if n in names},
                                       **mapped}, config)
    first = to.effect.split("+")[0]
    point: dict[str, float] = {}
    for k in to.knobs:
        eff, _, param = k.name.rpartition(":")
        got = src.get(eff or first, {})
        if param.endswith(EXCESS):
            base = param[: -len(EXCESS)]
            over = registry.get(eff or first).excess_params[base]
            if base not in got or over not in got:
                return None
            x = float(got[base]) - float(got[over])
        elif param in got and isinstance(got[param], (int, float)):
            x = float(got[param])
        else:
            return None
        point[k.name] = min(max(x, k.lo), k.hi)
    if SHIFT in values:
        point[SHIFT] = values[SHIFT]
    return point


def _nested_starts(targets: list[_Fit], fits: list[_Fit], sims: _Sims, log) -> list[_Fit]:
    """Each of the ``targets`` tried at the fitted point of every other fit it nests or is
    nested in (:func:`nest_point`): a richer law fits the fitted blocks at least as well as
    the law it nests, at that law's point; a search that ended worse missed it (LuGre
    fitted with sigma2 = 31 N s/m for the hidden 784 N s/m, behind the Stribeck curve it
    contains), and the nested rule (:func:`prefer_nested`) would compare a miss, not the
    laws. And a nested law is tried at the richer one's steady curve. All such points are
    simulated at once; returns the targets whose fit they improved (to be polished again)."""
    work, before = [], {id(f): f.best["error_fit"] for f in targets}
    for a in targets:
        for b in fits:
            if a is b or "params" not in a.best or "params" not in b.best:
                continue
            point = nest_point(b.best["params"], b.cand.effect, a.cand, state._TARGET.config)
            if point is not None:
                work.append((a, point))
    if not work:
        return []
    sims.batch(work)
    moved = [a for a in targets if a.best["error_fit"] < before[id(a)]]
    for a in moved:
        log(f"nested start {a.cand.effect:24s} error {before[id(a)]:.4g} -> "
            f"{a.best['error_fit']:.4g} (fit) at a nested law's fitted point")
    return moved


def prefer_nested(fits: list[tuple[str, np.ndarray | None, float]],
                  ref_bins: np.ndarray | None, opt: DiagnoseOptions, log=None
                  ) -> list[tuple[str, dict[str, Any] | None]]:
    """The ranking's order, with a law ahead of every richer law that nests it
    (``Effect.nests``) unless the richer one is significantly better on held-out data: the
    richer law goes just behind the simpler (the laws between keep their places: a third
    law that scores better than the simpler one is not pushed down by the move).

    ``fits``: (candidate, per-bin error, held-out part score). Sorted by part score first;
    then for each richer law ranked above a law it nests, the held-out part score of the
    richer against the simpler (:func:`part_score` with the simpler's bins as the base:
    the typical held-out part's share of the simpler law's squared error that the richer
    one leaves) and its upper confidence bound (block bootstrap over the held-out blocks,
    ``opt.confidence``). A richer law that fits more parameters always gains on the blocks
    it was fitted on; only when it leaves less on the held-out ones with confidence (upper
    bound below 1) does the run carry evidence for what it adds (a breakaway, bristles);
    otherwise the simpler is the diagnosis' answer (parsimony: the nested law is the null
    hypothesis) and the richer a look-alike the run cannot separate from it. Returns
    (candidate, note or None) in order; the note is on the simpler law now ahead."""
    order = sorted(fits, key=lambda f: f[2])
    notes: dict[str, dict[str, Any]] = {}
    if state._PARTS is None or len(order) < 2:
        return [(f[0], None) for f in order]
    _, counts, _, held = state._PARTS
    rng = np.random.default_rng(4242)
    # the simpler law first; then the friction laws the part score cannot tell apart
    # by their squared error (lookalike_laws), and the nested rule once more on that
    for settled in (False, True):
        if settled:
            order = lookalike_laws(order, opt, log)
        for _ in range(len(order) ** 2):  # nesting is a strict order: this ends
            moved = False
            for i, (rich, rich_bins, _) in enumerate(order):
                for j in range(i + 1, len(order)):
                    simple, simple_bins, _ = order[j]
                    if simple_bins is None or rich_bins is None or not _nests(rich, simple):
                        continue
                    score, upper = part_score(simple_bins, rich_bins, counts, held, rng,
                                              opt.bootstrap, opt.confidence)
                    if upper < 1.0:
                        if log is not None and not settled:
                            log(f"nested: {rich} ahead of {simple} (which it nests; held-out "
                                f"part score {score:.3f}, upper {upper:.3f}: significantly "
                                "better)")
                        continue  # the richer law earns its parameters
                    notes[simple] = {"nested_in": rich, "part_score": round(score, 4),
                                     "part_score_upper": round(upper, 4),
                                     "limit": _nest_limit(rich, simple)}
                    if log is not None:
                        log(f"nested: {simple} ahead of {rich} (which nests it; held-out part "
                            f"score {score:.3f}, upper {upper:.3f}: not significantly better)")
                    order.insert(j, order.pop(i))  # the richer law just behind the simpler
                    moved = True
                    break
                if moved:
                    break
            if not moved:
                break
    return [(f[0], notes.get(f[0])) for f in order]


def lookalike_laws(order: list[tuple[str, np.ndarray | None, float]], opt: DiagnoseOptions,
                   log=None) -> list[tuple[str, np.ndarray | None, float]]:
    """The friction laws of a round (``hints.FORCE_LAWS``, each added to the same selection)
    that the held-out part score cannot tell from the best of them, reordered among their
    places by the held-out squared error each leaves (least first); the other candidates
    keep their places. ``order``: (candidate, per-bin error, part score), by part score.

    A friction law acts on one force, the piston's friction, and on a rig that moves at one
    speed per direction every law fits the same steady levels: two fitted laws are then the
    same model over most of the run, and differ where a law's own signature lies, in a few
    windows (the motion onsets: a breakaway, a pressure- or speed-proportional force while
    the speed or the pressures change). The part score (the geometric mean over parts) is
    made to discount a few windows, so that the line transients cannot outvote an effect
    that removes the error from every other part; between such look-alikes it has nothing
    left to protect, and their order by it is set by those few windows at a discount. The
    squared error weighs them in full. A law is in the group when the best law's held-out
    part score against it is not below 1 with confidence (block bootstrap over the held-out
    blocks, ``opt.confidence``: the best law is not significantly better). The nested rule
    (:func:`prefer_nested`) then still puts a simpler law ahead of a richer one that is
    not significantly better.

    Lumped data, seed 8 (bench draw): a hidden Stribeck law, the seal force at its pressure
    coefficient's lower bound (a Coulomb level: 149 N for F_c 148 N) led with part score
    0.376 against Stribeck's 0.382 (upper bound of the pair 1.009), held-out errors 43.40
    and 42.71 noise floors; a hidden viscous force of 2331 N s/m, Stribeck at a 12 N
    breakaway (a Coulomb level) led with 0.174 against 0.188 (upper 1.100), held-out 43.98
    against the viscous law's 42.55."""
    from .hints import FORCE_LAWS

    _, counts, _, held = state._PARTS

    def split(name: str) -> tuple[str, str]:
        rest, _, law = name.rpartition("+")
        return rest, law

    laws = [i for i, f in enumerate(order) if split(f[0])[1] in FORCE_LAWS
            and f[1] is not None]
    if len(laws) < 2:
        return order
    lead = order[laws[0]]
    rest = split(lead[0])[0]
    rng = np.random.default_rng(4243)
    group = [laws[0]]
    for i in laws[1:]:
        if split(order[i][0])[0] != rest:
            continue
        _, upper = part_score(order[i][1], lead[1], counts, held, rng, opt.bootstrap,
                              opt.confidence)
        if upper >= 1.0:  # the best law is not significantly better than this one
            group.append(i)
    if len(group) < 2:
        return order

    def sse(f: tuple[str, np.ndarray | None, float]) -> float:
        return float(np.asarray(f[1])[held].sum())

    members = sorted((order[i] for i in group), key=sse)
    out = list(order)
    for i, f in zip(group, members, strict=True):
        out[i] = f
    if out[laws[0]][0] != lead[0] and log is not None:
        log(f"look-alike laws: {out[laws[0]][0]} ahead of {lead[0]} (held-out part scores "
            f"{out[laws[0]][2]:.3f} and {lead[2]:.3f}, not significantly apart; held-out "
            f"squared error {sse(out[laws[0]]):.4g} against {sse(lead):.4g})")
    return out


def _nest_limit(rich: str, simple: str) -> str:
    """The parameter limit in which ``rich`` becomes ``simple`` (the chain's ``nests``)."""
    from ..physics.effects.base import nested_effects

    a = next(n for n in rich.split("+") if n not in simple.split("+"))
    b = next(n for n in simple.split("+") if n not in rich.split("+"))
    chain, here = [], a
    while here != b:  # along the declared links towards b
        links = registry.get(here).nests
        here = next(n for n in links if n == b or b in nested_effects(n))
        chain.append(f"{links[here]} ({here})")
    return "; then ".join(chain)


def _nested_summary(ranking: list[dict[str, Any]], opt: DiagnoseOptions) -> str:
    """The summary's sentence on a leader that a richer law nests and the run cannot
    separate from it (:func:`prefer_nested`)."""
    if not ranking or not ranking[0].get("nested"):
        return ""
    lead, note = ranking[0], ranking[0]["nested"]
    return (f"; {lead['effect']} is nested in {note['nested_in']} ({note['limit']}), which "
            f"is not significantly better on held-out data (it leaves "
            f"{100 * note['part_score']:.0f} % of {lead['effect']}'s typical held-out error, "
            f"<= {100 * note['part_score_upper']:.0f} % at {100 * opt.confidence:.0f} %): the "
            "simpler "
            "law is named, the richer is a look-alike this run cannot separate from it "
            "(`hydrig diagnose --advise` proposes a test run that separates them)")


def lookalikes(ranking: list[dict[str, Any]], opt: DiagnoseOptions) -> list[dict[str, Any]]:
    """The runners-up the run cannot tell from the leader: a held-out part score within
    ``lookalike_margin`` of the leader's, and fitted models that differ by less than the
    failure threshold or than 1.5 times what the better of the two leaves of the measurement
    (``identifiability.distance``; the structural mismatch is not white noise, so a
    difference no larger than it is no evidence for either). On a rig that moves at one speed
    per direction, Coulomb-like seal friction and LuGre or Stribeck friction are such.

    Each comes with what the run does say: the held-out samples where the two fitted models
    (both at their values fitted on the even blocks) differ by more than one noise floor
    (:func:`where_they_differ`), the squared error each leaves there, and which of the two
    they favour (``favours``, None within ``lookalike_margin``)."""
    from .identifiability import distance

    lead = ranking[0]
    if "part_score" not in lead:
        return []
    out_lead = _evaluate(lead["effect"], _values(lead))
    if out_lead is None:
        return []
    ev_lead = out_lead[3]
    target = ev_lead.target
    held_lead = _evaluate(lead["effect"], {**lead["params"], SHIFT: lead["command_shift_s"]})
    found = []
    for r in ranking[1:3]:
        margin = r.get("part_score", math.inf) / max(lead["part_score"], 1e-12) - 1.0
        if margin > opt.lookalike_margin:
            continue
        out = _evaluate(r["effect"], _values(r))
        if out is None:
            continue
        d = distance(target, ev_lead, out[3])
        if d < max(target.options.threshold, 1.5 * min(ev_lead.error(), out[3].error())):
            item = {"effect": r["effect"], "part_score_margin": round(max(margin, 0.0), 4),
                    "distance": round(d, 3)}
            if held_lead is not None and state._MASKS is not None:
                item.update(where_they_differ(held_lead[3], out[3], state._MASKS[1], lead["effect"],
                                              r["effect"], opt.lookalike_margin))
            found.append(item)
    return found


def _differ_note(item: dict[str, Any]) -> str:
    n = item.get("samples_where_they_differ")
    if not n:
        return ""
    fav = item.get("favours")
    return (f"; on the {n} held-out samples where they differ, "
            + (f"{fav} leaves less error" if fav else "neither leaves clearly less error"))


def where_they_differ(ev_a, ev_b, held: np.ndarray, name_a: str, name_b: str,
                      margin: float = 0.05) -> dict[str, Any]:
    """Two fitted models judged where they disagree: the held-out samples at which their
    outputs differ by more than one noise floor (sum over the signals of the squared
    difference in noise floors above 1), the squared error (noise floors squared) each
    leaves on them, and the name of the one with the smaller (None when they are within
    ``margin`` of each other, or when the models differ nowhere). Everywhere else the two are
    the same model, and the part score there only repeats the structural mismatch both
    leave; these samples are where a friction law's own signature (a breakaway, a
    velocity-proportional force at another speed) would show."""
    target = ev_a.target
    m = ev_a.mask() & ev_b.mask() & held
    diff = np.zeros(m.shape)
    sse_a = np.zeros(m.shape)
    sse_b = np.zeros(m.shape)
    for n in target.names:
        s = target.noise[n]
        diff += np.nan_to_num((ev_a.model[n] - ev_b.model[n]) / s) ** 2
        sse_a += np.nan_to_num(ev_a.residual[n] / s) ** 2
        sse_b += np.nan_to_num(ev_b.residual[n] / s) ** 2
    sel = m & (diff > 1.0)
    a, b = float(sse_a[sel].sum()), float(sse_b[sel].sum())
    favours = None
    if sel.any() and abs(a - b) > margin * max(min(a, b), 1e-12):
        favours = name_a if a < b else name_b
    grid = target.grid
    return {"samples_where_they_differ": int(sel.sum()),
            "times_where_they_differ_s": [round(float(grid[sel][0]), 3),
                                          round(float(grid[sel][-1]), 3)] if sel.any() else [],
            "held_out_sse_there": {name_a: round(a, 1), name_b: round(b, 1)},
            "favours": favours}
