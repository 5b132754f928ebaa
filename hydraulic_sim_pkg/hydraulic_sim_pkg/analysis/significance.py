"""The tests of the selection: masks of the line transients and end stops, the part score
(geometric mean over the run's parts of the squared error left), block-bootstrap gains,
consistency of a value across parts, evidence of effects that act in a few windows.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .candidate import DiagnoseOptions


def event_mask(ev, labels: np.ndarray, window: float) -> np.ndarray:
    """Grid points within ``window`` seconds after a valve switching (a change of the
    model's command) or an end stop (the rod arriving at either end, in the model or in the
    measurement): where the hoses'
    water hammer and the valve's transients live, and where a lumped or lossless line model
    differs most from a real rig (the structural mismatch that no effect should absorb)."""
    g = ev.target.grid
    res = ev.result
    t = res.t + ev.offset
    times: list[float] = []
    u = next((res.signals[k] for k in res.signals if k.endswith(".u")), None)
    if u is not None:
        times += [float(t[i + 1]) for i in np.flatnonzero(np.abs(np.diff(u)) > 1e-9)]
    for i in np.flatnonzero(np.diff((labels == "end of stroke").astype(int)) > 0):
        times.append(float(g[i + 1]))
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if cyl is not None:  # back at the bottom after a retraction
        x = res.signals[f"{cyl}.x"]
        low = (x <= 1e-3).astype(int)
        times += [float(t[i + 1]) for i in np.flatnonzero(np.diff(low) > 0)]
    for name in ev.target.names:  # the measured arrivals too: a rod that arrives earlier or
        if ev.target.measured.signals[name].unit != "m":  # later than the model's rings
            continue  # where the model's does not
        x = np.nan_to_num(ev.target.observed[name], nan=np.nanmedian(ev.target.observed[name]))
        for at_end in (x <= x.min() + 1e-3, x >= x.max() - 1e-3):
            times += [float(g[i + 1]) for i in np.flatnonzero(np.diff(at_end.astype(int)) > 0)]
    out = np.zeros(g.shape, bool)
    for t0 in times:
        out |= (g >= t0) & (g < t0 + window)
    return out


def stop_mask(ev, window: float, drop: float = 0.5, within: float = 0.02,
              moving: float = 0.1) -> np.ndarray:
    """Grid points within ``window`` seconds after the model's rod is stopped mid-stroke:
    its speed falls by more than ``drop`` of itself within ``within`` seconds, from above
    ``moving`` of the run's top speed, away from the ends. A mechanical stop such as a
    telescopic stage engaging (the coupling's force steps by the area ratio,
    ``effects.telescopic_coupling``) decelerates the rod as an end stop does, and the hoses
    ring after it as they do after an end stop: the same structural mismatch of line
    models (a lossless line's water hammer drives the meter-out port to the vapour pressure
    where a lumped hose's falls by a bar). Only the model that carries the stop's cause
    knows where it is, so this is for the final model of a diagnosis, not the baseline."""
    g = ev.target.grid
    res = ev.result
    out = np.zeros(g.shape, bool)
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if cyl is None or f"{cyl}.v" not in res.signals:
        return out
    t = res.t + ev.offset
    v, x = np.asarray(res.signals[f"{cyl}.v"]), np.asarray(res.signals[f"{cyl}.x"])
    top = float(np.max(np.abs(v))) if v.size else 0.0
    if top <= 0.0 or t.size < 3:
        return out
    stroke = float(np.max(x))
    lag = max(1, round(within / max(float(np.median(np.diff(t))), 1e-9)))
    ahead = np.minimum(np.arange(v.size) + lag, v.size - 1)
    # the least speed over the next ``within`` seconds (a running minimum of |v|)
    low = np.abs(v).copy()
    for k in range(1, lag + 1):
        low = np.minimum(low, np.abs(v[np.minimum(np.arange(v.size) + k, v.size - 1)]))
    hit = (np.abs(v) > moving * top) & (low < (1.0 - drop) * np.abs(v)) \
        & (x > 1e-3) & (x < stroke - 1e-3) & (np.abs(x[ahead]) < stroke - 1e-3)
    starts = np.flatnonzero(np.diff(hit.astype(int)) > 0) + 1
    if hit.size and hit[0]:
        starts = np.r_[0, starts]
    for i in starts:
        out |= (g >= t[i]) & (g < t[i] + window)
    return out


def part_score(base: np.ndarray, cand: np.ndarray, counts: np.ndarray, held: np.ndarray,
               rng: np.random.Generator | None = None, n_boot: int = 0,
               confidence: float = 0.95) -> tuple[float, float]:
    """How much of each part's error ``cand`` leaves, every part of the run counted alike.

    Parts are the held-out blocks, each split into its line transients and the rest (bins);
    a bin's ratio is ``(SSE_cand + n) / (SSE_base + n)`` (``n`` its samples: one noise floor
    squared each, so a bin already at the noise counts for nothing either way); the score
    is their geometric mean over the parts with error to explain. A residual the model's
    form leaves in a few transients (water hammer that no effect removes) then cannot
    outvote an effect that removes the error from every other part of the run, as it does
    in the plain sum of squares. Returns the
    score and its upper confidence bound (block bootstrap, blocks drawn with replacement).
    """
    # parts with samples and with error to explain (a part already within ~1.4 noise floors,
    # before the pump starts, say, has nothing to tell about any effect)
    ok = (counts[held] >= 20) & (base[held] > 2.0 * counts[held])  # (blocks, 2)
    c, b, n = cand[held], base[held], counts[held]
    logr = np.zeros(ok.shape)
    logr[ok] = np.log((c[ok] + n[ok]) / (b[ok] + n[ok]))
    per_block, n_per_block = logr.sum(axis=1), ok.sum(axis=1)
    if n_per_block.sum() == 0:
        return 1.0, 1.0
    score = float(np.exp(per_block.sum() / n_per_block.sum()))
    if rng is None or n_boot <= 0:
        return score, score
    idx = rng.integers(0, per_block.size, (n_boot, per_block.size))
    boot = np.exp(per_block[idx].sum(axis=1) / np.maximum(n_per_block[idx].sum(axis=1), 1))
    return score, float(np.quantile(boot, confidence))


def gain(base: np.ndarray, cand: np.ndarray, blocks: np.ndarray, rng: np.random.Generator,
         n_boot: int, confidence: float) -> tuple[float, float]:
    """Share of the squared error that ``cand`` removes from ``base`` over ``blocks`` (bin
    sums, pairs of bins per block), and its lower confidence bound from a block bootstrap
    (blocks drawn with replacement: the residual is correlated within a block, not across)."""
    b = base[blocks].sum(axis=1)
    c = cand[blocks].sum(axis=1)
    total = float(b.sum())
    if total <= 0.0 or b.size == 0:
        return 0.0, 0.0
    g = 1.0 - float(c.sum()) / total
    idx = rng.integers(0, b.size, (n_boot, b.size))
    boot = 1.0 - c[idx].sum(axis=1) / np.maximum(b[idx].sum(axis=1), 1e-300)
    return g, float(np.quantile(boot, 1.0 - confidence))


def consistency(history: list[tuple[dict[str, float], np.ndarray]], tolerance: float
                ) -> dict[str, Any]:
    """Do the line transients and the rest of the run ask for the same parameter values?

    Of all the points a fit simulated, the best for the samples outside the line transients
    and the best for those inside are each judged by the other part: a physical effect has
    one value that serves both (or one part does not care); a candidate that absorbs a
    mismatch of the model's form (a softer fluid standing in for a lossy hose) is pulled to
    another value by the transients than by the rest, and the rest is made worse by the
    transients' choice. ``consistent`` is False when either part's error at the other's
    best exceeds its own best by more than ``tolerance`` (relative) plus one noise floor
    squared per 100 samples."""
    if len(history) < 3:
        return {"consistent": True, "note": "too few points to tell"}
    sse = np.array([b for _, b in history])
    out_sse, in_sse = sse[:, 0::2].sum(axis=1), sse[:, 1::2].sum(axis=1)
    i_out, i_in = int(np.argmin(out_sse)), int(np.argmin(in_sse))
    slack = 0.01 * sse.shape[1]

    def worse(part: np.ndarray, at: int, own: int) -> float:
        return float(part[at] / max(part[own] * (1.0 + tolerance) + slack, 1e-300))

    w_out, w_in = worse(out_sse, i_in, i_out), worse(in_sse, i_out, i_in)
    return {"consistent": bool(w_out <= 1.0 and w_in <= 1.0),
            "best_outside": {k: float(f"{v:.4g}") for k, v in history[i_out][0].items()},
            "best_inside": {k: float(f"{v:.4g}") for k, v in history[i_in][0].items()},
            "outside_at_inside_best": round(w_out * (1.0 + tolerance), 3),
            "inside_at_outside_best": round(w_in * (1.0 + tolerance), 3)}


def localized_evidence(current: np.ndarray, cand: np.ndarray, change: np.ndarray,
                       counts: np.ndarray, fit_blocks: np.ndarray, held_blocks: np.ndarray,
                       opt: DiagnoseOptions) -> dict[str, Any]:
    """Significance for an effect that acts in a few windows only (an end cushion in the
    last centimetres of each stroke): tested where it acts, not across every block.

    The block bootstrap of :func:`gain` asks whether the typical block loses error; an
    effect whose physics touches one or two blocks of the run fails it however well it fits
    (a cushion's damping fitted to 1 %, 0.97 of the squared error removed, lower bound 0.06:
    most resamplings leave its one held-out block out). Here the same fit is judged on its
    *footprint*: the bins (block x in/out of the line transients) where the fitted effect
    moves the model, ``change`` (its squared change of the model's outputs, noise floors,
    summed per bin) above one noise floor per sample. With ``d`` the change and ``r`` what
    the current model leaves, a bin's squared error falls by ``2 r.d - d.d``: by ``d.d``
    when the change is what the data lack (``r = d + noise``), by ``-d.d`` when it is
    unrelated to them (noise, or a mismatch of another shape), with a spread of ``2 |d|``
    noise floors for white noise. Held:

    - ``predicts``: on the footprint's *held-out* bins (the fit never saw them) the error
      falls by at least ``localized_predict`` of ``d.d`` (the fitted change is, to that
      share, the residual there), and this is significant against the noise floor
      (``z = (dSSE + d.d) / (2 |d|)`` above the ``confidence`` quantile of N(0, 1));
    - ``removes``: it takes at least ``localized_removes`` of the error above the noise
      floor off those bins (the fitted effect is most of what is wrong where it acts; the
      rest there is the model's form, such as the line transients at an end stop);
    - ``local``: the footprint's bins hold at most ``localized_footprint`` of the run's
      samples (an effect that acts nearly everywhere is judged by the block bootstrap, a
      stronger test there; counted in samples, not bins: a transient's bin is a fraction
      of a block, and a share of the bins with error would depend on how much mismatch the
      rest of the run carries: the cushion's 12 bins on lumped data, seed 4, are 57 % of
      those with error and 52 % of those with samples);
    - ``repeats``: the footprint lies in fitted blocks too (the value was set on other
      windows of the same signature than those it is judged on);
    - ``nowhere_worse``: no bin of the footprint, fitted or held-out, in the transients or
      outside them, gets worse by more than ``consistency_tolerance`` (plus one noise floor
      squared per 100 samples): one physical value serves every window it acts in; a fit
      that helps one window at the cost of another is compensation.

    Outside the footprint the model is unchanged (within the noise) by construction."""
    from statistics import NormalDist

    foot = change > counts
    fit_bins, held_bins = fit_blocks.ravel(), held_blocks.ravel()
    h = held_bins[foot[held_bins]]
    f = fit_bins[foot[fit_bins]]
    d_sse = current - cand
    dd = float(change[h].sum())
    drop = float(d_sse[h].sum())
    excess = float((current[h] - counts[h]).clip(min=0.0).sum())
    z = (drop + dd) / (2.0 * math.sqrt(dd)) if dd > 0.0 else 0.0
    rho = drop / dd if dd > 0.0 else 0.0
    share = drop / excess if excess > 0.0 else 0.0
    allowed = current * (1.0 + opt.consistency_tolerance) + 0.01 * counts
    worse = np.flatnonzero(foot & (cand > allowed))
    out = {"footprint_bins": int(foot.sum()), "held_out_bins": int(h.size),
           "fitted_bins": int(f.size), "held_out_change": round(dd, 1),
           "held_out_drop": round(drop, 1), "predicted_share": round(rho, 4),
           "z": round(z, 2), "removed_share": round(share, 4),
           "worse_bins": [int(b) for b in worse]}
    out["predicts"] = bool(h.size and rho >= opt.localized_predict
                           and z >= NormalDist().inv_cdf(opt.confidence))
    out["removes"] = bool(h.size and share >= opt.localized_removes)
    # the share of the run's samples in the footprint's bins (its time, not its bins: a
    # transient bin holds a fraction of a block's samples)
    out["footprint_share"] = round(float(counts[foot].sum()) / max(float(counts.sum()), 1.0),
                                   3)
    out["local"] = bool(out["footprint_share"] <= opt.localized_footprint)
    out["repeats"] = bool(f.size)
    out["nowhere_worse"] = not worse.size
    out["holds"] = bool(out["predicts"] and out["removes"] and out["local"]
                        and out["repeats"] and out["nowhere_worse"])
    return out


def outside_honoured(res: dict[str, Any], tolerance: float) -> bool:
    """Is the fit's value the one the samples outside the line transients ask for? Its
    error there is within ``tolerance`` (relative, plus one noise floor squared per 100
    samples) of the least error there of any point the fit simulated. A localized effect
    whose windows hold line transients (an end cushion: the end stops) is pulled by them
    to another value where the line model's form is wrong (the transients' best damping
    52.5e3 against 65.8e3 outside, 65.5e3 hidden): :func:`consistency` then fails although
    the fit follows the part of the run where the model's form is good. A compensation is
    set by the transients, and the rest of the run pays for it."""
    history = res.get("history") or []
    if res.get("bins") is None or len(history) < 3:
        return True
    out_sse = np.array([b[0::2].sum() for _, b in history])
    at_fit = float(np.asarray(res["bins"])[0::2].sum())
    slack = 0.01 * np.asarray(res["bins"]).size
    return bool(at_fit <= float(out_sse.min()) * (1.0 + tolerance) + slack)


def split_halves(res: dict[str, Any], current: np.ndarray, fit_blocks: np.ndarray,
                 held_blocks: np.ndarray, rng: np.random.Generator, n_boot: int,
                 confidence: float, tolerance: float) -> dict[str, Any]:
    """Do the two halves of the run (the fitted blocks and the held-out ones) ask for the
    fit's value, and does the held-out half, which the fit never saw, lose error with
    confidence? The tests of a later effect beside the part score, whose bound a true
    second effect and a compensation both come near (:func:`.selection._held_split`).

    - ``held_gain``, ``held_gain_lower``: the share of the held-out blocks' squared error
      the fit removes from ``current`` (what the selection leaves) and its lower bound
      (block bootstrap over the held-out blocks alone, :func:`gain`);
    - ``held_share``: of all points the fit simulated (``res["history"]``, per-bin errors
      of the whole run), the most any removes from the held-out blocks' error, and the
      share of that the fitted point removes; ``held_honoured`` when it is at least
      ``1 - tolerance``. A physical effect has one value for the whole run, so the half
      that did not set it is served by it too; a fit that absorbs the model's form in the
      fitted blocks' transients (each half holds other valve switchings and end stops) is
      set by their particulars, and the other half asks for another value. (A share of
      what can be removed, not of the held-out error: the transients that no value
      changes would hide a drift in the sum.)"""
    hist = res.get("history") or []
    h = held_blocks.ravel()
    g = gain(current, res["bins"], held_blocks, rng, n_boot, confidence)
    out: dict[str, Any] = {"held_gain": round(g[0], 4), "held_gain_lower": round(g[1], 4),
                           "held_honoured": True}
    if len(hist) < 3:
        return out
    held = np.array([b[h].sum() for _, b in hist])
    before = float(current[h].sum())
    i_held = int(np.argmin(held))
    most = before - float(held[i_held])
    at_fit = before - float(np.asarray(res["bins"])[h].sum())
    out["held_best"] = {k: float(f"{v:.4g}") for k, v in hist[i_held][0].items()}
    if most <= 0.0:
        return out
    out["held_share"] = round(at_fit / most, 4)
    out["held_honoured"] = bool(at_fit >= (1.0 - tolerance) * most)
    return out


def lowering(trial: list[dict[str, Any]], current_bins: np.ndarray, all_blocks: np.ndarray
             ) -> list[dict[str, Any]]:
    """The fits of a later selection round (best first) that lower the whole run's squared
    error below what the current selection leaves (``current_bins`` summed over
    ``all_blocks``): only these can pass the step's test, whose gain must be positive. The
    screening orders by held-out part score, which can put first a joint fit that raises
    the error (lumped data, a sensor gain under a lag: "+oil_temperature", part score 0.72,
    error 103 -> 138 noise floors, and "+external_leakage" were the two tested; the rest
    never were)."""
    total = float(current_bins[all_blocks].sum())
    return [r for r in trial if r.get("bins") is not None
            and float(np.asarray(r["bins"])[all_blocks].sum()) < total]


def first_round(ranked: list[dict[str, Any]], base_bins: np.ndarray, all_blocks: np.ndarray
                ) -> list[dict[str, Any]]:
    """The fits the first selection round tests: the ranking's (``ranked``, best first) best
    two that lower the whole run's squared error (:func:`lowering`), as the later rounds
    test theirs; when none does, its first two (nothing can pass then, and the selection
    looks for a pair whose effects mask each other).

    Only a fit that lowers the run's error can pass the step (its gain must be positive).
    The ranking is by what a fit leaves of the typical part, and a candidate that acts on
    the whole run can lower that while it raises the transients' error by more than it
    takes off the rest, as a compensation does: on lumped data (seed 8) the first two,
    oil temperature and an external leak, raised the run's error by 79 % and 10 %, and
    the hidden 6.5 ms sensor lag, 3rd, which lowered it, was never tested."""
    return lowering(ranked, base_bins, all_blocks)[:2] or ranked[:2]
