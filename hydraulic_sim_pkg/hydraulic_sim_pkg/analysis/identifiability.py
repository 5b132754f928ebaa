"""What the run tells and what it cannot: Fisher information, correlations, look-alike pairs.

For each leading candidate (an effect at its fitted values, from the diagnosis' ranking):

- **Sensitivities** ``S[:, k] = d r / d u_k``: the comparison's stacked residual (every
  measured signal over its noise floor, :meth:`compare.Evaluation.stacked_residual`) by
  forward differences in the search coordinates of the diagnosis (``u = ln theta`` for a
  positive parameter, so ``sd(u)`` is a relative uncertainty; ``u = theta`` otherwise), one
  simulation per parameter.
- **Fisher information** ``I = S^T S`` (the residual is in noise floors, so each sample has
  unit variance; samples are correlated over the comparison grid's smoothing, so the bounds
  are optimistic), the Cramer-Rao bound ``cov = I^-1``, the correlation matrix
  ``cov_kl / sqrt(cov_kk cov_ll)``. A parameter is *not identified* by this run when its
  bound is wider than ``max_relative`` (relative, log parameters) or than its search range,
  or when the fit ended on a bound of its range.
- **Look-alike pairs.** Two candidates, each at its own fitted values, give model outputs
  that differ by ``D`` noise floors (RMS over signals of RMS(model_i - model_j) / noise
  floor, the comparison's error measure); when ``D`` is below ``pair_threshold`` (the
  comparison's failure-window threshold), or below ``mismatch_factor`` times what the
  better of the two leaves of the measurement (the model's structural mismatch, which is
  not white noise: a difference between two fits no larger than it is no evidence for
  either), the run cannot tell them apart. Also given: the
  cosine between the changes each makes to the baseline model.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError, SimulationError
from ..physics.effects import registry


@dataclass
class IdentOptions:
    top: int = 6  # leading candidates examined
    rel_step: float = 0.03  # forward-difference step in u (log: 3 %)
    max_relative: float = 0.5  # sd(ln theta) beyond this: not identified
    pair_threshold: float = 4.0  # noise floors
    #: ... or within this factor of what the better of the two leaves of the measurement
    mismatch_factor: float = 1.5


def _knobs(effect: str, values: dict[str, float]) -> dict[str, tuple[float, float, bool]]:
    """(lo, hi, log) of each fitted parameter from the effect's declared bounds."""
    specs = registry.get(effect).Params.specs()
    out = {}
    for name, v in values.items():
        if name not in specs or not isinstance(v, (int, float)):
            continue
        spec = specs[name][0]
        lo = -math.inf if spec.lo is None else float(spec.lo)
        hi = math.inf if spec.hi is None else float(spec.hi)
        out[name] = (lo, hi, v > 0.0 and lo >= 0.0)
    return out


def _model(target, cfg, effect: str | None, values: dict[str, float]):
    c = cfg if effect is None else cfg.with_effect(effect, True, **values)
    try:
        return target.evaluate(c)
    except (SimulationError, ConfigError):
        return None


def stacked_model(target, ev) -> np.ndarray:
    """Every signal of the model over its noise floor, one vector (where all are finite)."""
    m = ev.mask()
    return np.concatenate([ev.model[n][m] / target.noise[n] for n in target.names])


def distance(target, ev_a, ev_b) -> float:
    """Combined RMS difference of two model runs [noise floors] (as the error combines)."""
    m = ev_a.mask() & ev_b.mask()
    vals = [float(np.sqrt(np.mean((ev_a.model[n][m] - ev_b.model[n][m]) ** 2)))
            / target.noise[n] for n in target.names]
    return float(np.sqrt(np.mean(np.square(vals))))


def sensitivity(target, cfg, effect: str, values: dict[str, float], ev0,
                opt: IdentOptions) -> dict[str, Any]:
    """Fisher information and what follows from it for one fitted candidate."""
    knobs = _knobs(effect, values)
    names = list(knobs)
    r0 = ev0.stacked_residual()
    cols = []
    for n in names:
        lo, hi, log = knobs[n]
        v = values[n]
        if log:
            step = opt.rel_step
            v_new = v * math.exp(step)
            if v_new > hi:
                step, v_new = -step, v * math.exp(-step)
        else:
            span = (hi - lo) if math.isfinite(hi - lo) else max(abs(v), 1.0)
            step = opt.rel_step * max(abs(v), 0.05 * span)
            v_new = v + step
            if v_new > hi:
                step, v_new = -step, v - step
        ev = _model(target, cfg, effect, {**values, n: v_new})
        if ev is None or ev.stacked_residual().size != r0.size:
            cols.append(np.zeros_like(r0))
            continue
        cols.append((ev.stacked_residual() - r0) / step)
    s = np.column_stack(cols) if cols else np.zeros((r0.size, 0))
    info = s.T @ s
    cov = np.linalg.pinv(info) if names else np.zeros((0, 0))
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(sd, sd) if names and np.all(sd > 0) else np.eye(len(names))
    params = {}
    for i, n in enumerate(names):
        lo, hi, log = knobs[n]
        if log:
            rel = float(sd[i])
            ok = rel <= opt.max_relative
            params[n] = {"value": float(f"{values[n]:.6g}"), "sd_relative": float(
                f"{rel:.3g}"), "identified": bool(ok and info[i, i] > 0)}
        else:
            span = hi - lo if math.isfinite(hi - lo) else math.inf
            ok = sd[i] <= max(opt.max_relative * abs(values[n]), 0.0) or sd[i] < 0.1 * span
            params[n] = {"value": float(f"{values[n]:.6g}"), "sd": float(f"{sd[i]:.3g}"),
                         "identified": bool(ok and info[i, i] > 0)}
    return {"effect": effect, "parameters": params,
            "fisher_information": [[float(f"{x:.4g}") for x in row] for row in info],
            "correlation": [[float(f"{x:.3g}") for x in row] for row in corr],
            "unidentified": [n for n, p in params.items() if not p["identified"]]}


@dataclass
class Identifiability:
    candidates: list[dict[str, Any]]
    pairs: list[dict[str, Any]]  # every pair, closest first
    baseline_error: float

    @property
    def indistinguishable(self) -> list[dict[str, Any]]:
        return [p for p in self.pairs if p["indistinguishable"]]

    def as_dict(self) -> dict[str, Any]:
        return {"candidates": self.candidates, "pairs": self.pairs,
                "indistinguishable": self.indistinguishable}


def identifiability(comparison, fits: list[tuple[str, dict[str, float]]],
                    options: IdentOptions | None = None, at_bound: dict[str, list[str]]
                    | None = None) -> Identifiability:
    """The candidates ``fits`` ((effect, fitted values), best first) on the run of
    ``comparison`` (module doc)."""
    opt = options or IdentOptions()
    target = comparison.evaluation.target
    cfg = target.config
    base = comparison.evaluation
    runs, cands = [], []
    for effect, values in fits[: opt.top]:
        values = {k: float(v) for k, v in values.items() if isinstance(v, (int, float))}
        ev = _model(target, cfg, effect, values)
        if ev is None:
            continue
        c = sensitivity(target, cfg, effect, values, ev, opt)
        bound = (at_bound or {}).get(effect, [])
        for n in bound:
            if n in c["parameters"]:
                c["parameters"][n]["identified"] = False
                c["parameters"][n]["note"] = "the fit ended on a bound of its range"
        c["unidentified"] = [n for n, p in c["parameters"].items() if not p["identified"]]
        c["error"] = round(ev.error(), 4)
        c["change_from_baseline"] = round(distance(target, ev, base), 4)
        cands.append(c)
        runs.append((effect, values, ev))
    y0 = stacked_model(target, base)
    pairs = []
    for (ea, va, eva), (eb, vb, evb) in itertools.combinations(runs, 2):
        d = distance(target, eva, evb)
        da, db = stacked_model(target, eva) - y0, stacked_model(target, evb) - y0
        n = min(da.size, db.size)
        na, nb = float(np.linalg.norm(da[:n])), float(np.linalg.norm(db[:n]))
        cos = float(da[:n] @ db[:n] / (na * nb)) if na > 0 and nb > 0 else 0.0
        pairs.append({"pair": [ea, eb], "params": [va, vb], "distance": round(d, 4),
                      "cosine": round(cos, 4), "errors": [round(eva.error(), 4),
                                                          round(evb.error(), 4)],
                      "indistinguishable": bool(d < max(opt.pair_threshold, opt.mismatch_factor
                                                        * min(eva.error(), evb.error())))})
    pairs.sort(key=lambda p: p["distance"])
    return Identifiability(cands, pairs, float(comparison.metrics["error"]))
