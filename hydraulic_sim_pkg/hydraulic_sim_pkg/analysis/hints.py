"""Starting points for the diagnosis' global stage, read off the baseline's residual.

Some effects leave a signature whose *place* in the run says one of their parameters
directly, where the fit's objective is narrow and multimodal in it: the telescopic
coupling's push starts at the rod position ``contact_position``, and there the pressure at
port A steps up and stays up (``TelescopicCoupling.signature``: "pressure steps at fixed
stroke positions"). Its error is V-shaped within a few millimetres of the true contact and
stays high elsewhere, with other minima where a wrong return conductance and a wrong contact
trade (a Latin hypercube of 18 points over three decades of contact and two of
conductance found a contact of 141 mm and 1.6e-8 for 25.9 mm and 7.8e-8 on the lumped
generator's seed 3). A hint is a partial parameter point; the global stage adds it, with
each other parameter scanned across its range (``diagnose._Fit.scan_points``), beside its
Latin hypercube: a hint can only add points, never remove any.

Each hint function takes the baseline :class:`~.compare.Evaluation` and returns a list of
``{param: value}`` (empty when the signature is not there).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..physics.effects import registry
from .compare import Evaluation, smooth

PRESSURE, POSITION = "cylinder/port_a", "cylinder/position"


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Start and stop indices of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return list(zip(edges[0::2], edges[1::2], strict=True))


def pressure_steps(ev: Evaluation, hold: float = 0.1, floors: float = 25.0,
                   level: float = 1.0e5, rise: float = 0.05) -> list[tuple[float, float]]:
    """Where, during the extension, the measured pressure at port A steps up against the
    model's and stays up: ``(t, x)`` of each step, with the measured rod position ``x``.

    On the residual (measured minus model, smoothed over 20 ms) a step is a rise to more
    than ``thr`` (``floors`` noise floors, at least ``level`` Pa) above the highest the
    residual was in the ``hold`` s before, within ``rise`` s, three
    times what it rose in the ``rise`` s before (a stage's pressure goes on rising over the
    telescopic chamber's time constant after its step), that has not fallen back: its
    level from ``hold`` to twice ``hold`` after the step is still ``thr`` above the highest
    the residual was in the ``hold`` s before (the lumped generator's valve opening dips it
    by 1.3 bar for 50 ms, and the rise out of the dip is none). A steady pressure loss the
    model lacks (a hose's wall friction: +0.6 bar from the start of the motion on the
    distributed-line generator) rises at the motion's start but settles below that, and
    is no step."""
    tg = ev.target
    if PRESSURE not in tg.names or POSITION not in tg.names:
        return []
    rate = tg.options.rate
    x = tg.observed[POSITION]
    r = ev.residual[PRESSURE]
    if not (np.isfinite(x).any() and np.isfinite(r).any()):
        return []
    xs = smooth(np.nan_to_num(x, nan=float(np.nanmedian(x))), max(1, int(0.05 * rate)))
    v = np.gradient(xs) * rate
    vmax = float(np.nanmax(v))
    if not vmax > 0.0:
        return []
    moving = _runs(v > 0.1 * vmax)
    if not moving:
        return []
    i0, i1 = max(moving, key=lambda ab: ab[1] - ab[0])  # the extension
    i0 = max(i0 - int(0.1 * rate), 0)  # (the push may start with the motion)
    rs = smooth(np.nan_to_num(r), max(1, int(0.02 * rate)))
    thr = max(floors * tg.noise[PRESSURE], level)
    n_hold, n_rise = max(1, int(hold * rate)), max(1, int(rise * rate))
    out: list[tuple[float, float]] = []
    j = i0
    while j < i1 - 2 * n_hold:
        d = rs[j + n_rise] - rs[j]
        before = rs[j] - rs[max(j - n_rise, 0)]
        top = float(np.max(rs[max(j - n_hold, 0): j + 1]))  # (not from the bottom of a dip)
        if rs[j + n_rise] - top > thr and d > 3.0 * max(before, 0.1 * thr) and \
                float(np.median(rs[j + n_hold: j + 2 * n_hold])) - top > thr:
            # where it leaves the rise it had before (a stage's pressure still rising)
            trend = rs[j] + max(before, 0.0) / n_rise * np.arange(n_rise + 1)
            k = j + int(np.argmax(rs[j: j + n_rise + 1] - np.maximum(trend, top) > 0.1 * thr))
            out.append((float(tg.grid[k]),
                        float(x[k]) if np.isfinite(x[k]) else float(xs[k])))
            j = k + 2 * n_rise  # past the step's own rise
            continue
        j += 1
    return out


def telescopic_coupling(ev: Evaluation) -> list[dict[str, float]]:
    """The contact position: where the measured rod was when the first sustained pressure
    step of the extension began (the threshold crossing lags the contact by the rise of
    the telescopic chamber's pressure, a few millimetres; the refinement closes that); and
    the strokes of the stages pushed in first (smallest area first): the travel between
    that step and the next ones (used when the geometry is marked unknown; an element
    index is that of the config entry's ``stage_areas``)."""
    steps = pressure_steps(ev)
    if not steps:
        return []
    xs = [max(x, 0.0) for _, x in steps]
    hint = {"contact_position": xs[0]}
    entry = (ev.target.config.get("effects") or {}).get("telescopic_coupling") or {}
    areas = entry.get("stage_areas") or registry.get("telescopic_coupling").Params.specs()[
        "stage_areas"][1]
    order = sorted(range(len(areas)), key=lambda i: float(areas[i]))  # pushed in first
    for i, a, b in zip(order[:-1], xs, xs[1:], strict=False):
        if b > a:
            hint[f"stage_strokes[{i}]"] = b - a
    return [hint]


HINTS: dict[str, Callable[[Evaluation], list[dict[str, float]]]] = {
    "telescopic_coupling": telescopic_coupling,
}


def scan_hints(effect: str, ev: Evaluation) -> list[dict[str, float]]:
    """The hints for ``effect`` from the baseline evaluation ``ev`` (none for most)."""
    fn = HINTS.get(effect)
    if fn is None:
        return []
    try:
        return fn(ev)
    except (ValueError, IndexError, KeyError):  # a record too short or without the signals
        return []
