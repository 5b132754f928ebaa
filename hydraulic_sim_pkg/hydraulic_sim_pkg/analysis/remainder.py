"""What a line loss cannot explain: the piston's force balance in steady motion.

A hose's wall friction (``line_friction``) drops pressure along the hoses in proportion to
their flow, so it moves the pressures at the cylinder's ports, and through them its speed,
but in steady motion it leaves the balance on the piston as it was: with the rod's
acceleration negligible (30 kg on the identification rig),

    F_res = A_A r_A - A_B r_B                    [N, +: the measurement pushes harder]

(``r`` the residual, measured minus model, of the chamber pressures at ports A and B) is
what the model's forces on the rod lack: a friction the model does not carry (Coulomb or
Stribeck: a level against the motion, about the same at any speed; a viscous force: in
proportion to the speed), a load, or a friction band over a part of the stroke. A line loss
the model lacks changes both port pressures so that ``F_res`` stays zero (the hose on the
meter-out side raises ``p_B``, and ``p_A`` rises by ``A_B / A_A`` of it). That tells a
missing force from a missing line loss wherever the pressures are measured at the
cylinder's ports (``thesis_ident.yaml``: P1 at A, P2 at B), which the sum of squares does
not: a fitted hose resistance also takes the speed that a friction costs, and the friction
law fitted on top of it then finds little left to gain.

:func:`force_remainder` gives, per direction of steady motion, the mean force the model
lacks against the motion, its profile over the stroke, and both in noise floors of the
force (``sigma_F = sqrt((A_A sigma_A)^2 + (A_B sigma_B)^2)`` per sample).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..units import P_ATM
from .compare import Evaluation, smooth

PORT_A, PORT_B, POSITION = "cylinder/port_a", "cylinder/port_b", "cylinder/position"


def piston_areas(ev: Evaluation) -> tuple[float, float] | None:
    """(A_A, A_B) [m^2] of the config's (first) cylinder with both areas, else None."""
    for comp in (ev.target.config.get("components") or {}).values():
        comp = comp or {}
        if "area_a" in comp and "area_b" in comp:
            return float(comp["area_a"]), float(comp["area_b"])
    return None


def measured_speed(ev: Evaluation, window: float = 0.05) -> np.ndarray | None:
    """The rod's speed [m/s] from the measured position, smoothed over ``window`` s."""
    tg = ev.target
    if POSITION not in tg.names:
        return None
    x = np.asarray(tg.observed[POSITION], dtype=float)
    if not np.isfinite(x).any():
        return None
    xs = smooth(np.nan_to_num(x, nan=float(np.nanmedian(x))),
                max(1, int(window * tg.options.rate)))
    return np.gradient(xs) * tg.options.rate


def force_remainder(ev: Evaluation, exclude: np.ndarray | None = None, steady: float = 0.5,
                    bands: int = 8) -> dict[str, Any] | None:
    """The force the model ``ev`` lacks against the rod's motion, per direction.

    Steady motion: the measured speed above ``steady`` of its median while moving in that
    direction (``v > 0.1 v_max``), outside ``exclude`` (the line transients after a valve
    switching or an end stop, where the column accelerates and rings). For each direction
    (``"extension"``, ``"retraction"``): ``force_n`` the mean of ``F_res`` against the
    motion (``+F_res`` extending, ``-F_res`` retracting: a missing friction is positive in
    both), ``speed_m_s``, the mean chamber pressures, ``noise_floors`` (``force_n`` over
    ``sigma_F``), and ``bands``: the mean over each of ``bands`` equal stretches of the
    stroke it covers (``[x_start, x_end, force_n]``); ``peak_share``, the largest band's
    share of the sum of the bands' absolute forces (1 / ``bands`` for a level, near 1 for
    a force over a short stretch); ``force_level_n``, the mean of the forces the chambers
    carry, ``A_A (p_A - p_atm) + A_B (p_B - p_atm)`` (what a share of the signals' levels
    is measured against: :func:`judge`). None without both port pressures, the position and the
    piston areas."""
    tg = ev.target
    areas = piston_areas(ev)
    v = measured_speed(ev)
    if areas is None or v is None or not {PORT_A, PORT_B} <= set(tg.names):
        return None
    a_a, a_b = areas
    r_a, r_b = (np.asarray(ev.residual[n], dtype=float) for n in (PORT_A, PORT_B))
    f_res = a_a * r_a - a_b * r_b
    sigma_f = math.hypot(a_a * tg.noise[PORT_A], a_b * tg.noise[PORT_B])
    x = np.asarray(tg.observed[POSITION], dtype=float)
    ok = np.isfinite(f_res) & np.isfinite(x) & ev.mask()
    if exclude is not None:
        ok &= ~exclude
    out: dict[str, Any] = {"sigma_force_n": round(sigma_f, 3)}
    top = float(np.nanmax(np.abs(v))) if v.size else 0.0
    for name, sign in (("extension", 1.0), ("retraction", -1.0)):
        moving = sign * v > 0.1 * top
        if not moving.any():
            continue
        sel = ok & moving & (sign * v > steady * float(np.median(sign * v[moving])))
        if sel.sum() < 50:
            continue
        against = sign * f_res[sel]
        force = float(np.mean(against))
        xs = x[sel]
        edges = np.linspace(float(xs.min()), float(xs.max()), bands + 1)
        idx = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, bands - 1)
        profile = [[round(float(edges[i]), 4), round(float(edges[i + 1]), 4),
                    round(float(np.mean(against[idx == i])), 1)]
                   for i in range(bands) if np.any(idx == i)]
        mags = np.abs([b[2] for b in profile])
        level = np.mean(a_a * (tg.observed[PORT_A][sel] - P_ATM)
                        + a_b * (tg.observed[PORT_B][sel] - P_ATM))
        out[name] = {
            "force_n": round(force, 1),
            "force_level_n": round(float(level), 1),
            "noise_floors": round(force / sigma_f, 2) if sigma_f > 0 else math.inf,
            "speed_m_s": round(float(np.mean(np.abs(v[sel]))), 4),
            "pressure_a_pa": float(np.mean(tg.observed[PORT_A][sel])),
            "pressure_b_pa": float(np.mean(tg.observed[PORT_B][sel])),
            "samples": int(sel.sum()),
            "bands": profile,
            "peak_share": round(float(mags.max() / mags.sum()), 3) if mags.sum() > 0 else 0.0,
        }
    return out


#: a remaining force below this many noise floors of the force (``sigma_F`` per sample) is
#: no finding, whatever its share of the level (the no-effect runs of both truth generators,
#: seeds 1-5: |F_res| <= 3.6 N, 0.3 noise floors; the least friction they hide: ~200 N)
FORCE_FLOORS = 3.0


def judge(remainder: dict[str, Any], form_tolerance: float) -> dict[str, Any]:
    """Is the force that ``remainder`` (:func:`force_remainder`) finds missing a finding?

    Per direction, ``threshold_n`` = the larger of ``FORCE_FLOORS`` noise floors of the
    force and ``form_tolerance`` of the force level (the structural-mismatch budget that
    ``diagnose.attribute`` grants the signals' levels: two careful models of one rig differ
    by about 2 % in steady levels); ``significant`` when the mean force or a stretch of the
    stroke (a band) exceeds it. ``localized`` when the force exceeds it over at most half
    of the bands and stays below it over the others (a force over a part of the stroke: a
    friction band, a load from a position on), else it is a level over the whole stroke
    (a friction law). ``against`` is True when the force opposes the motion both ways (a
    friction), False when a direction's force is negative (a load that helps one way)."""
    out: dict[str, Any] = {"significant": False, "localized": False, "against": True,
                           "directions": []}
    for name in ("extension", "retraction"):
        d = remainder.get(name)
        if d is None:
            continue
        thr = max(FORCE_FLOORS * remainder["sigma_force_n"],
                  form_tolerance * abs(d["force_level_n"]))
        d["threshold_n"] = round(thr, 1)
        above = [b for b in d["bands"] if abs(b[2]) > thr]
        level = abs(d["force_n"]) > thr
        if not (level or above):
            continue
        out["significant"] = True
        out["directions"].append(name)
        if len(above) <= len(d["bands"]) // 2:
            out["localized"] = True
            d["stretch_m"] = [min(b[0] for b in above), max(b[1] for b in above)]
        if d["force_n"] < 0.0:
            out["against"] = False
    return out
