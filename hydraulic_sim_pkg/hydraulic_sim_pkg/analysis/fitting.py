"""The search for a candidate's parameters (global stage, refinement, least squares, polish)
and the choice of the candidates to refine (see :mod:`.diagnose`, steps 1-2).

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import least_squares, minimize

from ..physics.effects import registry
from . import state
from .breakaway import fit_breakaway
from .candidate import _resolved, fmt_values, parts
from .evaluation import SHIFT, _rank_key
from .force_balance import balance_fit
from .nesting import _nested_starts, prefer_nested
from .significance import part_score

if TYPE_CHECKING:
    from .candidate import Candidate, DiagnoseOptions, Knob
    from .evaluation import _Sims


class _Fit:
    """The search for one candidate's parameters (module doc, steps 1-2)."""

    def __init__(self, cand: Candidate, opt: DiagnoseOptions, objective: str = "fit") -> None:
        self.cand, self.opt = cand, opt
        #: "fit": the error on the fitted blocks (the ranking's fits); "all": on the whole
        #: run (the values that are applied, once the ranking is made)
        self.objective = objective
        self.sims = 0
        self.seconds = 0.0  # CPU seconds of this candidate's simulations
        self.best: dict[str, Any] = {"error_fit": math.inf}
        self.uncertainty: dict[str, float] = {}
        self.refined = False
        self.jac: np.ndarray | None = None  # of the fit residual in search space, at the LSQ end
        self.tried: dict[tuple[float, tuple], float] = {}
        #: every simulated point with its per-bin squared error (the consistency check)
        self.history: list[tuple[dict[str, float], np.ndarray]] = []

    def record(self, points: list[dict[str, float]], outs: list) -> list:
        """Book simulations run at ``points``; keep the best; return their residuals."""
        residuals = []
        for values, out in zip(points, outs, strict=True):
            self.sims += 1
            if out is None:
                residuals.append(None)
                continue
            r, e_fit, e_held, e_all, cpu, bins = out
            self.seconds += cpu
            if bins is not None:
                self.history.append((dict(values), bins))
            if self.objective == "all":
                e_fit = e_all
            k0 = self.cand.knobs[0].name
            if k0 in values:  # first parameter in search space -> fit error, per setting
                rest = tuple(sorted((n, v) for n, v in values.items() if n != k0))
                self.tried[(self.cand.knobs[0].to_u(values[k0]), rest)] = e_fit
            if e_fit < self.best["error_fit"]:
                self.best = {"params": dict(values), "error_fit": e_fit, "error_after": e_held,
                             "error_all": e_all, "bins": bins}
            residuals.append((r, e_fit))
        return residuals

    def run(self, sims: _Sims, points: list[dict[str, float]]) -> list:
        return self.record(points, sims.map(self.cand.effect, points))

    def scan_points(self) -> list[dict[str, float]]:
        """The global stage: one parameter by a coarse scan over its range; several by a
        Latin hypercube over all their ranges (``lhs`` points per parameter, seeded), so no
        parameter is judged at a default; knobs beyond ``n_new`` (an effect already fitted
        in a combination) stay at their values."""
        new, rest = self.cand.knobs[: self.cand.n_new], self.cand.knobs[self.cand.n_new:]
        fixed = {k.name: k.default for k in rest}
        k0 = new[0]
        if len(new) == 1:
            return [{k0.name: k0.from_u(float(u)), **fixed}
                    for u in np.linspace(k0.to_u(k0.lo), k0.to_u(k0.hi), self.opt.scan)]
        from scipy.stats import qmc

        n = self.opt.lhs * min(len(new), 3)
        z = qmc.LatinHypercube(d=len(new), seed=len(new) * 7919 + n).random(n)
        pts = [{k.name: k.default for k in new} | fixed]  # the library's defaults too
        for row in z:
            pts.append({k.name: k.from_u(k.to_u(k.lo) + float(x) * (k.to_u(k.hi) -
                                                                      k.to_u(k.lo)))
                        for k, x in zip(new, row, strict=True)} | fixed)
        return pts

    def hint_search(self, sims: _Sims, resolution: float = 0.05) -> None:
        """From each of the candidate's hints (:mod:`.hints`; the rest at their defaults),
        every other new parameter in turn over its whole range (``scan`` points), then
        again over one spacing either side of the best, until the spacing is below
        ``resolution`` in search space (5 % in a log-space parameter; at most three
        rounds), the others at the best so far: the basin a hint puts the search in can be
        narrow in the other parameters (a return conductance 8 % off doubles the error of
        the right contact), narrower than a coarse scan's spacing."""
        new = self.cand.knobs[: self.cand.n_new]
        for hint in self.cand.hints:
            if not any(k.name in hint for k in new):
                continue
            # (a hint may restart a knob already fitted, too: _add_force_hints)
            point = {k.name: k.default for k in self.cand.knobs} | {
                k.name: min(max(float(hint[k.name]), k.lo), k.hi) for k in self.cand.knobs
                if k.name in hint}
            self.run(sims, [point])
            for k in (k for k in new if k.name not in hint):
                lo_u, hi_u = k.to_u(k.lo), k.to_u(k.hi)
                for _ in range(3):
                    us = np.linspace(lo_u, hi_u, self.opt.scan)
                    outs = self.run(sims, [point | {k.name: k.from_u(float(u))} for u in us])
                    errs = [o[1] if o is not None else math.inf for o in outs]
                    best = int(np.argmin(errs))
                    point = point | {k.name: k.from_u(float(us[best]))}
                    span = (hi_u - lo_u) / max(self.opt.scan - 1, 1)
                    if span <= resolution:
                        break
                    lo_u = max(k.to_u(k.lo), float(us[best]) - span)
                    hi_u = min(k.to_u(k.hi), float(us[best]) + span)

    def vertex_points(self) -> list[dict[str, float]]:
        """The vertex of a parabola through the first parameter's best three points so far
        (squared fit error against the parameter in search space), the others at the best
        point's values: exact for an effect whose residual is linear in its parameter (an
        offset, a gain), a good step for a smooth basin narrower than the scan's spacing."""
        if "params" not in self.best or not self.tried:
            return []
        k0 = self.cand.knobs[0]
        rest = {n: v for n, v in self.best["params"].items() if n != k0.name}
        pts = sorted((u, e) for (u, r), e in self.tried.items()
                     if r == tuple(sorted(rest.items())))
        if len(pts) < 3:
            return []
        i = min(range(len(pts)), key=lambda j: pts[j][1])
        i = min(max(i, 1), len(pts) - 2)
        (u1, e1), (u2, e2), (u3, e3) = pts[i - 1], pts[i], pts[i + 1]
        y1, y2, y3 = e1 * e1, e2 * e2, e3 * e3
        den = (u1 - u2) * (u1 - u3) * (u2 - u3)
        a = (u3 * (y2 - y1) + u2 * (y1 - y3) + u1 * (y3 - y2)) / den if den else 0.0
        b = (u3 * u3 * (y1 - y2) + u2 * u2 * (y3 - y1) + u1 * u1 * (y2 - y3)) / den if den else 0.0
        if a <= 0.0:  # no minimum between them: halfway towards the better neighbour
            u = 0.5 * (u2 + (u1 if e1 < e3 else u3))
        else:
            u = min(max(-b / (2.0 * a), u1), u3)
        if any(abs(u - q) < 1e-12 * max(1.0, abs(u)) for q, _ in pts):
            return []
        return [{**rest, k0.name: k0.from_u(u)}]

    def sweep(self, sims: _Sims, passes: int = 2) -> None:
        """Each parameter over its whole range in turn (``scan`` points, the others at the
        best point so far), ``passes`` times: with many parameters (a telescopic stage
        geometry marked unknown) a Latin hypercube of a few dozen points leaves most of
        the space unseen, and a stage stroke that is far off puts the least squares into
        the wrong stage order, a local minimum it does not leave."""
        for _ in range(passes):
            for k in self.cand.knobs[: self.cand.n_new]:
                base = dict(self.best["params"])
                self.run(sims, [{**base, k.name: k.from_u(float(u))}
                                for u in np.linspace(k.to_u(k.lo), k.to_u(k.hi),
                                                     self.opt.scan)])

    def local_points(self) -> list[dict[str, float]]:
        """A finer scan of the first parameter over one coarse spacing either side of the
        best scan point (so the true value is inside whatever point won): some parameters
        move an integer quantity (a line's delay in exchange steps), which least squares
        cannot see."""
        if "params" not in self.best:
            return []
        self.refined = True
        k0 = self.cand.knobs[0]
        u_b = k0.to_u(self.best["params"][k0.name])
        span = self._spacing()
        centre = dict(self.best["params"])
        return [{**centre, k0.name: k0.from_u(float(u))}
                for u in np.linspace(u_b - span, u_b + span, self.opt.local_scan)
                if k0.to_u(k0.lo) <= u <= k0.to_u(k0.hi)]

    def _spacing(self) -> float:
        k0 = self.cand.knobs[0]
        return (k0.to_u(k0.hi) - k0.to_u(k0.lo)) / max(self.opt.scan - 1, 1)

    def refine(self, sims: _Sims, polish: bool = True) -> None:
        """Least squares from the best point so far (Jacobian columns in parallel), a scalar
        polish of each parameter (unless ``polish`` is False: :meth:`finish` does it later,
        for the candidates still in contention), and the command's sub-sample timing."""
        if "params" not in self.best:
            return
        opt, knobs = self.opt, self.cand.knobs
        if self.cand.n_new > 3 and "+" not in self.cand.effect:
            self.sweep(sims)
        lo = np.array([k.to_u(k.lo) for k in knobs])
        hi = np.array([k.to_u(k.hi) for k in knobs])
        u0 = np.array([k.to_u(min(max(self.best["params"][k.name], k.lo), k.hi))
                       for k in knobs])
        u0 = np.clip(u0, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        n_fit = [1]
        cache: dict[tuple[float, ...], np.ndarray] = {}

        def values_at(u: np.ndarray) -> dict[str, float]:
            return {k.name: k.from_u(float(x)) for k, x in zip(knobs, u, strict=True)}

        def residual(out) -> np.ndarray:
            if out is None:
                return np.full(n_fit[0], 1e6)
            n_fit[0] = out[0].size
            return out[0]

        def fun(u: np.ndarray) -> np.ndarray:
            key = tuple(u.tolist())
            if key not in cache:
                cache[key] = residual(self.run(sims, [values_at(u)])[0])
            return cache[key]

        def jac(u: np.ndarray) -> np.ndarray:
            # forward differences as scipy's '2-point' with diff_step 1e-3 (a step that
            # would leave the bounds goes the other way), all columns simulated at once
            f0 = fun(u)
            steps = 1e-3 * np.where(u >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(u))
            steps = np.copysign(np.maximum(np.abs(steps), _whole_step_u(knobs, u,
                                                                         self.cand)), steps)
            steps = np.where(u + steps > hi, -steps, steps)
            steps = (u + steps) - u  # exactly representable
            pts = [u + np.eye(u.size)[i] * steps[i] for i in range(u.size)]
            outs = self.run(sims, [values_at(p) for p in pts])
            J = np.empty((f0.size, u.size))
            for i, out in enumerate(outs):
                fi = residual(out)
                J[:, i] = (fi - f0) / steps[i] if fi.size == f0.size else 0.0
            return J

        try:
            sol = least_squares(fun, u0, jac=jac, bounds=(lo, hi), x_scale=(hi - lo) / 10.0,
                                max_nfev=opt.max_nfev, method="trf")
            J = sol.jac
            self.jac = np.asarray(J)
            dof = max(sol.fun.size - len(knobs), 1)
            s2 = float(sol.fun @ sol.fun) / dof
            cov = np.linalg.pinv(J.T @ J) * s2
            for k, x, var in zip(knobs, sol.x, np.diag(cov), strict=True):
                sd_u = math.sqrt(max(var, 0.0))
                # in the parameter's own unit (log-space: relative x value)
                self.uncertainty[k.name] = k.relative_scale(k.from_u(float(x))) * sd_u
        except (ValueError, np.linalg.LinAlgError) as exc:
            self.best["fit_note"] = f"refinement stopped: {exc}"
        if polish:
            self.finish(sims)
        else:
            self.shift(sims)

    def finish(self, sims: _Sims) -> None:
        """The polish after the least squares, and the command's timing once more."""
        self.polish(sims, 2.0 * self._spacing() / max(self.opt.local_scan - 1, 1))
        self.whole_steps(sims)
        self.shift(sims)

    def whole_steps(self, sims: _Sims, reach: int = 3) -> None:
        """A parameter the model counts in whole exchange steps (``Effect.stepped_params``:
        a delay) leaves an error that is flat within a step and jumps between steps, not
        monotone a few steps out (line transients at another phase): the polish can stop
        one step off (34.7 noise floors against 1.2). The whole steps within ``reach`` of
        the best point are tried, all at once, at the best point's command timing and at
        the default one (a sub-sample shift of the replayed command, fitted while the delay
        was a step off, can move the command's edge across an exchange step: then no whole
        step matches at that shift)."""
        if "params" not in self.best:
            return
        h = float(state._TARGET.config.get("exchange_step", 1e-3))
        base = dict(self.best["params"])
        shifts = [base] + ([{**base, SHIFT: state._TARGET.options.command_shift}]
                           if SHIFT in base else [])
        pts = []
        for k in self.cand.knobs:
            name, _, param = k.name.rpartition(":")
            if param not in registry.get(name or self.cand.effect).stepped_params:
                continue
            n0 = round(base[k.name] / h)
            pts += [{**b, k.name: min(max(n * h, k.lo), k.hi)} for b in shifts
                    for n in range(n0 - reach, n0 + reach + 1) if n >= 0]
        if pts:
            self.run(sims, pts)

    def polish(self, sims: _Sims, first_span: float) -> None:
        """Each parameter in turn (``passes`` times when there are several), by a grid that
        closes in on the best point (``polish`` points a round, all simulated at once): near
        the optimum the error can be V-shaped (an event's timing moves linearly with a
        parameter) or stepped (a delay counted in exchange steps), where finite-difference
        least squares stops short."""
        opt, knobs = self.opt, self.cand.knobs
        # a stage geometry or effects fitted together: the budget grows with each parameter,
        # so one pass of shorter polishes (the joint least squares did the coupled part)
        many = len(knobs) > 3 or "+" in self.cand.effect
        if len(knobs) > 1 and self.jac is not None:
            self.polish_valleys(sims)
        if 1 < len(knobs) <= 3 and not many and self.best["error_fit"] > opt.explained:
            self.simplex(sims)
        for _ in range(opt.passes if 1 < len(knobs) <= 3 and not many else 1):
            for k in knobs:
                u_best = k.to_u(self.best["params"][k.name])
                span = first_span if k is knobs[0] else (0.15 if k.log else
                                                         0.05 * (k.hi - k.lo))
                last: list[tuple[float, float]] = []
                for _ in range(opt.polish_rounds // 2 if many else opt.polish_rounds):
                    lo_u = max(k.to_u(k.lo), u_best - span)
                    hi_u = min(k.to_u(k.hi), u_best + span)
                    if hi_u <= lo_u:
                        break
                    fixed = dict(self.best["params"])
                    us = [float(u) for u in np.linspace(lo_u, hi_u, opt.polish)]
                    outs = self.run(sims, [{**fixed, k.name: k.from_u(u)} for u in us])
                    last = [(u, o[1]) for u, o in zip(us, outs, strict=True) if o is not None]
                    u_best = k.to_u(self.best["params"][k.name])
                    span = 2.0 * (hi_u - lo_u) / (opt.polish - 1)
                self._vertex(sims, k, last)

    def _vertex(self, sims: _Sims, k: Knob, points: list[tuple[float, float]]) -> None:
        """One more point of ``k``: the vertex of the parabola through the best of the last
        polish round and its two neighbours (squared error against the parameter). A smooth
        effect's error is quadratic near its optimum, and some are steep there (1e-3 off in
        an air fraction of 3.6 % costs two noise floors in the position): the grid alone
        stops one spacing short."""
        pts = sorted(points)
        if len(pts) < 3 or "params" not in self.best:
            return
        i = min(range(len(pts)), key=lambda j: pts[j][1])
        if i == 0 or i == len(pts) - 1:
            return  # the best is on the round's edge: no bracket
        (u1, e1), (u2, e2), (u3, e3) = pts[i - 1], pts[i], pts[i + 1]
        y1, y2, y3 = e1 * e1, e2 * e2, e3 * e3
        den = (u1 - u2) * (u1 - u3) * (u2 - u3)
        if den == 0.0:
            return
        a = (u3 * (y2 - y1) + u2 * (y1 - y3) + u1 * (y3 - y2)) / den
        b = (u3 * u3 * (y1 - y2) + u2 * u2 * (y3 - y1) + u1 * u1 * (y2 - y3)) / den
        if a <= 0.0:
            return
        u = -b / (2.0 * a)
        if not (u1 < u < u3) or abs(u - u2) < 1e-9 * (u3 - u1):
            return
        self.run(sims, [{**self.best["params"], k.name: k.from_u(u)}])

    def simplex(self, sims: _Sims) -> None:
        """Nelder-Mead over all parameters (search space scaled to each range), when a
        multi-parameter fit is still above the noise: it follows a narrow diagonal valley
        that neither least squares nor one-parameter polishing can."""
        knobs = self.cand.knobs
        lo = np.array([k.to_u(k.lo) for k in knobs])
        hi = np.array([k.to_u(k.hi) for k in knobs])
        width = hi - lo
        rest = {n: v for n, v in self.best["params"].items()
                if n not in {k.name for k in knobs}}

        def err(z: np.ndarray) -> float:
            u = np.clip(lo + z * width, lo, hi)
            out = self.run(sims, [{**rest, **{k.name: k.from_u(float(x))
                                              for k, x in zip(knobs, u, strict=True)}}])[0]
            return math.inf if out is None else out[1]

        z0 = np.array([(k.to_u(self.best["params"][k.name]) - a) / w
                       for k, a, w in zip(knobs, lo, width, strict=True)])
        simplex = [z0] + [z0 + 0.02 * np.eye(len(knobs))[i] for i in range(len(knobs))]
        # converged when the simplex' errors agree to 0.1 % (far above the noise, an
        # absolute tolerance is never met and the whole budget goes)
        fatol = 1e-3 * max(float(self.best["error_fit"]), 1.0)
        minimize(err, z0, method="Nelder-Mead",
                 options={"initial_simplex": np.array(simplex), "maxfev": self.opt.simplex,
                          "xatol": 1e-5, "fatol": fatol})

    def polish_valleys(self, sims: _Sims) -> None:
        """Along the principal directions of the least-squares Jacobian (in search space
        scaled to each parameter's range), the flattest first: two parameters that trade
        against each other (a seal's base force and its pressure coefficient) leave a long
        valley that polishing one parameter at a time crawls along."""
        opt, knobs = self.opt, self.cand.knobs
        lo = np.array([k.to_u(k.lo) for k in knobs])
        hi = np.array([k.to_u(k.hi) for k in knobs])
        width = hi - lo
        jz = self.jac * width  # d residual / d (u / width)
        _, vecs = np.linalg.eigh(jz.T @ jz)
        # eigh: ascending, the flattest direction first (the three flattest of a geometry)
        rounds = opt.polish_rounds // 2 if "+" in self.cand.effect else opt.polish_rounds
        for i in range(min(len(knobs), 3)):
            d = vecs[:, i] * width
            span = 0.25
            for _ in range(rounds):
                u0 = np.array([k.to_u(self.best["params"][k.name]) for k in knobs])
                rest = {n: v for n, v in self.best["params"].items()
                        if n not in {k.name for k in knobs}}
                pts = []
                for t in np.linspace(-span, span, opt.polish):
                    u = np.clip(u0 + t * d, lo, hi)
                    pts.append({**rest, **{k.name: k.from_u(float(x))
                                           for k, x in zip(knobs, u, strict=True)}})
                self.run(sims, pts)
                span = 2.0 * 2.0 * span / (opt.polish - 1)

    def place_scan(self, sims: _Sims, fine: int = 9) -> None:
        """Each parameter that places the effect's signature in the run
        (``Effect.placed_params``: a telescopic contact) by a linear scan from its lower
        bound to its declared span above the larger of its best and its hinted value, at
        the declared spacing (moved with what the effect keeps relative to it,
        ``Effect.placed``: the stage ends), then ``fine`` points over one spacing either
        side of the best. Run by the values applied (on the whole run): the fit sees the
        even blocks only, and a place in a held-out block (a contact reached before the
        first block boundary, 0.5 s after the logger's start) leaves it on the valley the
        later places allow; the hint, read off the baseline residual, can be thrown by the
        motion-start transient (hose friction on the distributed-line generator: 0.4 mm
        read for 5.9 mm)."""
        if "params" not in self.best or state._TARGET is None:
            return
        names = self.cand.effect.split("+")
        knobs = {k.name: k for k in self.cand.knobs}
        for name in names:
            cls = registry.get(name)
            pre = f"{name}:" if len(names) > 1 else ""
            free = frozenset(n[len(pre):] for n in knobs if n.startswith(pre))
            for param, (span, step) in cls.placed_params.items():
                k = knobs.get(pre + param)
                if k is None or not step > 0.0:
                    continue
                hinted = [float(h[param]) for h in self.cand.hints if param in h]
                top = min(k.hi, max([float(self.best["params"][k.name]), *hinted]) + span)
                n = int(min(max((top - k.lo) / step, 1.0), 80.0)) + 1
                grid = np.linspace(k.lo, top, n)
                self.run(sims, self._placed(name, param, free, [float(v) for v in grid]))
                at = float(self.best["params"][k.name])
                gap = float(grid[1] - grid[0]) if n > 1 else step
                self.run(sims, self._placed(name, param, free, [float(v) for v in np.linspace(
                    max(k.lo, at - gap), min(k.hi, at + gap), fine)]))

    def _placed(self, name: str, param: str, free: frozenset[str], values: list[float]
                ) -> list[dict[str, float]]:
        """The best point so far with effect ``name``'s placed ``param`` moved to each of
        ``values`` (``Effect.placed``; each knob clipped to its bounds)."""
        knobs = {k.name: k for k in self.cand.knobs}
        pre = f"{name}:" if "+" in self.cand.effect else ""
        base = dict(self.best["params"])
        config = state._TARGET.config
        given = _resolved(name, parts(self.cand.effect, {
            n: v for n, v in base.items() if n != SHIFT}, config)[name], config)
        out = []
        for v in values:
            pt = dict(base)
            for q, x in registry.get(name).placed(given, param, v, free).items():
                kq = knobs.get(pre + q)
                if kq is not None:
                    pt[pre + q] = min(max(float(x), kq.lo), kq.hi)
            out.append(pt)
        return out

    def shift(self, sims: _Sims) -> None:
        """The command's timing within one logger sample (when it was replayed)."""
        if state._TARGET.replayed:
            period = 1.0 / state._TARGET.measured.signals["valve/command"].rate
            params = {k: v for k, v in self.best["params"].items() if k != SHIFT}
            self.run(sims, [{**params, SHIFT: -frac * period} for frac in (0.25, 0.5, 0.75)])

    def at_bounds(self) -> list[str]:
        """Fitted parameters that ended on a bound of their search range: the run does not
        identify them (or the range is too narrow), whatever their uncertainty says."""
        out = []
        for k in self.cand.knobs:
            v = self.best.get("params", {}).get(k.name)
            if v is not None and min(abs(k.to_u(v) - k.to_u(k.lo)),
                                     abs(k.to_u(v) - k.to_u(k.hi))) < 1e-6 * max(
                                         1.0, abs(k.to_u(k.hi) - k.to_u(k.lo))):
                out.append(k.name)
        return out

    def result(self) -> dict[str, Any]:
        return {**self.best, "effect": self.cand.effect, "sims": self.sims,
                "seconds": round(self.seconds, 2), "uncertainty": self.uncertainty,
                "at_bound": self.at_bounds() if self.refined else [],
                "refined": self.refined, "explanation": self.cand.explanation,
                "signature": self.cand.signature, "history": self.history}


def _leaders(fits: list[_Fit], opt: DiagnoseOptions,
             ref_bins: np.ndarray | None = None) -> list[_Fit]:
    """Candidates worth refining, best first: all with a fitted point, except that once the
    best one is within ``clear`` noise floors, those more than ``refine_factor`` times
    worse are dropped (they cannot overtake a candidate that already explains the run)."""
    order = sorted((f for f in fits if "params" in f.best), key=lambda f: f.best["error_fit"])
    if order and order[0].best["error_fit"] <= opt.clear:
        lead = order[0].best["error_fit"]
        order = [f for f in order if f.best["error_fit"] <= opt.refine_factor * lead]
    elif state._PARTS is not None and order:
        # far from the noise (a model-form mismatch dominates the sum of squares): the
        # candidates best by what they leave of every part of the run come first, then the
        # best by the sum of squares, alternately
        base_bins, counts, fit_blocks, _ = state._PARTS
        if ref_bins is not None:  # a forward-selection step: judged against what is left
            base_bins = ref_bins
        by_part = sorted(order, key=lambda f: part_score(
            base_bins, f.best["bins"], counts, fit_blocks)[0]
            if f.best.get("bins") is not None else math.inf)
        mixed: list[_Fit] = []
        for a, b in zip(by_part, order, strict=True):
            for f in (a, b):
                if f not in mixed:  # (a is b when both orders agree)
                    mixed.append(f)
        order = mixed
    return order


def held_out_best(fits: list[_Fit], top: list[_Fit]) -> list[_Fit]:
    """``top`` (the candidates to refine) and, when it is not among them, the scanned
    candidate with the least held-out error: what is refined is chosen on the fitted
    blocks, and an effect whose signature falls mostly in held-out blocks looks no better
    there than the rest (lumped data, seed 5, a 28.6 ms valve dead time under a sensor
    gain: fitted-block error 205.5 against 200.6-203.4 for the four refined, held-out 234
    against 323-512; never refined, it could not be selected)."""
    scanned = [f for f in fits if "params" in f.best]
    if not scanned:
        return top
    best = min(scanned, key=lambda f: f.best["error_after"])
    return top if best in top else [*top, best]


def _whole_step_u(knobs: list[Knob], u: np.ndarray, cand: Candidate) -> np.ndarray:
    """Per knob, the least finite-difference step in search space that moves a parameter
    counted in whole exchange steps (``Effect.stepped_params``) by one step and a half (0
    for the others): with the usual relative step (1e-3 of a 34 ms dead time: 34 us, a
    thirtieth of a 1 ms step) its Jacobian column is zero, and the least squares cannot
    trade it against a parameter it is coupled with (a pump slip that slows the rod as a
    late valve does)."""
    h = float(state._TARGET.config.get("exchange_step", 1e-3)) if state._TARGET is not None else 0.0
    out = np.zeros(len(knobs))
    for i, k in enumerate(knobs):
        name, _, param = k.name.rpartition(":")
        if h > 0.0 and param in registry.get(name or cand.effect).stepped_params:
            value = k.from_u(float(u[i]))
            out[i] = 1.5 * h / max(k.relative_scale(value), 1e-12)
    return out


def _search(cands: list[Candidate], opt: DiagnoseOptions, sims: _Sims, log,
            ref_bins: np.ndarray | None = None) -> list[dict]:
    """Scan every candidate (all scan simulations at once), then refine the leaders, each
    in its own thread so that their simulations share the pool. ``ref_bins``: the per-bin
    error the leaders are judged against (default: the baseline's; a forward-selection
    step passes what the current selection leaves)."""
    fits = [_Fit(c, opt) for c in cands]
    sims.batch([(f, p) for f in fits for p in f.scan_points()])
    for f in fits:  # from the starting points read off the baseline (hints.py)
        if f.cand.hints:
            f.hint_search(sims)
    for _ in range(opt.steps):  # a parabola through the best three, every candidate at once
        sims.batch([(f, p) for f in fits for p in f.vertex_points()])
    for f in fits:
        log(f"scanned {f.cand.effect:28s} error {f.best.get('error_after', math.inf):10.4g}"
            f" (fit {f.best.get('error_fit', math.inf):.4g})")
    top = held_out_best(fits, _leaders(fits, opt, ref_bins)[: opt.refine])
    sims.batch([(f, p) for f in top for p in f.local_points()])
    for f in top:
        log(f"local scan {f.cand.effect:25s} error {f.best.get('error_after', math.inf):10.4g}"
            f" (fit {f.best['error_fit']:.4g})")
    top = _leaders(top, opt, ref_bins)

    def each(fn, fits_: list[_Fit]) -> None:
        if sims.pool is None:
            for f in fits_:
                fn(f)
        else:
            with ThreadPoolExecutor(max_workers=max(len(fits_), 1)) as threads:
                list(threads.map(fn, fits_))

    each(lambda f: f.refine(sims, polish=False), top)
    # the polish (the larger part of the budget) only for the candidates still in contention
    # after the least squares: the best by what it leaves of every part of the run, and any
    # within 1.5 times its part score
    if len(top) > 1 and state._PARTS is not None:
        ref = state._PARTS[0] if ref_bins is None else ref_bins
        score = {id(f): part_score(ref, f.best["bins"], state._PARTS[1], state._PARTS[2])[0]
                 if f.best.get("bins") is not None else math.inf for f in top}
        order = sorted(top, key=lambda f: score[id(f)])
        lead = score[id(order[0])]
        close = [f for i, f in enumerate(order) if i == 0 or score[id(f)] <= 1.5 * lead]
        if ref_bins is not None and lead > opt.hopeless:  # a selection step that cannot pass
            each(lambda f: f.whole_steps(sims), close)  # (unless a delay is a step off)
            lead = min(part_score(ref, f.best["bins"], state._PARTS[1], state._PARTS[2])[0]
                       for f in close)
            if lead > opt.hopeless:
                log(f"not polished: the best on top of the selection leaves {lead:.3g} of the "
                    f"typical part's error (a step must leave <= {opt.max_part_score_next:g})")
                close = []
        for f in top:
            if f not in close:
                log(f"not polished {f.cand.effect:23s} part score {score[id(f)]:.3g} "
                    f"(best {lead:.3g})")
    else:
        close = top
    each(lambda f: f.finish(sims), close)
    each(lambda f: f.finish(sims), _nested_starts(close, fits, sims, log))
    each(lambda f: balance_fit(f, sims, log), top)  # (friction laws: the steady balance)
    each(lambda f: fit_breakaway(f, sims, log), close)
    each(lambda f: balance_fit(f, sims, log, scan=False),  # (the static level moved it)
         [f for f in close if "breakaway" in f.best])
    for f in top:
        log(f"refined {f.cand.effect:28s} error {f.best.get('error_after', math.inf):10.4g}"
            + (" at " + fmt_values(f.best["params"]) if "params" in f.best else ""))
    results = [f.result() for f in fits]
    # the leader's values for applying: polished once more on the whole run (the ranking
    # stays on held-out data; an event seen only in held-out blocks, such as the end-stop
    # arrival, still deserves the values that match it)
    ranked = [f for f in fits if "params" in f.best]
    order = prefer_nested([(f.cand.effect, f.best.get("bins"), _rank_key(f, ref_bins))
                           for f in ranked], ref_bins, opt, log)
    for pos, (name, note) in enumerate(order):
        res = results[[f.cand.effect for f in fits].index(name)]
        res["order"] = pos
        if note:
            res["nested"] = note
    if ranked:
        lead = next(f for f in ranked if f.cand.effect == order[0][0])  # the ranking's leader
        if lead.refined:
            res = results[fits.index(lead)]

            def applied() -> None:
                final = _Fit(lead.cand, opt, objective="all")
                # from the better of the fit's best and the point a selection step judged it
                # at (selection._footprint_refit: the fit's history point set on every
                # window where it acts)
                starts = [dict(lead.best["params"])]
                if res.get("params") and res["params"] != starts[0]:
                    starts.append(dict(res["params"]))
                final.run(sims, starts)
                if "params" in final.best:
                    final.place_scan(sims)
                    final.polish(sims, 2.0 * final._spacing() / max(opt.local_scan - 1, 1) / 4.0)
                    final.whole_steps(sims)
                    final.shift(sims)
                    fit_breakaway(final, sims, log)
                    balance_fit(final, sims, log)
                    res["applied"] = dict(final.best)
                    res["sims"] += final.sims
                    res["seconds"] = round(res["seconds"] + final.seconds, 2)
                    log(f"applied {lead.cand.effect:28s} error {final.best['error_all']:10.4g} "
                        "(whole run)")
            # the ranking's leader now; a selection step's once it is selected (only then
            # are its values applied: the last step's leader is mostly not significant)
            res["apply"] = applied
            if ref_bins is None:
                res.pop("apply")()
    return results
