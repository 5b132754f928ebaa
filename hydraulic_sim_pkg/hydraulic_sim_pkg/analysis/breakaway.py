"""A static friction level from the ringing its breakaway excites at the motion onsets
(the pointwise fit cannot place it: the ringing's phase is the line model's).

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..physics.effects import registry
from . import state
from .candidate import EXCESS
from .evaluation import _evaluate
from .significance import part_score
from .state import _bin_sse

if TYPE_CHECKING:
    from .evaluation import _Sims
    from .fitting import _Fit


ONSET_WINDOW = 0.05  # s after a motion onset: the ringing a breakaway excites


def _onsets(ev, rest: float = 0.05, still: float = 1e-4) -> list[float]:
    """Times (on the grid's axis) at which the model's rod starts to move after resting for
    at least ``rest`` seconds (``|v| < still``): where a static friction shows."""
    res = ev.result
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if cyl is None or f"{cyl}.v" not in res.signals:
        return []
    t = res.t + ev.offset
    moving = np.abs(np.asarray(res.signals[f"{cyl}.v"])) >= still
    out, since = [], t[0] if t.size else 0.0
    for i in range(1, t.size):
        if moving[i] and not moving[i - 1]:
            if t[i] - since >= rest:
                out.append(float(t[i]))
        elif not moving[i] and moving[i - 1]:
            since = t[i]
    return out


def _ringing(ev, onsets: list[float], observed: bool = False) -> np.ndarray:
    """Energy of the ringing after each motion onset: RMS over ``ONSET_WINDOW`` of each
    pressure signal less its 10 ms moving mean (the oil column's mode, ~140 Hz on the
    identification rig), of the model (or of the measurement), onsets x signals [Pa]."""
    target = ev.target
    g = target.grid
    n = max(2, round(0.01 * target.options.rate))
    names = [k for k in target.names if target.measured.signals[k].unit == "Pa"]
    out = np.zeros((len(onsets), len(names)))
    for j, name in enumerate(names):
        y = np.asarray(target.observed[name] if observed else ev.model[name], dtype=float)
        fill = float(np.nanmedian(y)) if np.isfinite(y).any() else 0.0
        y = np.where(np.isfinite(y), y, fill)
        high = y - np.convolve(y, np.ones(n) / n, mode="same")
        for i, t0 in enumerate(onsets):
            sel = (g >= t0 - 0.1 * ONSET_WINDOW) & (g < t0 + ONSET_WINDOW)
            out[i, j] = float(np.sqrt(np.mean(high[sel] ** 2))) if sel.any() else 0.0
    return out


def _onset_task(args: tuple[str | None, dict[str, float], list[float]]):
    """:func:`_sim_task`, and the model's ringing after the given onsets."""
    t0 = time.process_time()
    out = _evaluate(args[0], args[1])
    if out is None:
        return None
    r, e_fit, e_held, ev = out
    return ((r, e_fit, e_held, ev.error(), time.process_time() - t0, _bin_sse(ev)),
            _ringing(ev, args[2]))


def _breakaway_points(ctx: tuple, points_u: list[float]) -> list[tuple]:
    """:func:`fit_breakaway`'s simulations at ``points_u`` of its knob: (u, ringing misfit,
    simulation output, ringing) of those the pointwise fit does not reject."""
    f, sims, best, k, onsets, measured, ref_bins, blocks, rng = ctx
    counts = state._PARTS[1]
    pts = [{**best, k.name: k.from_u(float(u))} for u in points_u]
    tasks = [(f.cand.effect, p, onsets) for p in pts]
    sims.count += len(tasks)
    outs = (list(sims.pool.map(_onset_task, tasks)) if sims.pool is not None
            else [_onset_task(t) for t in tasks])
    f.record(pts, [o[0] if o is not None else None for o in outs])
    rows = []
    for u, o in zip(points_u, outs, strict=True):
        if o is None or o[0][5] is None:
            continue
        if ref_bins is not None:  # rejected when the best is clearly better: it leaves
            # less than 1 - lookalike_margin of this point's error, with confidence (a
            # breakaway's other phase costs a little in every later bin too: significant
            # on thousands of samples, yet far below what tells two fits apart)
            _, upper = part_score(o[0][5], ref_bins, counts, blocks, rng, f.opt.bootstrap,
                                  f.opt.confidence)
            if upper < 1.0 - f.opt.lookalike_margin:
                continue
        rows.append((float(u), float(np.sum((o[1] - measured) ** 2)), o[0], o[1]))
    return rows


def fit_breakaway(f: _Fit, sims: _Sims, log=None) -> None:
    """A static friction level from the ringing it excites (``Effect.breakaway_params``).

    When the rod breaks away, the friction force drops from its static to its sliding
    level within a fraction of the oil column's period, and the column rings; the energy
    of that ringing grows with the drop (``F_s - F_c``). Its waveform's phase and
    frequency are the line model's (lumped hoses, distributed lines, TLM), so point by
    point a model with the true drop but another phase fits no better than one with no
    drop at all: the pointwise fit leaves ``F_s`` anywhere from ``F_c`` to a threshold
    (on independent data with F_s = 1170 N the fit error moves by 0.06 % over 357-1100 N
    and lands on a bound). Among the values of a scan from the sliding level to the
    knob's top that the pointwise fit does not reject (the best point does not leave less
    than ``1 - lookalike_margin`` of their per-bin error on the fitted blocks with
    confidence: :func:`part_score`, block bootstrap; values the fit cannot tell from its
    best), this takes the one whose ringing energy after the model's motion
    onsets matches the measured one best (least squares over onsets and pressure signals),
    with a parabola's vertex through it and its neighbours. Nothing changes when the model
    never starts from rest, when fewer than two points are admissible, or when the level
    moves no ringing by a noise floor (the run does not carry it). The onsets of all blocks
    are used (a run has one or two): one scalar per onset, which the held-out ranking,
    point by point, does not reward. The Stribeck velocity trades against the level (the
    drop's speed sets the ringing too) and stays as the pointwise fit leaves it."""
    if state._PARTS is None or "params" not in f.best:
        return
    knobs = []
    for k in f.cand.knobs:
        name, _, param = k.name.rpartition(":")
        excess = param.endswith(EXCESS)  # fitted as the excess over coulomb_force
        param = param[: -len(EXCESS)] if excess else param
        if param in registry.get(name or f.cand.effect).breakaway_params:
            knobs.append((k, None if excess else (name + ":" if name else "") +
                          "coulomb_force", (name + ":" if name else "") + param))
    if not knobs:
        return
    best = dict(f.best["params"])
    out = _evaluate(f.cand.effect, best)
    if out is None:
        return
    onsets = _onsets(out[3])
    if not onsets:
        return
    measured = _ringing(out[3], onsets, observed=True)
    _, _, fit_blocks, held = state._PARTS
    blocks = fit_blocks if f.objective == "fit" else np.sort(np.r_[fit_blocks, held], axis=0)
    ref_bins = f.best.get("bins")
    rng = np.random.default_rng(777)
    for k, coulomb, param in knobs:
        lo = k.lo if coulomb is None else min(max(k.lo, float(best.get(coulomb, k.lo))), k.hi)
        us = list(np.linspace(k.to_u(lo), k.to_u(k.hi), f.opt.scan))
        ctx = (f, sims, best, k, onsets, measured, ref_bins, blocks, rng)
        rows = _breakaway_points(ctx, us)
        if len(rows) < 2:
            continue
        rows.sort(key=lambda row: row[0])
        energies = np.array([row[3] for row in rows])
        floor = np.array([state._TARGET.noise[n] for n in state._TARGET.names
                          if state._TARGET.measured.signals[n].unit == "Pa"])
        if not np.any(np.ptp(energies, axis=0) > floor):  # F_s moves no ringing by a noise
            if log is not None:  # floor: the run does not carry it (LuGre's bristles take
                log(f"breakaway {f.cand.effect:26s} {k.name}: the ringing does not tell it")
            continue  # up the drop on the identification rig)
        i = min(range(len(rows)), key=lambda j: rows[j][1])
        if 0 < i < len(rows) - 1:  # the vertex of J's parabola through its best three
            (u1, j1, *_), (u2, j2, *_), (u3, j3, *_) = rows[i - 1: i + 2]
            den = (u1 - u2) * (u1 - u3) * (u2 - u3)
            a = (u3 * (j2 - j1) + u2 * (j1 - j3) + u1 * (j3 - j2)) / den if den else 0.0
            b = (u3 * u3 * (j1 - j2) + u2 * u2 * (j3 - j1) + u1 * u1 * (j2 - j3)) / den \
                if den else 0.0
            if a > 0.0 and u1 < -b / (2.0 * a) < u3:
                rows = sorted(rows + _breakaway_points(ctx, [-b / (2.0 * a)]),
                              key=lambda row: row[0])
        u, J, o, _ = min(rows, key=lambda row: row[1])
        _, e_fit, e_held, e_all, _, bins = o
        value = k.from_u(u)
        best = {**best, k.name: value}
        f.best = {"params": dict(best), "error_fit": e_all if f.objective == "all" else e_fit,
                  "error_after": e_held, "error_all": e_all, "bins": bins,
                  "breakaway": {"param": param, "from": "ringing energy after "
                                f"{len(onsets)} motion onset(s)",
                                "ringing_rms_measured_bar": np.round(measured / 1e5, 3).tolist(),
                                "misfit_bar2": round(J / 1e10, 4),
                                "knob": k.name, "admissible_range": [round(k.from_u(rows[0][0]), 4),
                                                     round(k.from_u(rows[-1][0]), 4)]}}
        if log is not None:
            log(f"breakaway {f.cand.effect:26s} {k.name} {value:.4g} from the ringing after "
                f"{len(onsets)} onset(s) ({len(rows)} admissible values)")
