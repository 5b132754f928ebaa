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

from .compare import Evaluation, smooth

PRESSURE, POSITION = "cylinder/port_a", "cylinder/position"


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Start and stop indices of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return list(zip(edges[0::2], edges[1::2], strict=True))


def pressure_steps(ev: Evaluation, hold: float = 0.1, floors: float = 25.0,
                   level: float = 0.5e5) -> list[tuple[float, float]]:
    """Where, during the first extension, the measured pressure at port A rises above the
    model's and stays there: ``(t, x)`` of each upward step of the residual (measured minus
    model, smoothed over 20 ms) by more than ``floors`` noise floors and ``level`` Pa,
    held for ``hold`` s, with the measured rod position ``x`` there. The residual's level
    before the motion (at rest the coupling does not act) is the reference of the first
    step; each later step is taken against the level the one before settled at."""
    tg = ev.target
    if PRESSURE not in tg.names or POSITION not in tg.names:
        return []
    rate = tg.options.rate
    x = tg.observed[POSITION]
    r = ev.residual[PRESSURE]
    if not (np.isfinite(x).any() and np.isfinite(r).any()):
        return []
    x = np.where(np.isfinite(x), x, np.nan)
    xs = smooth(np.nan_to_num(x, nan=float(np.nanmedian(x))), max(1, int(0.05 * rate)))
    v = np.gradient(xs) * rate
    vmax = float(np.nanmax(v))
    if not vmax > 0.0:
        return []
    moving = _runs(v > 0.1 * vmax)
    if not moving:
        return []
    i0, i1 = max(moving, key=lambda ab: ab[1] - ab[0])  # the extension
    rs = smooth(np.nan_to_num(r), max(1, int(0.02 * rate)))
    before = rs[max(0, i0 - int(0.1 * rate)): i0]
    ref = float(np.median(before)) if before.size else 0.0
    thr = max(floors * tg.noise[PRESSURE], level)
    n_hold = max(1, int(hold * rate))
    out: list[tuple[float, float]] = []
    i = i0
    while i < i1:
        above = rs[i:i1] - ref > thr
        runs = [(a, b) for a, b in _runs(above) if b - a >= n_hold]
        if not runs:
            break
        a, b = runs[0]
        j = i + a
        out.append((float(tg.grid[j]), float(x[j]) if np.isfinite(x[j]) else float(xs[j])))
        ref = float(np.median(rs[i + b - n_hold: i + b]))  # the level this step settled at
        i = i + b
    return out


def telescopic_coupling(ev: Evaluation) -> list[dict[str, float]]:
    """The contact position: where the measured rod was when the first sustained pressure
    step of the extension began (the threshold crossing lags the contact by the rise of
    the telescopic chamber's pressure, a few millimetres; the refinement closes that)."""
    steps = pressure_steps(ev)
    if not steps:
        return []
    x = max(steps[0][1], 0.0)
    return [{"contact_position": x}]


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
