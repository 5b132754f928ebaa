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
each other parameter scanned across its range (``fitting._Fit.scan_points``), beside its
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
                   level: float = 1.0e5, rise: float = 0.05, share: float = 0.25
                   ) -> list[tuple[float, float]]:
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
    is no step. Nor is a rise that makes less than ``share`` of the level it is followed by
    within ``rise``, or that falls back below 60 % of its peak within twice ``hold``: a
    stage's step
    makes most of its level within the chamber's time constant (tens of ms) and stays up
    while the rod pushes, while the hose friction's rise at the motion's start (1-1.5 bar,
    falling back to 0.6) is followed by a stage's step within ``hold`` when the contact lies
    a few mm into the stroke (the distributed-line generator's seed 4, contact 5.9 mm: read
    at 0.4 mm before these two tests)."""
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
        later = float(np.median(rs[j + n_hold: j + 2 * n_hold])) - top
        up = rs[j + n_rise] - top
        if up > thr and d > 3.0 * max(before, 0.1 * thr) and later > thr and \
                up > share * later and \
                float(np.min(rs[j + n_rise: j + 2 * n_hold])) - top > 0.6 * (
                    float(np.max(rs[j: j + n_rise + 1])) - top):
            # where it leaves the rise it had before (a stage's pressure still rising)
            trend = rs[j] + max(before, 0.0) / n_rise * np.arange(n_rise + 1)
            k = j + int(np.argmax(rs[j: j + n_rise + 1] - np.maximum(trend, top) > 0.1 * thr))
            out.append((float(tg.grid[k]),
                        float(x[k]) if np.isfinite(x[k]) else float(xs[k])))
            j = k + 2 * n_rise  # past the step's own rise
            continue
        j += 1
    return out


def _stage_area(force: float, v: float, k_r: float, p_back: float) -> float | None:
    """The area A of a stage pushed in at speed ``v`` against ``force`` through a return
    restriction ``k_r``: the steady push ``F = A (p_back + (A v / K_r)^2)`` solved for A
    (monotone in A; the seal force left out)."""
    if not (force > 0.0 and v > 0.0):
        return None
    roots = np.roots([v * v / (k_r * k_r), 0.0, p_back, -force])
    real = [float(z.real) for z in roots if abs(z.imag) < 1e-9 * abs(z) and z.real > 0.0]
    return min(real) if real else None


def _stage_areas(ev: Evaluation, steps: list[tuple[float, float]], k_r: float,
                 p_back: float) -> list[float]:
    """Each stage's area from the measured force and speed over the last fifth of its
    stretch (from its step to the next, or to the end of the extension; the chamber's
    pressure has about settled there): the force the coupling adds, ``p_A A_A - p_B A_B``
    against its level before the first step (friction and the rest cancel), and the
    steady push law (:func:`_stage_area`)."""
    tg = ev.target
    cyl = next((c for c in (tg.config.get("components") or {}).values()
                if (c or {}).get("type") == "cylinder"), None)
    if cyl is None or "cylinder/port_b" not in tg.names:
        return []
    a_a, a_b = float(cyl["area_a"]), float(cyl["area_b"])
    rate = tg.options.rate
    pa, pb, x = (tg.observed[n] for n in (PRESSURE, "cylinder/port_b", POSITION))
    force = pa * a_a - pb * a_b
    v = np.gradient(smooth(np.nan_to_num(x), max(1, int(0.05 * rate)))) * rate
    idx = [int(np.searchsorted(tg.grid, t)) for t, _ in steps]
    moving = np.flatnonzero(v > 0.1 * float(np.nanmax(v)))
    end = int(moving[moving > idx[-1]].max()) if (moving > idx[-1]).any() else idx[-1]
    i0 = idx[0]
    f0 = float(np.nanmedian(force[max(0, i0 - int(0.15 * rate)): max(1, i0 - int(0.02 * rate))]))
    out = []
    for a, b in zip(idx, [*idx[1:], end], strict=True):
        lo, hi = a + int(0.8 * (b - a)), b - int(0.02 * rate)
        if hi - lo < 5:
            break
        area = _stage_area(float(np.nanmedian(force[lo:hi])) - f0,
                           float(np.nanmedian(v[lo:hi])), k_r, p_back)
        if area is None:
            break
        out.append(area)
    return out


def telescopic_coupling(ev: Evaluation) -> list[dict[str, float]]:
    """The contact position: where the measured rod was when the first sustained pressure
    step of the extension began (the threshold crossing lags the contact by the rise of
    the telescopic chamber's pressure, a few millimetres; the refinement closes that); and,
    used when the geometry is marked unknown, the strokes of the stages pushed in first
    (smallest area first): the travel between that step and the next ones, and each
    stage's area from the force and speed of its stretch at the entry's return conductance
    (:func:`_stage_areas`; with the areas unknown, they carry K_r). An element index is
    that of the config entry's ``stage_areas``, in the order they are pushed in."""
    steps = pressure_steps(ev)
    if not steps:
        return []
    xs = [max(x, 0.0) for _, x in steps]
    hint = {"contact_position": xs[0]}
    entry = (ev.target.config.get("effects") or {}).get("telescopic_coupling") or {}
    specs = registry.get("telescopic_coupling").Params.specs()
    areas = entry.get("stage_areas") or specs["stage_areas"][1]
    order = sorted(range(len(areas)), key=lambda i: float(areas[i]))  # pushed in first
    for i, a, b in zip(order[:-1], xs, xs[1:], strict=False):
        if b > a:
            hint[f"stage_strokes[{i}]"] = b - a
    if "stage_areas" in (entry.get("unknown") or ()):
        k_r = float(entry.get("return_conductance", specs["return_conductance"][1]))
        p_back = float(entry.get("back_pressure", specs["back_pressure"][1]))
        found = _stage_areas(ev, steps[: len(areas)], k_r, p_back)
        if sorted(found) == found:  # (a stage pushed in later is the larger)
            for i, a in zip(order, found, strict=False):
                hint[f"stage_areas[{i}]"] = a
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


# -- force hints: a friction law's levels from the piston's force balance ------------------

#: the friction laws :func:`force_hints` starts from the force balance
FORCE_LAWS = ("coulomb_friction", "viscous_friction", "stribeck_friction", "lugre_friction",
              "seal_pressure_friction")

def _speed_law(remainder: dict, viscous: float | None) -> tuple[float, float] | None:
    """(level, viscous coefficient) of a steady friction ``F(v) = F_c + b v`` through the
    force a model lacks against the motion in each direction of steady motion
    (:func:`.remainder.force_remainder`): with ``viscous`` given, ``F_c`` is the mean of
    ``F - b v``; else both from the two directions' speeds (least squares), when they
    differ by a fifth and both come out non-negative (else ``b`` = 0 and ``F_c`` the mean).
    None when the model lacks no force against the motion (the mean is not positive)."""
    rows = [(d["speed_m_s"], d["force_n"]) for k, d in remainder.items()
            if k in ("extension", "retraction")]
    if not rows or np.mean([f for _, f in rows]) <= 0.0:
        return None
    v, f = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    if viscous is not None:
        return float(np.mean(f - viscous * v)), viscous
    if len(rows) == 2 and abs(v[0] - v[1]) > 0.2 * max(v):
        b = float((f[1] - f[0]) / (v[1] - v[0]))
        level = float(f[0] - b * v[0])
        if b >= 0.0 and level >= 0.0:
            return level, b
    return float(np.mean(f)), 0.0


def _spec_default(effect: str, param: str, entry: dict) -> float:
    """A parameter's value from the config's entry of the effect, else its default."""
    return float(entry.get(param, registry.get(effect).Params.specs()[param][1]))


def _seal_law(remainder: dict) -> dict[str, float]:
    """``F = F_0 + k_p (p_A + p_B)`` (gauge) through both directions' forces and pressures
    (``friction_seal_pressure``); with one direction, or a non-physical solution (a
    negative level or coefficient), ``k_p`` = 0 and ``F_0`` the mean force."""
    from ..units import P_ATM

    rows = [(max(d["pressure_a_pa"] - P_ATM, 0.0) + max(d["pressure_b_pa"] - P_ATM, 0.0),
             d["force_n"]) for k, d in remainder.items() if k in ("extension", "retraction")]
    p, f = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    if len(rows) == 2 and abs(p[0] - p[1]) > 0.2 * max(p):
        k_p = float((f[1] - f[0]) / (p[1] - p[0]))
        base = float(f[0] - k_p * p[0])
        if k_p >= 0.0 and base >= 0.0:
            return {"base_force": base, "pressure_coefficient": k_p}
    return {"base_force": float(np.mean(f)), "pressure_coefficient": 0.0}


def force_hints(effect: str, remainder: dict | None, entry: dict | None = None
                ) -> list[dict[str, float]]:
    """Starting points of a friction law from the force a model lacks against the rod's
    motion in steady motion (:func:`.remainder.force_remainder` of the current model):
    a hose loss leaves the piston's force balance as it is, so this force is the missing
    friction's steady level at each direction's speed, whatever the hoses' resistance
    (the fitted one may have taken the speed the friction costs). ``viscous_friction``:
    ``b`` through the origin; ``coulomb_friction``: ``F_c``; ``stribeck_friction``: ``F_c``
    with its viscous term ``b`` as the config's entry gives it (not fitted; well above the
    Stribeck velocity the hump is gone); ``lugre_friction``: ``F_c`` and ``sigma2`` from
    the two directions' speeds; ``seal_pressure_friction``: ``F_0`` and ``k_p`` from their
    chamber pressures. The breakaway level and the Stribeck velocity are left to the scan
    (``_Fit.hint_search``) and to ``breakaway.fit_breakaway``. Empty for other effects and
    when no force is missing against the motion."""
    entry = entry or {}
    if not remainder or not any(k in remainder for k in ("extension", "retraction")):
        return []
    if effect == "viscous_friction":
        rows = [(d["speed_m_s"], d["force_n"]) for k, d in remainder.items()
                if k in ("extension", "retraction")]
        num, den = sum(v * f for v, f in rows), sum(v * v for v, _ in rows)
        return [{"coefficient": num / den}] if num > 0.0 and den > 0.0 else []
    if effect == "seal_pressure_friction":
        return [] if _speed_law(remainder, 0.0) is None else [_seal_law(remainder)]
    if effect == "coulomb_friction":
        law = _speed_law(remainder, 0.0)
    elif effect == "stribeck_friction":
        law = _speed_law(remainder, _spec_default(effect, "viscous_coefficient", entry))
    elif effect == "lugre_friction":
        law = _speed_law(remainder, None)
    else:
        return []
    if law is None:
        return []
    level, b = law
    hint = {"coulomb_force": max(level, 0.0)}
    if effect == "lugre_friction":
        hint["viscous_coefficient"] = b
    return [hint]
