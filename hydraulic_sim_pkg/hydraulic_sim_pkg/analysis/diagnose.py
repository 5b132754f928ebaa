"""Which physical effect is missing? Fit every candidate effect, rank by held-out error.

Candidates are the registered effects (``physics.effects.registry``) that the config does not
enable and that have something to act on in the rig. For each:

1. **Scan** its first fitted parameter over its physical range (``scan`` points; log-spaced
   when the range spans more than a decade), the others at their defaults.
2. **Refine** the most promising candidates (``refine`` of them): a finer scan of the first
   parameter over one coarse spacing either side of the best point (``local_scan``
   points), then bounded least squares
   (``scipy.optimize.least_squares``, trust-region reflective, finite differences) over
   their ``fit_params``, started from the best scan point; then, when the command was
   replayed, its timing within one logger sample (the baseline parameter a 10 kHz logger
   leaves uncertain: the change happened somewhere in the sample interval before it was
   seen) is tried at a quarter, half and three quarters of a sample earlier.
3. **Score on held-out data.** The run is cut into blocks of ``block`` seconds; the fit sees
   the even blocks, the ranking the odd ones, so a candidate is credited only with error it
   removes on samples it was not fitted on.
4. **Uncertainty** of each fitted parameter from the Jacobian at the optimum,
   ``cov = s^2 (J^T J)^-1`` (in noise-floor units, so ``s^2`` is the residual variance).

Verdicts: the model is *adequate* when its error is within ``adequate`` noise floors and no
failure window is open; a candidate *explains* the error when its held-out error falls within
``explained`` noise floors; otherwise the best candidate is reported as partial, or none: then
the missing effect is not in the library. Candidates are fitted in parallel across the cores.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Any

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from ..errors import ConfigError, SimulationError
from ..physics.effects import registry
from ..sim.config import RigConfig
from .compare import CompareOptions, Comparison, Target, compare, failure_windows, phases


@dataclass
class DiagnoseOptions:
    scan: int = 7
    local_scan: int = 9
    refine: int = 3
    max_nfev: int = 24
    block: float = 0.5  # s
    adequate: float = 1.5  # noise floors
    explained: float = 1.5  # noise floors
    workers: int = 0  # 0: one per core
    candidates: tuple[str, ...] | None = None  # restrict to these effects


@dataclass
class Knob:
    """One fitted parameter: name, bounds, whether fitted in log space."""

    name: str
    lo: float
    hi: float
    default: float
    log: bool

    def to_u(self, value: float) -> float:
        return math.log(value) if self.log else value

    def from_u(self, u: float) -> float:
        value = math.exp(u) if self.log else u
        return min(max(value, self.lo), self.hi)


@dataclass
class Candidate:
    effect: str
    knobs: list[Knob]
    explanation: str
    signature: str


def _knob(name: str, spec, default: float) -> Knob:
    """The search range of one parameter: its declared bounds, narrowed to a decade either
    side of the default for a positive parameter (searched in log space); one that may be
    zero from a hundredth to ten times its default (log space); one that may be negative,
    linearly within its bounds."""
    lo = -math.inf if spec.lo is None else float(spec.lo)
    hi = math.inf if spec.hi is None else float(spec.hi)
    if default > 0.0 and (lo > 0.0 or spec.lo_open):
        lo, hi = max(lo, default / 10.0), min(hi, default * 10.0)
        return Knob(name, lo, hi, default, True)
    if default > 0.0 and lo == 0.0:  # may be zero, but spans decades: log from default/100
        return Knob(name, default / 100.0, min(hi, default * 10.0), default, True)
    base = abs(default) if default else 1.0
    lo = lo if math.isfinite(lo) else default - 10.0 * base
    hi = hi if math.isfinite(hi) else default + 10.0 * base
    return Knob(name, lo, hi, min(max(default, lo), hi), False)


def candidates(cfg: RigConfig, options: DiagnoseOptions | None = None) -> list[Candidate]:
    """The effects that could be missing from ``cfg``."""
    opt = options or DiagnoseOptions()
    enabled = set(cfg.enabled_effects())
    kinds = {(e or {}).get("type") for e in (cfg.get("components") or {}).values()}
    target_types = {"cylinder": {"cylinder"}, "valve": {"valve_4_3"}, "pump": {"fixed_pump"},
                    "sensor": {"pressure_transducer"}, "fluid": None, "hose": None}
    out = []
    for name, cls in sorted(registry.available().items()):
        if name in enabled or (opt.candidates and name not in opt.candidates):
            continue
        need = target_types.get(cls.target, {cls.target})
        if need is not None and not (need & kinds):
            continue
        specs = cls.Params.specs()
        names = list(cls.fit_params) or [n for n, (_, d) in specs.items()
                                          if isinstance(d, (int, float))
                                          and not isinstance(d, bool)][:2]
        knobs = [_knob(n, specs[n][0], float(specs[n][1])) for n in names]
        out.append(Candidate(name, knobs, cls.explanation, cls.signature))
    return out


# -- evaluation in worker processes -----------------------------------------------------------
_TARGET: Target | None = None
_MASKS: tuple[np.ndarray, np.ndarray] | None = None


def _init(target: Target, masks: tuple[np.ndarray, np.ndarray]) -> None:
    global _TARGET, _MASKS
    _TARGET, _MASKS = target, masks


SHIFT = "command_shift"  # the baseline knob refitted with each candidate


def _evaluate(effect: str | None, values: dict[str, float]):
    """(fit residual vector, fit error, held-out error) of the model with ``effect``."""
    target, (fit, held) = _TARGET, _MASKS
    values = dict(values)
    shift = values.pop(SHIFT, 0.0)
    cfg = target.config if effect is None else target.config.with_effect(effect, True, **values)
    target.command_shift = shift
    try:
        ev = target.evaluate(cfg)
    except (SimulationError, ConfigError):
        return None
    finally:
        target.command_shift = 0.0
    r = ev.stacked_residual(fit)
    return r, ev.error(fit), ev.error(held), ev


def _fit(cand: Candidate, opt: DiagnoseOptions, refine: bool, start: dict | None = None
         ) -> dict[str, Any]:
    t0 = time.perf_counter()
    knobs = cand.knobs
    sims = 0
    best: dict[str, Any] = {"error_fit": math.inf}

    last = {"error": math.inf}

    def consider(values: dict[str, float]) -> np.ndarray | None:
        nonlocal sims, best
        sims += 1
        out = _evaluate(cand.effect, values)
        last["error"] = math.inf if out is None else out[1]
        if out is None:
            return None
        r, e_fit, e_held, _ = out
        if e_fit < best["error_fit"]:
            best = {"params": dict(values), "error_fit": e_fit, "error_after": e_held}
        return r

    if start is None:
        k0 = knobs[0]
        for u in np.linspace(k0.to_u(k0.lo), k0.to_u(k0.hi), opt.scan):
            consider({k0.name: k0.from_u(float(u)), **{k.name: k.default for k in knobs[1:]}})
    else:
        best = dict(start)
    jac_info: dict[str, float] = {}
    if refine and "params" in best:
        # a finer scan around the best point first: some parameters move an integer
        # quantity (a line's delay in exchange steps), which least squares cannot see
        k0 = knobs[0]
        u_b = k0.to_u(best["params"][k0.name])
        # one coarse-scan spacing either side, so the true value is inside whatever point won
        span = (k0.to_u(k0.hi) - k0.to_u(k0.lo)) / max(opt.scan - 1, 1)
        centre = dict(best["params"])
        local_step = 2.0 * span / max(opt.local_scan - 1, 1)
        for u in np.linspace(u_b - span, u_b + span, opt.local_scan):
            if k0.to_u(k0.lo) <= u <= k0.to_u(k0.hi):
                consider({**centre, k0.name: k0.from_u(float(u))})
        u0 = np.array([k.to_u(min(max(best["params"][k.name], k.lo), k.hi)) for k in knobs])
        lo = np.array([k.to_u(k.lo) for k in knobs])
        hi = np.array([k.to_u(k.hi) for k in knobs])
        u0 = np.clip(u0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        n_fit = None

        def fun(u: np.ndarray) -> np.ndarray:
            nonlocal n_fit
            r = consider({k.name: k.from_u(float(x)) for k, x in zip(knobs, u, strict=True)})
            if r is None:
                return np.full(n_fit or 1, 1e6)
            n_fit = r.size
            return r

        try:
            sol = least_squares(fun, u0, bounds=(lo, hi), x_scale=(hi - lo) / 10.0,
                                diff_step=1e-3, max_nfev=opt.max_nfev, method="trf")
            J = sol.jac
            dof = max(sol.fun.size - len(knobs), 1)
            s2 = float(sol.fun @ sol.fun) / dof
            cov = np.linalg.pinv(J.T @ J) * s2
            for k, x, var in zip(knobs, sol.x, np.diag(cov), strict=True):
                sd_u = math.sqrt(max(var, 0.0))
                # in the parameter's own unit (log-space: relative x value)
                jac_info[k.name] = k.from_u(float(x)) * sd_u if k.log else sd_u
        except (ValueError, np.linalg.LinAlgError) as exc:
            best["fit_note"] = f"refinement stopped: {exc}"
        # polish each parameter with a bounded scalar search on the fit error: near the
        # optimum the error is V-shaped (an event's timing moves linearly with a parameter),
        # and finite-difference least squares can stop short of its bottom
        for k in knobs:
            if "params" not in best:
                break
            u_best = k.to_u(best["params"][k.name])
            span = local_step if k is knobs[0] else (0.15 if k.log else 0.05 * (k.hi - k.lo))
            lo_u, hi_u = max(k.to_u(k.lo), u_best - span), min(k.to_u(k.hi), u_best + span)
            if hi_u <= lo_u:
                continue
            fixed = dict(best["params"])

            def err(u: float, _k: Knob = k, _fixed: dict = fixed) -> float:
                consider({**_fixed, _k.name: _k.from_u(u)})
                return last["error"]

            minimize_scalar(err, bounds=(lo_u, hi_u), method="bounded",
                            options={"xatol": 2e-4 * max(abs(u_best), 1e-12) if not k.log
                                     else 2e-4, "maxiter": 20})
        if _TARGET.replayed:  # the command's timing within one logger sample, last
            period = 1.0 / _TARGET.measured.signals["valve/command"].rate
            params = {k: v for k, v in best["params"].items() if k != SHIFT}
            for frac in (0.25, 0.5, 0.75):
                consider({**params, SHIFT: -frac * period})
    best.update(effect=cand.effect, sims=sims, seconds=round(time.perf_counter() - t0, 2),
                uncertainty=jac_info, refined=refine, explanation=cand.explanation,
                signature=cand.signature)
    return best


def _fit_task(args) -> dict[str, Any]:
    return _fit(*args)


@dataclass
class Diagnosis:
    baseline: Comparison
    ranking: list[dict[str, Any]]
    verdict: str
    summary: str
    noise_floor: dict[str, float]
    timings: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict,
            "summary": self.summary,
            "error_before": self.baseline.metrics["error"],
            "error_unit": self.baseline.metrics["error_unit"],
            "noise_floor": self.noise_floor,
            "ranking": self.ranking,
            "failure_windows": self.baseline.windows,
            "timing": self.timings,
        }


def diagnose(measured, cfg: RigConfig, options: DiagnoseOptions | None = None,
             compare_options: CompareOptions | None = None, progress: bool = False
             ) -> Diagnosis:
    """Fit every candidate effect to ``measured`` and rank them (see the module doc)."""
    opt = options or DiagnoseOptions()
    t_start = time.perf_counter()
    base = compare(measured, cfg, compare_options)
    target = base.evaluation.target
    blocks = np.floor(target.grid / opt.block).astype(int)
    masks = (blocks % 2 == 0, blocks % 2 == 1)
    _init(target, masks)
    e_before_held = base.evaluation.error(masks[1])
    cands = candidates(cfg, opt)
    noise = {n: v for n, v in target.noise.items()}
    adequate = base.metrics["error"] <= opt.adequate and not base.windows
    workers = opt.workers or os.cpu_count() or 1

    def log(msg: str) -> None:
        if progress:
            print(f"  {msg}", file=sys.stderr, flush=True)

    log(f"baseline error {base.metrics['error']:.3g} noise floors; {len(cands)} candidates, "
        f"{workers} workers")
    if adequate:  # nothing to explain: no candidate is fitted
        return Diagnosis(base, [], "adequate",
                         f"the model is adequate: its error is {base.metrics['error']:.3g} "
                         "noise floors and no failure window is open; no candidate was fitted",
                         noise, {"total_s": round(time.perf_counter() - t_start, 2),
                                 "workers": workers, "candidates": len(cands),
                                 "simulations": 0})
    ctx = get_context("fork")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init,
                             initargs=(target, masks)) as pool:
        scans = []
        for res in pool.map(_fit_task, [(c, opt, False) for c in cands]):
            scans.append(res)
            log(f"scanned {res['effect']:28s} error {res.get('error_after', math.inf):10.4g}")
        order = sorted(range(len(cands)), key=lambda i: scans[i].get("error_fit", math.inf))
        top = [i for i in order[: opt.refine] if "params" in scans[i]]
        refined = list(pool.map(_fit_task, [(cands[i], opt, True, scans[i]) for i in top]))
        for i, res in zip(top, refined, strict=True):
            res["sims"] += scans[i]["sims"]
            res["seconds"] += scans[i]["seconds"]
            scans[i] = res
            log(f"refined {res['effect']:28s} error {res.get('error_after', math.inf):10.4g}")
    ranking = []
    for res in scans:
        if "params" not in res:
            continue
        ranking.append({
            "effect": res["effect"],
            "error_before": round(e_before_held, 4),
            "error_after": round(res["error_after"], 4),
            "error_removed_percent": round(100 * (1 - res["error_after"] / e_before_held), 2)
            if e_before_held > 0 else 0.0,
            "params": {k: float(f"{v:.6g}") for k, v in res["params"].items() if k != SHIFT},
            "command_shift_s": float(f"{res['params'].get(SHIFT, 0.0):.4g}"),
            "uncertainty": {k: float(f"{v:.3g}") for k, v in res.get("uncertainty", {}).items()},
            "refined": res["refined"],
            "sims": res["sims"],
            "seconds": res["seconds"],
            "explanation": res["explanation"],
            "signature": res["signature"],
        })
    ranking.sort(key=lambda r: r["error_after"])
    # which baseline failure windows the leading candidates fix
    for entry in ranking[: opt.refine]:
        out = _evaluate(entry["effect"], {**entry["params"], SHIFT: entry["command_shift_s"]})
        if out is None:
            continue
        ev = out[3]
        fixed = []
        new_windows = failure_windows(ev, phases(ev))
        for i, w in enumerate(base.windows):
            still = any(n["signal"] == w["signal"] and n["t_start"] <= w["t_end"]
                        and n["t_end"] >= w["t_start"] for n in new_windows)
            if not still:
                fixed.append(i)
        entry["fixes_windows"] = fixed
        entry["error_after_full_run"] = round(ev.error(), 4)
    best = ranking[0] if ranking else None
    if adequate:
        verdict = "adequate"
        summary = (f"the model is adequate: its error is {base.metrics['error']:.3g} noise "
                   f"floors and no failure window is open")
    elif best and best["error_after"] <= opt.explained:
        verdict = "explained"
        summary = (f"missing effect: {best['effect']} ({best['explanation']}); it brings the "
                   f"held-out error from {e_before_held:.3g} to {best['error_after']:.3g} "
                   f"noise floors")
    elif best and best["error_after"] < 0.5 * e_before_held:
        verdict = "partly explained"
        summary = (f"{best['effect']} removes {best['error_removed_percent']:.0f} % of the "
                   f"error, but {best['error_after']:.3g} noise floors remain: something else "
                   f"is missing as well")
    else:
        verdict = "not in library"
        summary = ("no candidate explains the error: the missing effect is not in the "
                   "library yet (see the failure windows for its signature)")
    timings = {"total_s": round(time.perf_counter() - t_start, 2), "workers": workers,
               "candidates": len(cands), "simulations": sum(r["sims"] for r in ranking)}
    return Diagnosis(base, ranking, verdict, summary, noise, timings)


def apply(cfg: RigConfig, entry: dict[str, Any], path) -> RigConfig:
    """``cfg`` with the ranked effect enabled at its fitted values, written to ``path``."""
    new = cfg.with_effect(entry["effect"], True, **entry["params"])
    notes = new.raw.get("notes") or []
    notes = [*list(notes), f"{entry['effect']} enabled by hydrig diagnose --apply "
             f"(fitted: {entry['params']})"]
    new.raw["notes"] = notes
    new.dump(path)
    new.source = str(path)
    return new
