"""Propose the missing term: a sparse regression of the unexplained force and flows.

When no registered effect explains a run, the residual force on the rod and the residual
flow of each chamber (:mod:`analysis.residual`) still say what is missing. Each is fitted
with a few terms of a library of physically meaningful basis functions of the measured
state (position ``x``, velocity ``v``, chamber pressures ``p_a``, ``p_b``; sign functions
smoothed over ``V_EPS``):

- force on the rod [N, +x = extending]: a constant force; friction ``-sgn(v)``, viscous
  ``-v``, quadratic ``-v|v|``, pressure-loaded seal friction ``-sgn(v)(p_a + p_b - 2 p_atm)``;
  a pressure force ``(p_a - p_atm)``; a spring ``-x``; and, over windows of the stroke
  ``[x1, x2]`` (edges on a grid of ``x_step``): friction within the window
  ``-sgn(v) 1[x1 <= x <= x2]``, a load within it ``-1[x1 <= x <= x2]``, and a spring from a
  position on ``-max(x - x0, 0)``;
- flow leaving a chamber [m^3/s]: a constant flow; a leak ``(p - p_atm)``; a leak that opens
  above a pressure ``max(p - p_atm - p0, 0)`` (``p0`` on a grid of ``p_step``); a leak to the
  other chamber ``(p - p_other)``; a flow with the velocity ``v`` (an area error).

**Sparse regression** (in the spirit of SINDy, Brunton, Proctor and Kutz 2016): a greedy
forward path over the library (at each step the column that removes most of the squared
residual once orthogonalised against those already chosen), the number of terms chosen by
blocked cross-validation (``folds`` folds of ``block`` s blocks; the smallest number whose
held-out error is within ``cv_tolerance`` of the best), then sequentially thresholded least
squares (refit; drop every term whose contribution is below ``threshold`` uncertainty bands
RMS; repeat until none is dropped). The window edges, the ramp's start and the leak's
opening pressure are then refined on a fine grid (1 mm, 1 bar) by coordinate search.

The chosen terms are reported in words and as an equation with units, written as a plug-in
effect file (``write_plugin``: the project's plug-in form, README "Adding an effect"), and the
model with it enabled is compared again (``propose``), so the error ledger shows the fall.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..units import P_ATM
from .residual import Residuals

V_EPS = 5e-3  # m/s, the smoothing of sgn(v) = tanh(v / V_EPS)
TARGETS = ("force", "flow_a", "flow_b")


@dataclass
class ProposeOptions:
    x_step: float = 0.01  # m, window edge grid
    p_step: float = 10e5  # Pa, opening-pressure grid
    max_terms: int = 3  # per target
    folds: int = 5
    block: float = 0.5  # s, cross-validation blocks
    cv_tolerance: float = 0.05  # a term must lower the held-out error by this share
    threshold: float = 3.0  # uncertainty bands: a term's contribution must be this large
    decimate: int = 5  # rows: every n-th valid grid sample
    polish: int = 12  # simulations to refine the coefficients (0: the regression's)
    name: str = "proposed"


@dataclass
class Term:
    """One basis term with its coefficient: ``target += coef * column(kind, shape)``."""

    target: str  # force | flow_a | flow_b
    kind: str
    coef: float
    shape: dict[str, float] = field(default_factory=dict)  # x1, x2 | x0 | p0

    # -- what it says ------------------------------------------------------------------
    def unit(self) -> str:
        if self.target == "force":
            return {"constant": "N", "friction": "N", "viscous": "N s/m", "quadratic":
                    "N s^2/m^2", "seal": "m^2", "pressure": "m^2", "spring": "N/m",
                    "band_friction": "N", "band_load": "N", "ramp_load": "N/m"}[self.kind]
        return {"constant": "m^3/s", "leak": "m^3/(s Pa)", "threshold_leak": "m^3/(s Pa)",
                "cross_leak": "m^3/(s Pa)", "velocity": "m^2"}[self.kind]

    def equation(self) -> str:
        c, s = self.coef, self.shape
        if self.target == "force":
            e = {"constant": f"{c:+.4g} N",
                 "friction": f"{-c:+.4g} N * sgn(v)",
                 "viscous": f"{-c:+.4g} N s/m * v",
                 "quadratic": f"{-c:+.4g} N s^2/m^2 * v|v|",
                 "seal": f"{-c:+.4g} m^2 * sgn(v) * (p_a + p_b - 2 p_atm)",
                 "pressure": f"{c:+.4g} m^2 * (p_a - p_atm)",
                 "spring": f"{-c:+.4g} N/m * x",
                 "band_friction": f"{-c:+.4g} N * sgn(v) * 1[{s.get('x1', 0):.3f} m <= x <= "
                 f"{s.get('x2', 0):.3f} m]",
                 "band_load": f"{-c:+.4g} N * 1[{s.get('x1', 0):.3f} m <= x <= "
                 f"{s.get('x2', 0):.3f} m]",
                 "ramp_load": f"{-c:+.4g} N/m * max(x - {s.get('x0', 0):.3f} m, 0)"}[self.kind]
            return "F = " + e
        ch, other = ("a", "b") if self.target == "flow_a" else ("b", "a")
        e = {"constant": f"{c:+.4g} m^3/s",
             "leak": f"{c:+.4g} m^3/(s Pa) * (p_{ch} - p_atm)",
             "threshold_leak": f"{c:+.4g} m^3/(s Pa) * max(p_{ch} - p_atm - "
             f"{s.get('p0', 0) / 1e5:.1f} bar, 0)",
             "cross_leak": f"{c:+.4g} m^3/(s Pa) * (p_{ch} - p_{other})",
             "velocity": f"{c:+.4g} m^2 * v"}[self.kind]
        return f"q_out_{ch} = " + e

    def words(self) -> str:
        c, s = self.coef, {"x1": 0.0, "x2": 0.0, "x0": 0.0, "p0": 0.0, **self.shape}
        if self.target == "force":
            sense = "resisting" if c > 0 else "aiding"
            return {
                "constant": f"a constant force of {abs(c) / 1e3:.3g} kN on the rod, "
                f"{'extending' if c > 0 else 'retracting'} it",
                "friction": f"a friction force of {abs(c) / 1e3:.3g} kN, "
                f"{'opposite to' if c > 0 else 'along'} the motion",
                "viscous": f"a viscous force of {abs(c):.3g} N per m/s, {sense} the motion",
                "quadratic": f"a force growing with the square of the speed "
                f"({abs(c):.3g} N s^2/m^2), {sense} the motion",
                "seal": f"seal friction growing with the chamber pressures ({abs(c):.3g} N/Pa),"
                f" {sense} the motion",
                "pressure": f"a force proportional to the cap-side pressure ({c:.3g} m^2, an "
                "area or sensor gain error)",
                "spring": f"a spring of {abs(c) / 1e3:.3g} kN/m along the whole stroke, "
                f"{'pushing the rod back' if c > 0 else 'pulling it out'}",
                "band_friction": f"a force of {abs(c) / 1e3:.3g} kN acting between x = "
                f"{s['x1']:.3f} and {s['x2']:.3f} m, "
                f"{'in the direction opposite to' if c > 0 else 'along'} the motion",
                "band_load": f"a load of {abs(c) / 1e3:.3g} kN between x = {s['x1']:.3f} and "
                f"{s['x2']:.3f} m, {'pushing the rod back' if c > 0 else 'pulling it out'}",
                "ramp_load": f"a load rising by {abs(c) / 1e3:.3g} kN/m from x = "
                f"{s['x0']:.3f} m on, {'pushing the rod back' if c > 0 else 'pulling it out'}",
            }[self.kind]
        ch = "A" if self.target == "flow_a" else "B"
        out = "leaving" if c > 0 else "entering"
        lmin = 6e4
        return {
            "constant": f"a constant flow of {abs(c) * lmin:.3g} L/min {out} chamber {ch}",
            "leak": f"a leak {out} chamber {ch} in proportion to its pressure "
            f"({abs(c) * lmin * 1e5:.3g} L/min per bar)",
            "threshold_leak": f"a leak {out} chamber {ch} that opens above "
            f"{s['p0'] / 1e5:.0f} bar gauge ({abs(c) * lmin * 1e5:.3g} L/min per bar above it)",
            "cross_leak": f"a leak from chamber {ch} to the other chamber "
            f"({abs(c) * lmin * 1e5:.3g} L/min per bar of difference)",
            "velocity": f"a flow {out} chamber {ch} in proportion to the rod speed "
            f"({abs(c) * 1e4:.3g} cm^2: an area error)",
        }[self.kind]

    def as_dict(self) -> dict[str, Any]:
        return {"target": self.target, "kind": self.kind, "coefficient": float(
            f"{self.coef:.6g}"), "unit": self.unit(), "shape": {k: float(f"{v:.6g}") for k, v
                                                               in self.shape.items()},
                "equation": self.equation(), "words": self.words()}


# -- the library --------------------------------------------------------------------------
def column(target: str, kind: str, shape: dict[str, float], r: Residuals,
           sel: np.ndarray) -> np.ndarray:
    """The basis function ``kind`` of ``target`` on the samples ``sel`` of ``r``."""
    x, v, pa, pb = r.x[sel], r.v[sel], r.pa[sel], r.pb[sel]
    sg = np.tanh(v / V_EPS)
    if target == "force":
        if kind == "constant":
            return np.ones_like(x)
        if kind == "friction":
            return -sg
        if kind == "viscous":
            return -v
        if kind == "quadratic":
            return -v * np.abs(v)
        if kind == "seal":
            return -sg * (pa + pb - 2.0 * P_ATM)
        if kind == "pressure":
            return pa - P_ATM
        if kind == "spring":
            return -x
        inside = ((x >= shape.get("x1", 0.0)) & (x <= shape.get("x2", 0.0))).astype(float)
        if kind == "band_friction":
            return -sg * inside
        if kind == "band_load":
            return -inside
        if kind == "ramp_load":
            return -np.maximum(x - shape["x0"], 0.0)
    else:
        p, q = (pa, pb) if target == "flow_a" else (pb, pa)
        if kind == "constant":
            return np.ones_like(x)
        if kind == "leak":
            return p - P_ATM
        if kind == "threshold_leak":
            return np.maximum(p - P_ATM - shape["p0"], 0.0)
        if kind == "cross_leak":
            return p - q
        if kind == "velocity":
            return v
    raise ValueError(f"unknown basis term {target}:{kind}")


def library(target: str, r: Residuals, opt: ProposeOptions, p_max: float
            ) -> list[tuple[str, dict[str, float]]]:
    """(kind, shape) of every basis term of ``target``."""
    if target == "force":
        out: list[tuple[str, dict[str, float]]] = [(k, {}) for k in (
            "constant", "friction", "viscous", "quadratic", "seal", "pressure", "spring")]
        stroke = r.geometry["stroke"]
        edges = np.round(np.arange(0.0, stroke + 1e-9, opt.x_step), 6)
        for i, x1 in enumerate(edges):
            for x2 in edges[i + 2:]:  # at least two grid steps wide
                if x1 == 0.0 and x2 >= stroke - 1e-9:
                    continue  # the whole stroke: that is friction or a constant
                out += [("band_friction", {"x1": float(x1), "x2": float(x2)}),
                        ("band_load", {"x1": float(x1), "x2": float(x2)})]
            if 0.0 < x1 < stroke:
                out.append(("ramp_load", {"x0": float(x1)}))
        return out
    out = [(k, {}) for k in ("constant", "leak", "cross_leak", "velocity")]
    for p0 in np.arange(opt.p_step, p_max, opt.p_step):
        out.append(("threshold_leak", {"p0": float(p0)}))
    return out


@dataclass
class TargetFit:
    target: str
    terms: list[Term]
    rms_before: float  # of the residual over its valid samples
    rms_after: float
    band_rms: float
    cv_path: list[float]  # held-out RMS with 0, 1, ... terms
    unit: str

    def as_dict(self) -> dict[str, Any]:
        return {"target": self.target, "unit": self.unit,
                "rms_before": float(f"{self.rms_before:.4g}"),
                "rms_after": float(f"{self.rms_after:.4g}"),
                "band_rms": float(f"{self.band_rms:.4g}"),
                "cv_rms_by_terms": [float(f"{x:.4g}") for x in self.cv_path],
                "terms": [t.as_dict() for t in self.terms]}


def _lstsq(a: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.linalg.lstsq(a, y, rcond=None)[0] if a.shape[1] else np.zeros(0)


def _greedy(cols: np.ndarray, y: np.ndarray, k_max: int) -> list[int]:
    """Forward path: each step the column that removes most of the squared residual once
    orthogonalised against the chosen ones."""
    chosen: list[int] = []
    norms = np.linalg.norm(cols, axis=0)
    ok = norms > 0
    c = np.where(ok, cols / np.where(ok, norms, 1.0), 0.0)
    q = np.zeros((y.size, 0))
    r = y.copy()
    for _ in range(k_max):
        perp = c - q @ (q.T @ c)
        pn = np.linalg.norm(perp, axis=0)
        good = ok & (pn > 1e-6)
        score = np.where(good, (r @ perp) ** 2 / np.where(good, pn ** 2, 1.0), -1.0)
        if chosen:
            score[chosen] = -1.0
        j = int(np.argmax(score))
        if score[j] <= 0.0:
            break
        chosen.append(j)
        qn = perp[:, j] / pn[j]
        q = np.column_stack((q, qn))
        r = r - qn * (qn @ r)
    return chosen


def fit_target(target: str, r: Residuals, opt: ProposeOptions | None = None
               ) -> TargetFit:
    """The sparse regression of one residual (module doc)."""
    opt = opt or ProposeOptions()
    y_all = getattr(r, target)
    band_all = getattr(r, f"{target}_band")
    valid = r.force_valid if target == "force" else r.flow_valid
    valid = valid & np.isfinite(y_all)
    idx = np.flatnonzero(valid)[:: max(1, opt.decimate)]
    sel = np.zeros(valid.shape, bool)
    sel[idx] = True
    y = y_all[sel]
    unit = "N" if target == "force" else "m^3/s"
    band = float(np.sqrt(np.mean(band_all[sel] ** 2))) if sel.any() else 0.0
    rms0 = float(np.sqrt(np.mean(y ** 2))) if y.size else 0.0
    if y.size < 50:
        return TargetFit(target, [], rms0, rms0, band, [rms0], unit)
    p_max = float(np.nanmax(r.pa if target != "flow_b" else r.pb)) - P_ATM
    lib = library(target, r, opt, p_max)
    cols = np.column_stack([column(target, k, s, r, sel) for k, s in lib])
    path = _greedy(cols, y, opt.max_terms)
    # blocked cross-validation over the path's prefixes
    fold = (np.floor(r.t[sel] / opt.block).astype(int)) % opt.folds
    cv = []
    for k in range(len(path) + 1):
        sse = 0.0
        for f in range(opt.folds):
            tr, te = fold != f, fold == f
            a = cols[:, path[:k]]
            coef = _lstsq(a[tr], y[tr])
            e = y[te] - a[te] @ coef
            sse += float(e @ e)
        cv.append(math.sqrt(sse / y.size))
    best = min(cv)
    k = next(i for i, e in enumerate(cv) if e <= best * (1.0 + opt.cv_tolerance))
    # a term must also lower the held-out error by more than the noise could
    while k > 0 and cv[0] ** 2 - cv[k] ** 2 < (opt.threshold * band) ** 2:
        k -= 1
    chosen = path[:k]
    # sequentially thresholded least squares: drop small contributions, refit
    while chosen:
        a = cols[:, chosen]
        coef = _lstsq(a, y)
        contrib = np.sqrt(np.mean((a * coef) ** 2, axis=0))
        small = contrib < opt.threshold * band
        if not small.any():
            break
        chosen = [j for j, s in zip(chosen, small, strict=True) if not s]
    terms = _merge([Term(target, lib[j][0], 0.0, dict(lib[j][1])) for j in chosen], opt)
    terms = _refine_shapes(terms, r, sel, y, opt)
    terms = _merge(terms, opt)
    a = np.column_stack([column(target, t.kind, t.shape, r, sel) for t in terms]) if terms \
        else np.zeros((y.size, 0))
    coef = _lstsq(a, y)
    for t, c in zip(terms, coef, strict=True):
        t.coef = float(c)
    rms1 = float(np.sqrt(np.mean((y - a @ coef) ** 2)))
    return TargetFit(target, terms, rms0, rms1, band, cv, unit)


def _merge(terms: list[Term], opt: ProposeOptions) -> list[Term]:
    """One term of each kind whose shapes lie within two grid steps of each other (a path
    that picked a window twice to correct its edges)."""
    out: list[Term] = []
    for t in terms:
        same = next((o for o in out if o.kind == t.kind and o.target == t.target and all(
            abs(o.shape[k] - t.shape[k]) <= 2.0 * (opt.p_step if k == "p0" else opt.x_step)
            for k in t.shape)), None)
        if same is None:
            out.append(t)
    return out


def _refine_shapes(terms: list[Term], r: Residuals, sel: np.ndarray, y: np.ndarray,
                   opt: ProposeOptions) -> list[Term]:
    """Coordinate search of each shaped term's edges on a fine grid (1 mm, 1 bar), the
    other terms refitted at every trial."""
    def sse(ts: list[Term]) -> float:
        a = np.column_stack([column(t.target, t.kind, t.shape, r, sel) for t in ts])
        e = y - a @ _lstsq(a, y)
        return float(e @ e)

    stroke = r.geometry["stroke"]
    for _ in range(2):
        for t in terms:
            for key in list(t.shape):
                step, span, lo, hi = ((1e-3, opt.x_step, 0.0, stroke) if key != "p0" else
                                      (1e5, opt.p_step, 0.0, np.inf))
                base = t.shape[key]
                best_v, best_e = base, sse(terms)
                for val in np.arange(base - span, base + span + 0.5 * step, step):
                    if not lo <= val <= hi:
                        continue
                    if key == "x1" and val >= t.shape["x2"] - step:
                        continue
                    if key == "x2" and val <= t.shape["x1"] + step:
                        continue
                    t.shape[key] = float(val)
                    e = sse(terms)
                    if e < best_e:
                        best_v, best_e = float(val), e
                t.shape[key] = round(best_v, 6)
    return terms


# -- the plug-in ----------------------------------------------------------------------------
def _force_expr(t: Term, i: int) -> str:
    c = f"p[ROW.t{i}_coef]"
    inside = f"(1.0 if p[ROW.t{i}_x1] <= x <= p[ROW.t{i}_x2] else 0.0)"
    return {"constant": c, "friction": f"-{c} * sg", "viscous": f"-{c} * v",
            "quadratic": f"-{c} * v * abs(v)", "seal": f"-{c} * sg * (pa + pb - 2.0 * P_ATM)",
            "pressure": f"{c} * (pa - P_ATM)", "spring": f"-{c} * x",
            "band_friction": f"-{c} * sg * {inside}", "band_load": f"-{c} * {inside}",
            "ramp_load": f"-{c} * max(x - p[ROW.t{i}_x0], 0.0)"}[t.kind]


def _flow_expr(t: Term, i: int) -> str:
    c = f"p[ROW.t{i}_coef]"
    p, q = ("pa", "pb") if t.target == "flow_a" else ("pb", "pa")
    return {"constant": c, "leak": f"{c} * ({p} - P_ATM)",
            "threshold_leak": f"{c} * max({p} - P_ATM - p[ROW.t{i}_p0], 0.0)",
            "cross_leak": f"{c} * ({p} - {q})", "velocity": f"{c} * v"}[t.kind]


_SHAPE_SPEC = {"x1": ("m", "start of the stroke window"), "x2": ("m", "end of the stroke "
               "window"), "x0": ("m", "position from which it acts"),
               "p0": ("Pa", "pressure (gauge) above which it opens")}
#: target -> (law hook of physics.effects.compiled_law, function name, what it returns)
_LAWS = {"force": ("force_law", "proposed_force", "force on the rod [N], +x = extending"),
         "flow_a": ("leak_a_law", "proposed_leak_a", "flow leaving chamber A [m^3/s]"),
         "flow_b": ("leak_b_law", "proposed_leak_b", "flow leaving chamber B [m^3/s]")}


def effect_name(terms: list[Term], base: str = "proposed") -> str:
    kinds = []
    for t in terms:
        k = t.kind if t.target == "force" else f"{t.kind}_{t.target[-1]}"
        if k not in kinds:
            kinds.append(k)
    return "_".join([base, *kinds[:3]]) if kinds else base


def plugin_source(terms: list[Term], name: str, origin: str) -> str:
    """The text of a plug-in effect module adding ``terms`` to the cylinder, as compiled
    laws (``physics.effects.compiled_law``: the force on the rod and the flow leaving each
    chamber), so the model with it runs in the compiled loop."""
    fields, lines = [], []
    exprs: dict[str, list[str]] = {tg: [] for tg in TARGETS}
    for i, t in enumerate(terms, 1):
        lo, hi = (0.0, 10.0 * t.coef) if t.coef > 0.0 else (10.0 * t.coef, 0.0) \
            if t.coef < 0.0 else (-1.0, 1.0)
        fields.append(f"    t{i}_coef: float = param({t.coef!r}, {t.unit()!r}, "
                      f"{('term ' + str(i) + ': ' + t.words())[:90]!r}, lo={lo!r}, "
                      f"hi={hi!r})")
        for key, val in t.shape.items():
            unit, text = _SHAPE_SPEC[key]
            fields.append(f"    t{i}_{key}: float = param({val!r}, {unit!r}, "
                          f"{('term ' + str(i) + ': ' + text)!r}, lo=0.0, "
                          f"hi={1e8 if key == 'p0' else 10.0!r})")
        lines.append(f"  {i}. {t.equation()}\n     ({t.words()})")
        expr = _force_expr(t, i) if t.target == "force" else _flow_expr(t, i)
        exprs[t.target].append(f"    out += {expr}  # term {i}")
    words = "; ".join(t.words() for t in terms) or "nothing"
    laws, hooks = [], []
    for tg in TARGETS:
        if not exprs[tg]:
            continue
        hook, fn, what = _LAWS[tg]
        eqs = [t.equation() for t in terms if t.target == tg]
        laws += [
            "",
            "",
            f"def {fn}(p, s, x, v, pa, pb):",
            f'    """{what}: {"; ".join(eqs)}"""',
            *(["    sg = math.tanh(v / V_EPS)"] if tg == "force" and any(
                "sg" in e for e in exprs[tg]) else []),
            "    out = 0.0",
            *exprs[tg],
            "    return out",
        ]
        hooks.append(f"    {hook} = {fn}")
    body = [
        f'"""{name}: generated by hydrig diagnose --propose, from {origin}.',
        "",
        "The terms fitted to what the model did not explain (the residual force on the rod and",
        "flow of each chamber, analysis/residual.py), +x = extending, absolute pressures, SI:",
        "",
        *lines,
        "",
        "They are compiled laws (hydraulic_sim_pkg/physics/effects/compiled_law.py), so a run",
        "with this effect stays in the compiled loop: plain functions of the parameter row",
        "``p`` (``p[ROW.t1_coef]`` is the field ``t1_coef`` below), the state row ``s`` (unused",
        "here), the position x [m], velocity v [m/s] and chamber pressures pa, pb [Pa];",
        "``math`` and arithmetic on floats only.",
        "",
        "Read it, keep it, edit the values or the equations. Use it without installing:",
        f"    HYDRIG_EFFECT_FILES={name}.py hydrig compare --config CONFIG_WITH_IT.yaml ...",
        "or install it as a plug-in (README, 'Adding an effect').",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "import math",
        "from dataclasses import dataclass",
        "",
        "from hydraulic_sim_pkg.physics.effects.base import Effect",
        "from hydraulic_sim_pkg.physics.layout import param_layout",
        "from hydraulic_sim_pkg.physics.params import ParamSet, param",
        "",
        "P_ATM = 101325.0  # Pa",
        f"V_EPS = {V_EPS!r}  # m/s: sgn(v) is tanh(v / V_EPS)",
        "",
        "",
        "@dataclass(frozen=True)",
        "class ProposedParams(ParamSet):",
        *(fields or ["    pass"]),
        "",
        "",
        'ROW = param_layout("ProposedRow", ProposedParams)  # the slots of the row p',
        *laws,
        "",
        "",
        "class ProposedEffect(Effect):",
        f"    name = {name!r}",
        '    target = "cylinder"',
        '    hosts = ("cylinder",)',
        f"    explanation = {textwrap.shorten(words, 300)!r}",
        '    signature = "the residual force/flow it was fitted to (see the docstring)"',
        "    Params = ProposedParams",
        f"    fit_params = {tuple(f't{i}_coef' for i in range(1, len(terms) + 1))!r}",
        *hooks,
        "",
        "",
        "EFFECT = ProposedEffect",
        "",
    ]
    return "\n".join(body)


def write_plugin(terms: list[Term], path: str | Path, name: str, origin: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(plugin_source(terms, name, origin))
    return path


@dataclass
class Proposal:
    fits: dict[str, TargetFit]
    terms: list[Term]  # the ones kept (they lowered the error when simulated)
    name: str | None
    plugin: str | None  # path of the effect file
    config: str | None  # path of the config with it enabled
    error_before: float
    error_after: float | None
    trials: list[dict[str, Any]]
    residual_summary: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    comparison: Any = None  # the comparison with the kept plug-in (for the ledger, report)

    def as_dict(self) -> dict[str, Any]:
        return {"effect": self.name, "plugin": self.plugin, "config": self.config,
                "error_before": self.error_before, "error_after": self.error_after,
                "terms": [t.as_dict() for t in self.terms],
                "equation": [t.equation() for t in self.terms],
                "words": [t.words() for t in self.terms],
                "fits": {k: f.as_dict() for k, f in self.fits.items()},
                "trials": self.trials, "residual": self.residual_summary,
                "notes": self.notes}


def polish(target, cfg, name: str, terms: list[Term], max_nfev: int = 12) -> float:
    """The coefficients refined through the simulation itself (bounded least squares on the
    comparison's stacked residual, scaled to the regression's values, forward differences):
    the regression treats the residual force and flow as inputs, the simulation lets them act
    on the states. Sets the terms' coefficients; returns the combined error."""
    from scipy.optimize import least_squares

    from ..errors import ConfigError, SimulationError

    c0 = np.array([t.coef for t in terms])

    def cfg_at(z: np.ndarray):
        return cfg.with_effect(name, True, **{f"t{i}_coef": float(c * zz) for i, (c, zz) in
                                              enumerate(zip(c0, z, strict=True), 1)})

    n_res = [0]

    def fun(z: np.ndarray) -> np.ndarray:
        try:
            r = target.evaluate(cfg_at(z)).stacked_residual()
        except (SimulationError, ConfigError):
            return np.full(n_res[0] or 1, 1e6)
        n_res[0] = r.size
        return r

    f0 = fun(np.ones(c0.size))
    sol = least_squares(fun, np.ones(c0.size), bounds=(0.0, 5.0), diff_step=0.02,
                        max_nfev=max_nfev, x_scale=0.5, method="trf")
    z = sol.x if float(sol.fun @ sol.fun) < float(f0 @ f0) else np.ones(c0.size)
    for t, c, zz in zip(terms, c0, z, strict=True):
        t.coef = float(c * zz)
    return float(target.evaluate(cfg_at(z)).error())


def propose(comparison, out_dir: str | Path, options: ProposeOptions | None = None,
            compare_options=None, min_gain: float = 0.05) -> Proposal:
    """Fit the residual force and flows of ``comparison``, write the terms as a plug-in and
    compare the model with it again: each group of terms (force, flows, both) is simulated
    and the one that lowers the error most is kept (by at least ``min_gain`` of it).

    The trial plug-ins are registered for these comparisons only (``registry.scope``): after
    it, a diagnosis in the same process does not see them as candidates; the kept one is
    registered again by naming its file (``HYDRIG_EFFECT_FILES``, ``registry.load_file``)."""
    from ..physics.effects import registry

    with registry.scope():
        return _propose(comparison, out_dir, options, compare_options, min_gain)


def _propose(comparison, out_dir: str | Path, options: ProposeOptions | None,
             compare_options, min_gain: float) -> Proposal:
    import dataclasses

    from ..errors import ConfigError, SimulationError
    from ..physics.effects import registry
    from .compare import CompareOptions, compare
    from .residual import residuals

    opt = options or ProposeOptions()
    # the comparisons with a term skip the finer-step check (its numbers are the baseline's)
    compare_options = dataclasses.replace(compare_options or CompareOptions(),
                                          check_step=False)
    out_dir = Path(out_dir)
    r = residuals(comparison)
    fits = {tg: fit_target(tg, r, opt) for tg in TARGETS}
    err0 = float(comparison.metrics["error"])
    measured = comparison.evaluation.target.measured
    cfg = comparison.evaluation.target.config
    groups: list[list[Term]] = []
    force = fits["force"].terms
    flows = fits["flow_a"].terms + fits["flow_b"].terms
    for grp in (force, flows, force + flows):
        if grp and grp not in groups:
            groups.append(grp)
    trials: list[dict[str, Any]] = []
    best: tuple[float, list[Term], str, Path, Path] | None = None
    origin = f"{measured.source} against {cfg.source}"
    for grp in groups:
        try:
            name = effect_name(grp, opt.name)
            path = write_plugin(grp, out_dir / f"{name}.py", name, origin)
            registry.load_file(path)
            grp = [Term(t.target, t.kind, t.coef, dict(t.shape)) for t in grp]
            regressed = [t.coef for t in grp]
            err_reg = float(comparison.evaluation.target.evaluate(cfg.with_effect(
                name, True, **{f"t{i}_coef": t.coef for i, t in enumerate(grp, 1)})).error())
            if opt.polish and err_reg < err0:
                polish(comparison.evaluation.target, cfg, name, grp, opt.polish)
                keep = [abs(t.coef) >= 0.05 * abs(c)
                        for t, c in zip(grp, regressed, strict=True)]
                if not all(keep) and any(keep):  # a term the simulation turned off
                    grp = [t for t, k in zip(grp, keep, strict=True) if k]
                    regressed = [c for c, k in zip(regressed, keep, strict=True) if k]
                    name = effect_name(grp, opt.name)
                    path = write_plugin(grp, out_dir / f"{name}.py", name, origin)
                    registry.load_file(path)
            new = cfg.with_effect(name, True, **{f"t{i}_coef": t.coef for i, t in
                                                 enumerate(grp, 1)})
            comp = compare(measured, new, compare_options)
            err = float(comp.metrics["error"])
            trials.append({"effect": name, "terms": [t.equation() for t in grp],
                           "coefficients_regressed": [float(f"{c:.4g}") for c in regressed],
                           "error_regressed": round(err_reg, 4), "error_after": round(err, 4),
                           "engine": comp.evaluation.result.info["engine"],
                           "python_because": comp.evaluation.result.info.get(
                               "python_because")})
            if best is None or err < best[0]:
                best = (err, grp, name, path, comp)
        except (SimulationError, ConfigError) as exc:  # the term made the model unstable
            trials.append({"effect": effect_name(grp, opt.name), "terms": [
                t.equation() for t in grp], "error_after": None, "note": str(exc)})
    notes = list(r.notes)
    if best is None or best[0] > (1.0 - min_gain) * err0:
        notes.append("no proposed term lowers the error by " f"{100 * min_gain:.0f} % or more "
                     "when simulated: nothing is proposed")
        return Proposal(fits, [], None, None, None, err0,
                        best[0] if best else None, trials, r.summary(), notes)
    err, grp, name, path, comp = best
    write_plugin(grp, path, name, origin)  # with the polished values as its defaults
    cfg_path = out_dir / f"{Path(cfg.source).stem}+{name}.yaml"
    new = cfg.with_effect(name, True, **{f"t{i}_coef": t.coef for i, t in enumerate(grp, 1)})
    new.raw["notes"] = [*(new.raw.get("notes") or []), f"{name} proposed by hydrig diagnose "
                        f"--propose: effect file {path.name} (HYDRIG_EFFECT_FILES)"]
    new.dump(cfg_path)
    return Proposal(fits, grp, name, str(path), str(cfg_path), err0, err, trials,
                    r.summary(), notes, comp)
