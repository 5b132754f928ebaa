"""Which physical effects are missing? Fit every candidate, rank by held-out error, select.

Candidates are the registered effects (``physics.effects.registry``) that the config does not
enable and that have something to act on in the rig. For each:

1. **Global stage.** One fitted parameter: a scan over its physical range (``scan`` points;
   log-spaced when the range spans more than a decade) and ``steps`` parabolic steps (a
   parabola through the best three points; exact for a residual linear in the parameter,
   such as an offset or a gain). Several: a Latin hypercube over all their ranges (``lhs``
   points per parameter, and the library's defaults), so that no parameter is judged with
   the others at their defaults. Parameters the user marks ``unknown`` in the config's
   effect entry are fitted too (a tuple such as the telescopic stage areas element by
   element, from half to twice its value). An effect whose signature places one of its
   parameters in the run adds points there (:mod:`.hints`: the telescopic coupling's
   contact position, where the pressure steps up during the extension), from which each
   of its other parameters is scanned over its range in turn, closing in on the best.
   A level that physics bounds by another (``Effect.excess_params``: a static friction
   force is at least the sliding one) is searched as its excess over it (log space, >= 0),
   so no point is an inverted Stribeck curve and the nested law (no breakaway) is the
   excess' lower end; the ranking's rows give the parameter itself (:func:`physical`).
2. **Refine** the most promising candidates (``refine`` of them; once the best one is within
   ``clear`` noise floors, none ``refine_factor`` times worse than it): a finer scan of the first
   parameter over one coarse spacing either side of the best point (``local_scan``
   points), then bounded least squares
   (``scipy.optimize.least_squares``, trust-region reflective, forward differences, by at
   least 1.5 exchange steps for a delay the model counts in whole steps) over
   their ``fit_params``, started from the best scan point; then a grid polish that closes
   in on the best point, first along the Jacobian's principal directions, then parameter by
   parameter; Nelder-Mead when a multi-parameter fit is still above the noise (narrow
   diagonal valleys); then, when the command was
   replayed, its timing within one logger sample (the baseline parameter a 10 kHz logger
   leaves uncertain: the change happened somewhere in the sample interval before it was
   seen) is tried at a quarter, half and three quarters of a sample earlier.
   A static friction level (``Effect.breakaway_params``) is then taken from the energy of
   the ringing its breakaway excites at the motion onsets, among the values the pointwise
   fit does not reject (:func:`fit_breakaway`: the ringing's phase is the line model's, so
   point by point the true level fits no better than none).
3. **Score on held-out data.** The run is cut into blocks of ``block`` seconds; the fit sees
   the even blocks, the ranking the odd ones, so a candidate is credited only with error it
   removes on samples it was not fitted on. Each block is split into its line transients
   (``event_window`` seconds after a valve switching or an end stop) and the rest, and the
   ranking is by :func:`part_score`: the geometric mean over these parts of the squared
   error a candidate leaves, so that a few transients where the model's form is wrong
   (water hammer no effect removes) cannot outvote an effect that removes the error from
   every other part of the run, as they would in the plain sum of squares.
   A law that a richer one nests (``Effect.nests``: Coulomb in Stribeck, Stribeck and a
   viscous force in LuGre) is ranked ahead of it unless the richer one is significantly
   better on the held-out blocks (:func:`prefer_nested`); the summary names the richer one
   as a look-alike the run cannot separate. Before that, each of the two is tried at the
   other's fitted point (:func:`_nested_starts`).
4. **Uncertainty** of each fitted parameter from the Jacobian at the optimum,
   ``cov = s^2 (J^T J)^-1`` (in noise-floor units, so ``s^2`` is the residual variance).
5. **Values to apply.** The leader's parameters are polished once more on the whole run (the
   ranking stays on held-out data; an event that falls in a held-out block, such as the
   end-stop arrival, still deserves values that match it): ``params_applied`` and
   ``error_after_applied``; ``apply`` writes those.
6. **Forward selection.** A model is never exact, so "the leader's error is at the noise" is
   no test on real data. The leader is *selected* when the typical part of the run keeps at
   most ``max_part_score`` of its squared error at ``confidence`` (a block bootstrap over
   all blocks: the residual is correlated within a block, not across), the whole run's
   error falls, and either the typical part *outside* the line transients passes the same
   test (there the model's form is good: an effect that only helps in the transients may be
   absorbing the form's error), or it removes ``strong_gain`` of all the squared error (and
   ``strong_gain_lower`` with confidence; or, for an effect that acts in a few windows
   only, such as an end cushion, when that bound fails, whatever share of the whole run's
   error it removes (the model's form sets that share elsewhere):
   :func:`localized_evidence` on the bins it acts in, with a value that the run outside
   the line transients asks for, :func:`outside_honoured`). A fit that passes the first
   test but not the
   second is reported as *compensation*; a selected one whose value the transients and the
   rest of the run set differently (:func:`consistency`) carries a note saying so. Then
   every other candidate is screened again on top of the selection (against what it
   leaves), the best ``second`` refitted with all parameters of the chosen effects
   together, and the best is selected by the same test against what is left, with the
   stricter bound ``max_part_score_next`` (what is left is mostly the model's form, and
   compensating fits remove up to ~40 % of it); up to ``max_effects`` effects.
   Stepwise, not only forward (``swap`` alternatives each): a round's choice gives way to
   a refined runner-up that leaves less held-out error, passes the round's test and leaves
   significantly less error outside the line transients (:func:`exchange`); when nothing
   passes on top of a single first choice, the path through such a first-round runner-up
   is screened (:func:`exchange_path`: two look-alikes that each explain a part of the run
   are told apart by what a second effect adds to them); when nothing passes the first
   round alone, pairs are screened on top of the refined fits that lower the run's error
   most (:func:`masked_pair`: two effects hidden together, each fitted alone under the
   other's error, pass as a set, each on top of the other); after a later round adds an
   effect, each earlier choice is tried replaced by the first ranking's best others, the
   set refitted jointly (:func:`swap_step`). The tests are in ``Diagnosis.swaps``.

Verdicts: the model is *adequate* when its error is within ``adequate`` noise floors and no
failure window is open. Otherwise the selected effects *explain* the run when their error is
within ``explained`` noise floors, or when every failure window that remains lies in the
line transients (``event_window`` seconds after a valve switching or an end stop, where hose
and valve dynamics differ most between any model and a rig), is numerical, or is within
``form_tolerance`` (2 %) of the signal's level (:func:`form_ratio`; the structural-mismatch
budget: two careful models of one rig differ by that much in steady levels and speeds):
"explained, with N noise floors of structural mismatch left". Selected effects that leave
failure windows of unknown kind elsewhere are *partly explained*. With nothing selected: *no
effect found* when what remains is of those structural kinds (model form, not a missing
effect), else *not in library* (see the failure windows for its signature). ``mismatch``
attributes every baseline failure window: explained by the selected effects, or remaining,
and of what kind. Where only structural effects (``Effect.structural``: the hoses' wall
friction) are selected, a force that the piston's balance in steady motion still lacks
(:mod:`.remainder`: no line loss gives one) makes it *partly explained* or *not in library*
(:func:`structural_remainder`); the same force starts the friction laws screened on top of
such an effect (:func:`_add_force_hints`) and orders them (:func:`prefer_force_balance`).

Parallel work: every stage hands all the simulations it can run at once to a process pool
(all candidates' scan points together; a local scan's points; a Jacobian's columns), and the
refined candidates run side by side in threads that share the pool, so the cores stay busy
while one candidate's least squares is sequential.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from multiprocessing import get_context
from typing import Any

import numpy as np
from scipy.optimize import least_squares, minimize

from ..errors import ConfigError, SimulationError
from ..physics.effects import registry
from ..sim.config import RigConfig
from ..units import P_ATM
from .compare import CompareOptions, Comparison, Target, compare, failure_windows, phases


@dataclass
class DiagnoseOptions:
    scan: int = 9
    local_scan: int = 9
    refine: int = 4
    steps: int = 2  # parabolic steps after the scan, every candidate
    polish: int = 8  # points per polish round
    polish_rounds: int = 6
    passes: int = 2  # polish passes over the parameters of a multi-parameter effect
    simplex: int = 200  # Nelder-Mead evaluations for a multi-parameter fit still off
    clear: float = 20.0  # noise floors: a leader this good ...
    refine_factor: float = 10.0  # ... stops the refinement of candidates this much worse
    max_nfev: int = 24
    block: float = 0.5  # s
    block_phase: bool = False  # place the blocks so the motion onsets alternate between the
    #                            fitted and the held-out blocks (block_phase())
    adequate: float = 1.5  # noise floors
    explained: float = 1.5  # noise floors
    workers: int = 0  # 0: one per core
    candidates: tuple[str, ...] | None = None  # restrict to these effects
    lhs: int = 9  # global stage of a multi-parameter candidate: this many points per parameter
    event_window: float = 0.4  # s after a valve switching or an end stop: line transients
    settle: float = 0.2  # s: a line transient's low-frequency part has died out by then
    #                      (a deviation that persists longer is judged as the rest of the
    #                      run is, attribute())
    form_tolerance: float = 0.02  # a window left within this share of the signal's level is
    #                               model form, not a missing effect (attribute())
    max_part_score: float = 0.75  # an effect must leave at most this share of the typical
    #                               part's squared error (part_score), with confidence ...
    max_part_score_next: float = 0.5  # the same for the second and third effect
    strong_gain: float = 0.75  # ... outside the transients too, unless it removes this
    strong_gain_lower: float = 0.5  # share of all of it (and this share with confidence)
    consistency_tolerance: float = 0.25  # see consistency()
    confidence: float = 0.95  # ... with this confidence (block bootstrap)
    max_effects: int = 3  # forward selection: at most this many effects together
    second: int = 6  # candidates refined on top of the current selection (all are screened;
    #                  with 4 a viscous force under a valve lag was screened 5th and never
    #                  refined: lumped-generator pairs named both in 3 of 5, with 6 in 7 of 8)
    swap: int = 2  # exchange step (swap_step): each earlier choice is tried replaced by this
    #                many of the first ranking's best candidates not chosen (0: none)
    bootstrap: int = 2000  # resamplings of the held-out blocks
    hopeless: float = 0.8  # a selection step whose best candidate leaves more than this part
    #                        score after the least squares (and the whole steps of a delay)
    #                        is not polished: it needs <= max_part_score_next with confidence
    lookalike_margin: float = 0.05  # runners-up within this of the leader's part score ...
    localized_predict: float = 0.5  # localized evidence (localized_evidence()): on the
    #                                 held-out bins it acts in, the fit removes at least this
    #                                 share of the squared change it makes to the model ...
    localized_removes: float = 0.5  # ... and this share of the error above the noise there
    #                                 (most of what is wrong where it acts: an end cushion's
    #                                 bins hold the end stops' line transients too, where a
    #                                 correct fit leaves ~30 %; lumped data, seed 4: 0.72
    #                                 removed, a cushion or leak fitted to no-effect data
    #                                 0.13-0.18) ...
    localized_footprint: float = 0.5  # ... on a footprint of at most this share of the
    #                                   run's samples (an effect that acts nearly
    #                                   everywhere is judged by the block bootstrap)


@dataclass
class Knob:
    """One fitted parameter: name, bounds, whether fitted in log space; with ``top``, in the
    log of its distance below ``top`` (``u = -ln(top - value)``: an efficiency searched as
    its slip ``1 - eta``, which the physics scales with, across decades)."""

    name: str
    lo: float
    hi: float
    default: float
    log: bool
    top: float | None = None

    def to_u(self, value: float) -> float:
        if self.top is not None:
            return -math.log(max(self.top - value, 1e-300))
        return math.log(value) if self.log else value

    def from_u(self, u: float) -> float:
        if self.top is not None:
            value = self.top - math.exp(-u)
        else:
            value = math.exp(u) if self.log else u
        return min(max(value, self.lo), self.hi)

    def relative_scale(self, value: float) -> float:
        """What one unit of ``u`` is worth in the parameter's unit at ``value`` (log space:
        ``value``; below ``top``: ``top - value``; linear: 1)."""
        if self.top is not None:
            return self.top - value
        return value if self.log else 1.0


@dataclass
class Candidate:
    """An effect to fit (or ``"a+b"``: effects fitted together, knobs named ``"a:param"``);
    the first ``n_new`` knobs are searched globally, the others start at their defaults
    (for a combination: the values already fitted)."""

    effect: str
    knobs: list[Knob]
    explanation: str
    signature: str
    n_new: int = 0
    #: partial points the global stage adds (``hints.scan_hints``: read off the baseline)
    hints: list[dict[str, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.n_new:
            self.n_new = len(self.knobs)


def parts(effect: str, values: dict[str, float], config: RigConfig | None = None
          ) -> dict[str, dict[str, Any]]:
    """``{effect: {param: value}}`` of a (combined) candidate's values; knobs ``param[i]``
    set element ``i`` of a tuple parameter (the rest as the config, or the effect's
    default, gives them)."""
    names = effect.split("+")
    out: dict[str, dict[str, Any]] = {n: {} for n in names}
    for key, v in values.items():
        name, _, param = key.rpartition(":")
        name = name or names[0]
        if param.endswith("]"):
            param, _, index = param[:-1].partition("[")
            if param not in out[name]:
                given = ((config.raw.get("effects") or {}).get(name) or {}).get(param) \
                    if config is not None else None
                base = given if given is not None else \
                    registry.get(name).Params.specs()[param][1]
                out[name][param] = [float(b) for b in base]
            out[name][param][int(index)] = v
        else:
            out[name][param] = v
    for name in names:  # a parameter fitted as an excess over another (Effect.excess_params)
        for param, over in registry.get(name).excess_params.items():
            if param + EXCESS in out[name]:
                out[name][param] = _given(name, over, out[name], config) + \
                    out[name].pop(param + EXCESS)
    return out


EXCESS = "_excess"  # the knob of ``param`` fitted as ``over + excess`` (Effect.excess_params)


def _given(name: str, param: str, values: dict[str, Any], config: RigConfig | None = None
           ) -> float:
    """``param`` of effect ``name``: as fitted in ``values``, else as the config's entry of
    the effect gives it, else the effect's default."""
    if param in values:
        return float(values[param])
    given = ((config.raw.get("effects") or {}).get(name) or {}).get(param) \
        if config is not None else None
    return float(given if given is not None else registry.get(name).Params.specs()[param][1])


def physical(effect: str, values: dict[str, float]) -> dict[str, float]:
    """A fit's ``values`` (knob names) with every excess knob (``Effect.excess_params``)
    replaced by the parameter it sets (``"static_force_excess"`` -> ``"static_force"`` =
    ``coulomb_force`` + the excess): what the effect's parameters are, for the ranking's
    rows and the report."""
    first = effect.split("+")[0]
    out: dict[str, float] = {}
    for key, v in values.items():
        name, sep, param = key.rpartition(":")
        eff = name or first
        if param.endswith(EXCESS) and eff in registry.available():
            base = param[: -len(EXCESS)]
            over = registry.get(eff).excess_params.get(base)
            if over is not None:
                own = {p.rpartition(":")[2]: x for p, x in values.items()
                       if (p.rpartition(":")[0] or first) == eff}
                key, v = f"{name}{sep}{base}", _given(eff, over, own, _TARGET.config
                                                      if _TARGET is not None else None) + v
        out[key] = v
    return out


def _knob(name: str, spec, default: float, below_top: bool = False) -> Knob:
    """The search range of one parameter: its declared bounds, narrowed to a decade either
    side of the default for a positive parameter (searched in log space); one that may be
    zero from a hundredth to ten times its default (log space); one that may be negative,
    linearly within its bounds. ``below_top`` (an effect's ``complement_params``): its
    distance below the upper bound in log space, from a hundredth to ten times the
    default's (an efficiency of 0.9: slips of 0.001 to 0.7, so 0.95 lies between scan
    points 0.94 and 0.97 instead of between 0.86 and 1)."""
    lo = -math.inf if spec.lo is None else float(spec.lo)
    hi = math.inf if spec.hi is None else float(spec.hi)
    if below_top and math.isfinite(hi) and default < hi:
        gap = hi - default
        return Knob(name, max(lo, hi - 10.0 * gap), hi - gap / 100.0, default, True, hi)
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
    from ..physics.effects.base import TARGET_TYPES  # (the one map rig.py attaches by)

    target_types: dict[str, set[str] | None] = {k: set(v) for k, v in TARGET_TYPES.items()}
    target_types.update(fluid=None, hose=None)
    out = []
    for name, cls in sorted(registry.available().items()):
        if name in enabled or (opt.candidates and name not in opt.candidates):
            continue
        need = target_types.get(cls.target, {cls.target})
        if need is not None and cls.hosts:  # an effect that needs more (a chamber)
            need = need & set(cls.hosts)
        if need is not None and not (need & kinds):
            continue
        specs = cls.Params.specs()
        # a (disabled) entry of the effect in the config gives the rig's scale: the search
        # is centred on its positive values (a 0.2 N seal on an 18 mm bore, not 400 N)
        entry = (cfg.get("effects") or {}).get(name) or {}
        names = list(cls.fit_params_given(tuple(entry.get("unknown") or ()))) or [
            n for n, (_, d) in specs.items()
            if isinstance(d, (int, float)) and not isinstance(d, bool)][:2]
        scale = {n: float(specs[n][0].check(n, entry[n], source=cfg.source,
                                            key=f"effects.{name}.{n}"))
                 for n in names if n in entry}
        knobs = []
        for n in names:
            d = scale[n] if scale.get(n, 0.0) > 0.0 else float(specs[n][1])
            over = cls.excess_params.get(n)
            if over is not None:  # fitted as the excess over ``over`` (>= 0, log space)
                d_over = scale[over] if scale.get(over, 0.0) > 0.0 else float(
                    entry.get(over, specs[over][1]))
                gap = d - d_over if d > d_over else (max(d, d_over) or 1.0)
                knobs.append(replace(_knob(n, specs[n][0], gap), name=n + EXCESS))
                continue
            knobs.append(_knob(n, specs[n][0], d, n in cls.complement_params))
        # parameters the user marks unknown in the config are fitted too (a tuple, such as
        # the telescopic stage areas, element by element)
        for n in entry.get("unknown") or ():
            if n not in specs:
                raise ConfigError(f"effect {name} has no parameter {n!r} (it has: "
                                  f"{', '.join(specs)})", source=cfg.source,
                                  key=f"effects.{name}.unknown")
            if n in names:
                continue
            d = entry.get(n, specs[n][1])
            if isinstance(d, (tuple, list)):  # each element, from half to twice its value
                knobs += [Knob(f"{n}[{i}]", 0.5 * float(x), 2.0 * float(x), float(x), True)
                          for i, x in enumerate(d)]
            else:
                knobs.append(_knob(n, specs[n][0], float(d)))
        out.append(Candidate(name, knobs, cls.explanation, cls.signature))
    return out


def combine(current: Candidate, best: dict[str, float], new: Candidate) -> Candidate:
    """``new`` fitted on top of ``current`` (whose knobs start at their fitted ``best``
    values): one candidate ``"current+new"`` whose refinement fits all knobs together."""
    def prefixed(c: Candidate, fitted: dict[str, float] | None) -> list[Knob]:
        out = []
        for k in c.knobs:
            name = k.name if ":" in k.name else f"{c.effect}:{k.name}"
            default = k.default if fitted is None else fitted[k.name]
            out.append(replace(k, name=name, default=min(max(default, k.lo), k.hi)))
        return out
    knobs = prefixed(new, None) + prefixed(current, best)
    return Candidate(f"{current.effect}+{new.effect}", knobs,
                     f"{current.explanation}; and {new.explanation}",
                     f"{current.signature}; {new.signature}", n_new=len(new.knobs))


# -- evaluation in worker processes -----------------------------------------------------------
_TARGET: Target | None = None
_MASKS: tuple[np.ndarray, np.ndarray] | None = None
_BINS: np.ndarray | None = None  # per grid point: 2 * block + (1 in a line transient)
#: (baseline bin SSE, samples per bin, fit blocks' bins, held-out blocks' bins) for ranking
#: by parts (parent process only)
_PARTS: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None


def _held_score(bins: np.ndarray | None, ref_bins: np.ndarray | None = None) -> float:
    """What the ranking sorts by: the held-out part score of a fit's per-bin error ``bins``
    against ``ref_bins`` (default: the baseline's; inf without bins). The ranking, the forward
    selection's order and :func:`_search`'s choice of the leader whose values it applies all
    sort by this one unrounded figure, so that they agree (the ranking's rows round it: sorted
    by those, near ties fell back to the candidates' order and the row on top could be another
    than the one applied, and show no applied error)."""
    if bins is None or _PARTS is None:
        return math.inf
    base_bins, counts, _, held = _PARTS
    return part_score(base_bins if ref_bins is None else ref_bins, bins, counts, held)[0]


def _rank_key(f: _Fit, ref_bins: np.ndarray | None = None) -> float:
    """:func:`_held_score` of a fit (its error after, outside a diagnosis)."""
    if _PARTS is None:
        return f.best["error_after"]
    return _held_score(f.best.get("bins"), ref_bins)


def _init(target: Target, masks: tuple[np.ndarray, np.ndarray],
          bins: np.ndarray | None = None) -> None:
    global _TARGET, _MASKS, _BINS
    _TARGET, _MASKS, _BINS = target, masks, bins


def _bin_sse(ev) -> np.ndarray | None:
    """Squared residual (in noise floors) summed per bin (block x in/out of a transient)."""
    if _BINS is None:
        return None
    m = ev.mask()
    z = np.zeros(m.shape)
    for n in ev.target.names:
        z += np.nan_to_num(ev.residual[n] / ev.target.noise[n]) ** 2
    n_bins = 2 * (int(_BINS.max()) // 2 + 1)  # (outside, inside) for every block
    return np.bincount(_BINS[m], weights=z[m], minlength=n_bins)


SHIFT = "command_shift"  # the baseline knob refitted with each candidate


def _evaluate(effect: str | None, values: dict[str, float]):
    """(fit residual vector, fit error, held-out error, evaluation) of the model with
    ``effect`` at ``values``, or None when that model cannot be simulated."""
    target, (fit, held) = _TARGET, _MASKS
    values = dict(values)
    shift = values.pop(SHIFT, target.options.command_shift)
    cfg = target.config
    if effect is not None:
        for name, params in parts(effect, values, target.config).items():
            cfg = cfg.with_effect(name, True, **params)
    target.command_shift = shift
    try:
        ev = target.evaluate(cfg)
    except (SimulationError, ConfigError):
        return None
    finally:
        target.command_shift = target.options.command_shift
    r = ev.stacked_residual(fit)
    return r, ev.error(fit), ev.error(held), ev


def _sim_task(args: tuple[str | None, dict[str, float]]):
    """One simulation in a worker: (residual, fit error, held-out error, CPU seconds)."""
    t0 = time.process_time()
    out = _evaluate(*args)
    if out is None:
        return None
    r, e_fit, e_held, ev = out
    return r, e_fit, e_held, ev.error(), time.process_time() - t0, _bin_sse(ev)


class _Sims:
    """Runs simulations: on the process pool when there is one (every stage submits all the
    simulations it can run at once, so both cores stay busy), else in this process."""

    #: the last this many simulations' results are kept: a stage that asks again for a point
    #: already simulated (the leader's best point on the whole run, a polish grid through the
    #: best point, the command timing at a value tried) gets it without a simulation
    MEMO = 512

    def __init__(self, pool: ProcessPoolExecutor | None) -> None:
        self.pool = pool
        self.count = 0  # simulations run, every stage
        self.memo: dict[tuple, Any] = {}
        self.lock = threading.Lock()  # the refined candidates' threads share it

    def map(self, effect: str, points: list[dict[str, float]]) -> list:
        return self._run([(effect, p) for p in points])

    def batch(self, work: list[tuple[_Fit, dict[str, float]]]) -> None:
        """Simulate points of several candidates at once; each fit books its own."""
        outs = self._run([(f.cand.effect, p) for f, p in work])
        for (f, p), out in zip(work, outs, strict=True):
            f.record([p], [out])

    def _run(self, tasks: list) -> list:
        keys = [(e, tuple(sorted(p.items()))) for e, p in tasks]
        with self.lock:  # each point once (a simulation is deterministic)
            got = {k: self.memo[k] for k in keys if k in self.memo}
            todo = {k: t for k, t in zip(keys, tasks, strict=True) if k not in got}
            self.count += len(todo)
        if self.pool is None:
            outs = [_sim_task(t) for t in todo.values()]
        else:
            outs = list(self.pool.map(_sim_task, todo.values()))
        got.update(zip(todo, outs, strict=True))
        with self.lock:
            self.memo.update(zip(todo, outs, strict=True))
            for k in list(self.memo)[: max(len(self.memo) - self.MEMO, 0)]:
                del self.memo[k]
        return [got[k] for k in keys]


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
        h = float(_TARGET.config.get("exchange_step", 1e-3))
        base = dict(self.best["params"])
        shifts = [base] + ([{**base, SHIFT: _TARGET.options.command_shift}]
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
        if "params" not in self.best or _TARGET is None:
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
        given = _resolved(name, parts(self.cand.effect, {
            n: v for n, v in base.items() if n != SHIFT}, _TARGET.config)[name], _TARGET.config)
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
        if _TARGET.replayed:
            period = 1.0 / _TARGET.measured.signals["valve/command"].rate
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


def _resolved(name: str, given: dict[str, Any], cfg: RigConfig) -> dict[str, Any]:
    """Every parameter of effect ``name``: ``given`` (knob values, tuples whole, as
    :func:`parts` makes them), else the config entry's value, else the default."""
    specs = registry.get(name).Params.specs()
    entry = (cfg.get("effects") or {}).get(name) or {}
    out: dict[str, Any] = {}
    for p, (spec, default) in specs.items():
        out[p] = spec.check(p, entry[p], source=cfg.source, key=f"effects.{name}.{p}") \
            if p in entry else default
    return {**out, **given}


def _leaders(fits: list[_Fit], opt: DiagnoseOptions,
             ref_bins: np.ndarray | None = None) -> list[_Fit]:
    """Candidates worth refining, best first: all with a fitted point, except that once the
    best one is within ``clear`` noise floors, those more than ``refine_factor`` times
    worse are dropped (they cannot overtake a candidate that already explains the run)."""
    order = sorted((f for f in fits if "params" in f.best), key=lambda f: f.best["error_fit"])
    if order and order[0].best["error_fit"] <= opt.clear:
        lead = order[0].best["error_fit"]
        order = [f for f in order if f.best["error_fit"] <= opt.refine_factor * lead]
    elif _PARTS is not None and order:
        # far from the noise (a model-form mismatch dominates the sum of squares): the
        # candidates best by what they leave of every part of the run come first, then the
        # best by the sum of squares, alternately
        base_bins, counts, fit_blocks, _ = _PARTS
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
    h = float(_TARGET.config.get("exchange_step", 1e-3)) if _TARGET is not None else 0.0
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
    if len(top) > 1 and _PARTS is not None:
        ref = _PARTS[0] if ref_bins is None else ref_bins
        score = {id(f): part_score(ref, f.best["bins"], _PARTS[1], _PARTS[2])[0]
                 if f.best.get("bins") is not None else math.inf for f in top}
        order = sorted(top, key=lambda f: score[id(f)])
        lead = score[id(order[0])]
        close = [f for i, f in enumerate(order) if i == 0 or score[id(f)] <= 1.5 * lead]
        if ref_bins is not None and lead > opt.hopeless:  # a selection step that cannot pass
            each(lambda f: f.whole_steps(sims), close)  # (unless a delay is a step off)
            lead = min(part_score(ref, f.best["bins"], _PARTS[1], _PARTS[2])[0]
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
    each(lambda f: fit_breakaway(f, sims, log), close)
    for f in top:
        log(f"refined {f.cand.effect:28s} error {f.best.get('error_after', math.inf):10.4g}")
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
                final.run(sims, [dict(lead.best["params"])])
                if "params" in final.best:
                    final.place_scan(sims)
                    final.polish(sims, 2.0 * final._spacing() / max(opt.local_scan - 1, 1) / 4.0)
                    final.whole_steps(sims)
                    final.shift(sims)
                    fit_breakaway(final, sims, log)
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


def block_phase(onsets: list[float], block: float, margin: float = ONSET_WINDOW,
                steps: int = 50) -> float:
    """A shift ``phi`` in [0, ``block``) of the block grid ``floor((t - phi) / block)`` that puts
    the motion ``onsets`` alternately into fitted (even) and held-out (odd) blocks, each at
    least ``margin`` from a block edge where possible (its ringing in one block); the
    smallest such shift. With blocks from the record's start, the thesis profile's
    extension onset fell into a held-out block for every logger start in 0.05-0.25 s (98-100 %
    of what tells a Stribeck hump from a seal-friction level, on lumped-generator data): the
    friction laws were fitted on data without a breakaway and judged on the breakaways."""
    if not onsets:
        return 0.0
    t = np.sort(np.asarray(onsets, dtype=float))
    best, best_key = 0.0, None
    for phi in np.arange(steps) * block / steps:
        k = np.floor((t - phi) / block).astype(int)
        alternate = int(np.sum(k[1:] % 2 != k[:-1] % 2)) + int(k[0] % 2 == 0)
        edge = float(np.min(np.minimum((t - phi) - k * block, (k + 1) * block - (t - phi))))
        key = (alternate, edge >= margin, min(edge, margin))
        if best_key is None or key > best_key:
            best, best_key = float(phi), key
    return best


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
    counts = _PARTS[1]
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
    if _PARTS is None or "params" not in f.best:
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
    _, _, fit_blocks, held = _PARTS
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
        floor = np.array([_TARGET.noise[n] for n in _TARGET.names
                          if _TARGET.measured.signals[n].unit == "Pa"])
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


@dataclass
class Diagnosis:
    baseline: Comparison
    ranking: list[dict[str, Any]]
    verdict: str
    summary: str
    noise_floor: dict[str, float]
    timings: dict[str, Any] = field(default_factory=dict)
    #: the effects chosen by forward selection, fitted together (an empty list claims none)
    selected: list[dict[str, Any]] = field(default_factory=list)
    #: what is left once they are in: error in and outside the line transients, and each
    #: baseline failure window attributed (explained by, or remaining and of what kind)
    mismatch: dict[str, Any] = field(default_factory=dict)
    steps: list[dict[str, Any]] = field(default_factory=list)  # the forward selection
    #: the selected effects as one fit (``"a+b"``, knobs ``"a:param"``): what ``apply`` writes
    chosen: dict[str, Any] | None = None
    #: runners-up this run cannot tell from the leader (:func:`lookalikes`)
    lookalikes: list[dict[str, Any]] = field(default_factory=list)
    #: each forward-selection round's candidates, best first (the first round's is the
    #: ranking; a later round's names are "chosen+other", screened on top of the selection)
    rounds: list[list[str]] = field(default_factory=list)
    #: the exchange steps' tests (:func:`swap_step`): earlier choices replaced in turn
    swaps: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict,
            "summary": self.summary,
            "selected": self.selected,
            "error_before": self.baseline.metrics["error"],
            "error_unit": self.baseline.metrics["error_unit"],
            "noise_floor": self.noise_floor,
            "mismatch": self.mismatch,
            "selection_steps": self.steps,
            "chosen": self.chosen,
            "lookalikes": self.lookalikes,
            "selection_rounds": self.rounds,
            "selection_swaps": self.swaps,
            "ranking": self.ranking,
            "failure_windows": self.baseline.windows,
            "timing": self.timings,
        }


def _step(res: dict[str, Any], current_bins: np.ndarray, current_err: float,
          all_blocks: np.ndarray, counts: np.ndarray, rng: np.random.Generator,
          opt: DiagnoseOptions, first: bool = True) -> dict[str, Any]:
    """One forward-selection step's figures and decision for the fit ``res``.

    The confidence bounds resample all blocks (the fit has one to a few parameters against
    thousands of samples, so the fitted blocks are no optimistic sample; the held-out ones
    alone are too few for a stable bound)."""
    g = {k: gain(current_bins, res["bins"], sel, rng, opt.bootstrap, opt.confidence)
         for k, sel in (("all", all_blocks), ("outside", all_blocks[:, :1]),
                        ("inside", all_blocks[:, 1:]))}
    score, upper = part_score(current_bins, res["bins"], counts, all_blocks, rng,
                              opt.bootstrap, opt.confidence)
    s_out, up_out = part_score(current_bins, res["bins"], counts, all_blocks[:, :1], rng,
                               opt.bootstrap, opt.confidence)
    cons = consistency(res.get("history", []), opt.consistency_tolerance)
    step = {"effects": res["effect"], "error_before": round(current_err, 4),
            "error_after": round(res["error_after"], 4),
            "part_score": round(score, 4), "part_score_upper": round(upper, 4),
            "part_score_outside_transients": round(s_out, 4),
            "part_score_outside_upper": round(up_out, 4),
            "gain": round(g["all"][0], 4), "gain_lower": round(g["all"][1], 4),
            "gain_outside_transients": round(g["outside"][0], 4),
            "gain_in_transients": round(g["inside"][0], 4), "consistency": cons}
    # significant: the typical part of the run loses a share of its error, with confidence
    # (part_score), and so does the typical part outside the line transients, where the
    # model's form is good; or it removes most of the whole run's squared error, and half of
    # it with confidence (strong_gain: the compensations seen for a mismatched line model
    # remove 30-40 %)
    # after the first effect what is left is mostly the model's form, and a candidate
    # that absorbs a part of it removes up to ~40 % of a typical part's error (independent
    # data with hose friction: a valve dead time at its lower bound, then some air, upper
    # bounds 0.61 and 0.68); a second real effect leaves far less (a 1.3 bar offset under a
    # leak: upper bound 0.15), so later steps are held to the stricter bound
    limit = opt.max_part_score if first else opt.max_part_score_next
    step["part_score_limit"] = limit
    found = upper <= limit and g["all"][0] > 0.0
    outside = up_out <= limit
    strong = g["all"][0] >= opt.strong_gain and g["all"][1] >= opt.strong_gain_lower
    step["significant"] = bool((found and outside) or strong)
    # a gain whose bound fails: maybe evidence in a few windows (_localized_step). Not
    # only a strong one: where an effect acts in a few windows, the error elsewhere (the
    # model's form) sets the whole run's share, not the effect (a cushion fitted to 3 % on
    # lumped data removed 36 % of it)
    step["strong_point"] = bool(g["all"][0] >= opt.strong_gain)
    step["localized_point"] = bool(g["all"][0] > 0.0)
    if found and not step["significant"]:
        step["note"] = ("compensation: it improves the line transients only"
                        + ("" if cons["consistent"] else ", and they ask for another value "
                           "than the rest of the run"))
    elif step["significant"] and not cons["consistent"]:
        step["note"] = ("the line transients ask for another value than the rest of the run "
                        f"({cons['best_inside']} against {cons['best_outside']}): its value "
                        "is set partly by the model's form")
    _unresolved_delay(step, res)
    return step


def within_time_resolution(effect: str, params: dict[str, Any], step: float) -> list[str]:
    """The fitted delays (``Effect.stepped_params``) of ``effect`` (``a+b``: each) that are
    at most one exchange ``step`` [s]: the model cannot tell such a delay from its own
    timing (each TLM coupling passes its waves on at whole exchange steps, so the model's
    responses after a switching are placed within a step of the data's, whatever the rig),
    so a gain from it is the model's discretisation and line form, not a finding (moc data
    with the config's line_friction, nothing hidden: a 0.5 ms dead time at its lower bound
    selected, 43 -> 32 noise floors)."""
    names = effect.split("+")
    out = []
    for key, value in params.items():
        name, _, param = key.rpartition(":")
        eff = name or names[0]
        if eff in registry.available() and param in registry.get(eff).stepped_params \
                and step > 0.0 and float(value) <= step * (1.0 + 1e-9):
            out.append(key)
    return out


def _unresolved_delay(step: dict[str, Any], res: dict[str, Any]) -> bool:
    """Mark ``step`` not significant when its fit is a delay within the model's time
    resolution (:func:`within_time_resolution`); True when it did."""
    h = float(_TARGET.config.get("exchange_step", 0.0) or 0.0) if _TARGET is not None \
        else 0.0
    short = within_time_resolution(res["effect"], res.get("params") or {}, h)
    if not short:
        return False
    step["significant"] = False
    step["note"] = (f"{', '.join(short)} fitted within one exchange step ({h:g} s): a delay "
                    "the model cannot resolve, not a finding")
    return True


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


def _reference_ev(base: Comparison, effect: str | None, res: dict[str, Any] | None):
    """The current selection's model (the baseline's before the first step)."""
    if effect is None or res is None:
        return base.evaluation
    out = _evaluate(effect, res["params"])
    return out[3] if out is not None else None


def _change_bins(ev_a, ev_b) -> np.ndarray | None:
    """Squared difference of two models' outputs (noise floors), summed per bin."""
    if _BINS is None:
        return None
    m = ev_a.mask() & ev_b.mask()
    z = np.zeros(m.shape)
    for n in ev_a.target.names:
        z += np.nan_to_num((ev_a.model[n] - ev_b.model[n]) / ev_a.target.noise[n]) ** 2
    n_bins = 2 * (int(_BINS.max()) // 2 + 1)
    return np.bincount(_BINS[m], weights=z[m], minlength=n_bins)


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


def _localized_step(step: dict[str, Any], res: dict[str, Any], current_bins: np.ndarray,
                    ref_ev, counts: np.ndarray, opt: DiagnoseOptions) -> None:
    """A forward-selection step with a gain that failed the block bootstrap
    (``step["localized_point"]``) is judged by :func:`localized_evidence` on the windows
    the fitted effect acts in; it is then significant when that holds and the fit's value
    is the one the run outside the line transients asks for (:func:`outside_honoured`).
    ``ref_ev``: the current selection's model."""
    if step["significant"] or not step.get("localized_point") or ref_ev is None \
            or _PARTS is None or _unresolved_delay(step, res):
        return
    step["outside_honoured"] = outside_honoured(res, opt.consistency_tolerance)
    if not step["outside_honoured"]:
        return
    out = _evaluate(res["effect"], res["params"])
    change = _change_bins(out[3], ref_ev) if out is not None else None
    if change is None:
        return
    _, _, fit_blocks, held_blocks = _PARTS
    loc = localized_evidence(current_bins, res["bins"], change, counts, fit_blocks,
                             held_blocks, opt)
    step["localized"] = loc
    if loc["holds"]:
        step["significant"] = True
        step.pop("note", None)
        step["note"] = (f"localized: its evidence lies in {loc['footprint_bins']} bins where "
                        f"it acts ({loc['held_out_bins']} held out, where it removes "
                        f"{loc['removed_share']:.0%} of the error above the noise)")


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


def without(current: Candidate, best: dict[str, float], drop: str,
            singles: dict[str, Candidate]) -> Candidate:
    """The selection ``current`` (a combined candidate, knobs ``"a:param"``) without the
    effect ``drop``: the other effects' knobs at their fitted ``best`` values, all of them
    refitted with whatever is combined onto it (:func:`combine`)."""
    keep = [n for n in current.effect.split("+") if n != drop]
    knobs = [replace(k, default=min(max(best.get(k.name, k.default), k.lo), k.hi))
             for k in current.knobs if k.name.rpartition(":")[0] in keep]
    return Candidate("+".join(keep), knobs,
                     "; and ".join(singles[n].explanation for n in keep),
                     "; ".join(singles[n].signature for n in keep), n_new=len(knobs))


def swap_test(res: dict[str, Any], current_res: dict[str, Any], kept_bins: np.ndarray | None,
              all_blocks: np.ndarray, counts: np.ndarray, rng: np.random.Generator,
              opt: DiagnoseOptions, first: bool = False) -> dict[str, Any]:
    """Does the joint fit ``res`` (the selection with one earlier choice replaced) explain
    the run better than the selection ``current_res``? (With ``first``: a first round's
    runner-up against its leader, ``kept_bins`` the baseline's.) Held (``better``):

    - ``lower``: its squared error over all blocks is lower (:func:`gain` against what the
      selection leaves), and so is the held-out error;
    - ``outside``: outside the line transients, where the model's form is good, it is lower
      with confidence (block bootstrap: lower bound > 0). Not over all blocks: in a few
      transients (water hammer after a valve switching) a lag that smooths them can leave
      much less than the true delay, and those decide the bootstrap of the whole run
      (seed 5 below: dead time and friction against the time constant, gain 0.85 with
      lower bound -0.43 over all blocks, 0.70 and 0.48 outside the transients); a
      compensation improves the transients only and fails here;
    - ``pays``: the replacing effect passes the forward selection's test on top of the
      choices kept (:func:`_step` against their own fit ``kept_bins``, the stricter bound of
      a later step): it is a finding there, not only a better joint fit.

    Why the squared error and not the part score (:func:`part_score`) that ranks: two
    look-alikes (a valve dead time and a spool time constant both put the rod behind the
    command) differ where they act, at the valve switchings; a lag that smooths every
    transient a little lowers the geometric mean over parts more than a delay that fixes
    the few parts it acts in (lumped data, seed 5: a 28.6 ms dead time under Stribeck
    friction left 142 noise floors held out against the time constant's 243, part scores
    0.37 against 0.24). Between two sets whose members each passed the selection's test,
    the one that leaves less error, and significantly less where the model's form is good,
    is the better explanation."""
    g_all = gain(current_res["bins"], res["bins"], all_blocks, rng, opt.bootstrap,
                 opt.confidence)
    g_out = gain(current_res["bins"], res["bins"], all_blocks[:, :1], rng, opt.bootstrap,
                 opt.confidence)
    out = {"effects": res["effect"], "replaces": current_res["effect"],
           "error_after": round(res["error_after"], 4),
           "error_after_selection": round(current_res["error_after"], 4),
           "gain": round(g_all[0], 4), "gain_lower": round(g_all[1], 4),
           "gain_outside_transients": round(g_out[0], 4),
           "gain_outside_lower": round(g_out[1], 4)}
    out["lower"] = bool(g_all[0] > 0.0 and res["error_after"] < current_res["error_after"])
    out["outside"] = bool(g_out[1] > 0.0)
    if kept_bins is not None:
        step = _step(res, kept_bins, math.nan, all_blocks, counts, rng, opt, first=first)
        out["pays"] = step["significant"]
        out["part_score_on_kept"] = step["part_score"]
        out["part_score_on_kept_upper"] = step["part_score_upper"]
    else:
        out["pays"] = False
    out["better"] = bool(out["lower"] and out["outside"] and out["pays"])
    return out


def exchange(trial: list[dict[str, Any]], best: dict[str, Any] | None,
             current_bins: np.ndarray, all_blocks: np.ndarray, counts: np.ndarray,
             rng: np.random.Generator, opt: DiagnoseOptions, first: bool, log
             ) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """A selection round's choice tested against its refined runners-up that leave less
    held-out error (at most ``swap`` of them, least error first): one replaces the choice
    ``best`` when it passes the round's test itself and :func:`swap_test` against it (its
    squared error lower, and significantly so outside the line transients). With no
    choice (the round's two best by part score failed), the refined fit with the least
    held-out error is tested once, by the round's test alone.

    The rounds order by part score; where it and the held-out error disagree strongly the
    look-alike that removes the error where it acts may be the one the part score puts
    behind (lumped data, seed 5: a 28.6 ms valve dead time left 142 noise floors held out
    against the spool time constant's 243, part scores 0.37 and 0.24; the time constant was
    selected, and nothing passed on top of it). Returns the choice (``best`` or the
    replacement) and the tests made."""
    tests: list[dict[str, Any]] = []
    if opt.swap <= 0:
        return best, tests
    ref_err = best["error_after"] if best is not None else math.inf
    runners = sorted((r for r in trial if r is not best and r.get("refined")
                      and r.get("bins") is not None and r["error_after"] < ref_err),
                     key=lambda r: r["error_after"])[: opt.swap if best is not None else 1]
    for res in runners:
        if best is not None:
            test = swap_test(res, best, current_bins, all_blocks, counts, rng, opt, first)
        else:
            step = _step(res, current_bins, math.nan, all_blocks, counts, rng, opt, first)
            test = {"effects": res["effect"], "replaces": None,
                    "error_after": round(res["error_after"], 4), "pays": step["significant"],
                    "part_score": step["part_score"],
                    "part_score_upper": step["part_score_upper"],
                    "better": step["significant"]}
        tests.append(test)
        log(f"exchange: {res['effect']} held-out {test['error_after']:.4g} against "
            f"{ref_err:.4g}, pays {test['pays']} -> "
            f"{'chosen' if test['better'] else 'not chosen'}")
        if test["better"]:
            return res, tests
    return best, tests


def exchange_path(current_res: dict[str, Any], found: list[dict[str, Any]],
                  singles: dict[str, Candidate], pool_order: list[str], base_bins: np.ndarray,
                  sims: _Sims, opt: DiagnoseOptions, log, rng: np.random.Generator,
                  all_blocks: np.ndarray, counts: np.ndarray
                  ) -> tuple[Candidate | None, dict[str, Any] | None, list[dict[str, Any]]]:
    """When nothing passes on top of a single first choice: the path through a first-round
    runner-up that leaves less held-out error and passes the first round's test itself (at
    most ``swap`` of them, least error first). Every other candidate is screened on top of
    it as a selection round does; the best that passes the round's test there makes a pair,
    and the pair replaces the single choice when it explains the run better
    (:func:`swap_test`: its squared error lower, and significantly so outside the line
    transients).

    Two look-alikes that each explain a part of the run alone are told apart by what a
    second effect adds to them: lumped data, seed 5, a 28.6 ms valve dead time with Stribeck
    friction: the spool time constant (held-out 243 noise floors) led the dead time (142) by
    part score and nothing passed on top of it; alone against each other neither is
    significantly better (the time constant absorbs the friction's part on the fitted
    blocks); on top of the dead time a friction force passes and the pair leaves 85."""
    tests: list[dict[str, Any]] = []
    lead = current_res["effect"]
    runners = sorted((r for r in found if r["effect"] != lead and r.get("refined")
                      and r.get("bins") is not None
                      and r["error_after"] < current_res["error_after"]),
                     key=lambda r: r["error_after"])
    tried = 0
    for alt in runners:
        if tried >= opt.swap:
            break
        if not _step(alt, base_bins, math.nan, all_blocks, counts, rng, opt)["significant"]:
            continue
        tried += 1
        others = [n for n in pool_order if n != alt["effect"]]
        joint = [combine(singles[alt["effect"]], alt["params"], singles[n]) for n in others]
        log(f"exchange path: {len(joint)} candidates screened on top of {alt['effect']} "
            f"(held-out {alt['error_after']:.4g} against {lead}'s "
            f"{current_res['error_after']:.4g})")
        sub = DiagnoseOptions(**{**opt.__dict__, "refine": opt.second})
        trial = [r for r in _search(joint, sub, sims, log, alt["bins"]) if "params" in r]
        ordered = lowering(sorted(trial, key=lambda r: (r.get("order", math.inf),
                                                        _held_score(r["bins"], alt["bins"]))),
                           alt["bins"], all_blocks)[:2]
        for res in ordered:
            test = swap_test(res, current_res, alt["bins"], all_blocks, counts, rng, opt)
            tests.append(test)
            log(f"exchange path: {res['effect']} held-out {test['error_after']:.4g} against "
                f"{test['error_after_selection']:.4g}, pays {test['pays']} -> "
                f"{'chosen' if test['better'] else 'not chosen'}")
            if test["better"]:
                if "apply" in res:
                    res.pop("apply")()
                return next(c for c in joint if c.effect == res["effect"]), res, tests
    return None, None, tests


def masked_pair(found: list[dict[str, Any]], singles: dict[str, Candidate],
                pool_order: list[str], base_bins: np.ndarray, sims: _Sims,
                opt: DiagnoseOptions, log, rng: np.random.Generator, all_blocks: np.ndarray,
                counts: np.ndarray
                ) -> tuple[Candidate | None, dict[str, Any] | None, list[dict[str, Any]]]:
    """When nothing passes the first round: two effects hidden together, each judged alone
    against a residual the other dominates. Every other candidate is screened on top of the
    refined first-round fits that lower the whole run's error most (at most ``swap`` of
    them, least held-out error first); a pair is chosen when it passes the first round's
    test against the baseline as a set, and each of its effects passes a later round's
    test (the stricter bound) on top of the other one's own fit: neither is a compensation
    riding on the other.

    Lumped data, seed 5, a 28.6 ms valve dead time with a -7.7 % sensor gain: the dead time
    alone leaves the least held-out error (234 noise floors against the time constant's
    320, the baseline's 539) but, fitted under the gain's error on every pressure sample,
    it leaves 1.7 times the typical part's error; the gain alone, part score 0.25, fails
    the bound outside the line transients (0.79 > 0.75) because the delay's error spreads
    it; the time constant (0.87) too. Nothing was selected."""
    tests: list[dict[str, Any]] = []
    by_name = {r["effect"]: r for r in found}
    total = float(base_bins[all_blocks].sum())
    runners = sorted((r for r in found if r.get("refined") and r.get("bins") is not None
                      and float(np.asarray(r["bins"])[all_blocks].sum()) < total),
                     key=lambda r: r["error_after"])[: opt.swap]
    for alt in runners:
        others = [n for n in pool_order if n != alt["effect"]]
        joint = [combine(singles[alt["effect"]], alt["params"], singles[n]) for n in others]
        log(f"masked pair: nothing passed alone; {len(joint)} candidates screened on top of "
            f"{alt['effect']} (held-out {alt['error_after']:.4g})")
        sub = DiagnoseOptions(**{**opt.__dict__, "refine": opt.second})
        trial = [r for r in _search(joint, sub, sims, log, alt["bins"]) if "params" in r]
        ordered = lowering(sorted(trial, key=lambda r: (r.get("order", math.inf),
                                                        _held_score(r["bins"], alt["bins"]))),
                           alt["bins"], all_blocks)[:2]
        for res in ordered:
            new = res["effect"].split("+")[-1]
            alone = by_name.get(new)
            pair = _step(res, base_bins, math.nan, all_blocks, counts, rng, opt)
            on_alt = _step(res, alt["bins"], math.nan, all_blocks, counts, rng, opt,
                           first=False)
            on_new = (_step(res, alone["bins"], math.nan, all_blocks, counts, rng, opt,
                            first=False)
                      if alone is not None and alone.get("bins") is not None else None)
            test = {"effects": res["effect"], "replaces": None,
                    "error_after": round(res["error_after"], 4),
                    "part_score": pair["part_score"],
                    "part_score_upper": pair["part_score_upper"],
                    "part_score_on_first": on_alt["part_score"],
                    "part_score_on_first_upper": on_alt["part_score_upper"],
                    "part_score_on_second": on_new["part_score"] if on_new else None,
                    "part_score_on_second_upper": (on_new["part_score_upper"] if on_new
                                                   else None),
                    "pays": bool(on_alt["significant"] and on_new is not None
                                 and on_new["significant"])}
            test["better"] = bool(pair["significant"] and test["pays"])
            tests.append(test)
            log(f"masked pair: {res['effect']} held-out {test['error_after']:.4g}, part score "
                f"{pair['part_score']:.3f} (upper {pair['part_score_upper']:.3f}), on "
                f"{alt['effect']} {on_alt['part_score_upper']:.3f}, on {new} "
                f"{test['part_score_on_second_upper']} -> "
                f"{'chosen' if test['better'] else 'not chosen'}")
            if test["better"]:
                if "apply" in res:
                    res.pop("apply")()
                return next(c for c in joint if c.effect == res["effect"]), res, tests
    return None, None, tests


def swap_step(current: Candidate, current_res: dict[str, Any], singles: dict[str, Candidate],
              fitted: dict[frozenset, dict[str, Any]], pool_order: list[str], sims: _Sims,
              opt: DiagnoseOptions, log, rng: np.random.Generator, all_blocks: np.ndarray,
              counts: np.ndarray) -> tuple[Candidate, dict[str, Any], list[dict[str, Any]]]:
    """Stepwise selection's exchange step, after a later round has added an effect: each
    earlier choice is replaced in turn by the ``swap`` best candidates of the first ranking
    that are not chosen (its look-alikes are among them: what the first round preferred
    against the baseline alone may be the wrong one once a second effect is in), the set
    refitted jointly, and the better set kept (:func:`swap_test`). ``fitted``: fits of sets
    of effects by their names (the first round's, the later rounds' joint ones), for the
    test that a replacing effect pays on top of the choices kept. Returns the (possibly
    new) selection, its fit and the tests made."""
    chosen = current.effect.split("+")
    tests: list[dict[str, Any]] = []
    if len(chosen) < 2 or opt.swap <= 0:
        return current, current_res, tests
    for drop in chosen[:-1]:  # (the last one was chosen on top of all the others)
        alternatives = [n for n in pool_order if n not in chosen][: opt.swap]
        if not alternatives:
            break
        reduced = without(current, current_res["params"], drop, singles)
        joint = [combine(reduced, current_res["params"], singles[n]) for n in alternatives]
        log(f"swap: {drop} in {current.effect} replaced by {', '.join(alternatives)} in turn")
        sub = DiagnoseOptions(**{**opt.__dict__, "refine": len(joint),
                                 "hopeless": math.inf})
        trial = [r for r in _search(joint, sub, sims, log, current_res["bins"])
                 if "params" in r]
        kept = fitted.get(frozenset(reduced.effect.split("+")))
        kept_bins = kept["bins"] if kept is not None and kept.get("refined") else None
        for res in sorted(trial, key=lambda r: r["error_after"]):
            test = swap_test(res, current_res, kept_bins, all_blocks, counts, rng, opt)
            tests.append(test)
            log(f"swap: {res['effect']} held-out {test['error_after']:.4g} against "
                f"{test['error_after_selection']:.4g}, gain {test['gain']:.3f} (lower "
                f"{test['gain_lower']:.3f}, outside {test['gain_outside_transients']:.3f}), "
                f"pays {test['pays']} -> {'swapped' if test['better'] else 'kept'}")
            if test["better"]:
                if "apply" in res:  # its values on the whole run (_search)
                    res.pop("apply")()
                cand = next(c for c in joint if c.effect == res["effect"])
                return cand, res, tests
    return current, current_res, tests


def _entry(res: dict[str, Any], e_before_held: float) -> dict[str, Any]:
    """One row of the ranking, from a fit's result."""
    return {
        "effect": res["effect"],
        "error_before": round(e_before_held, 4),
        "error_after": round(res["error_after"], 4),
        "error_removed_percent": round(100 * (1 - res["error_after"] / e_before_held), 2)
        if e_before_held > 0 else 0.0,
        **({"part_score": round(res["part_score"], 4)} if "part_score" in res else {}),
        "params": {k: float(f"{v:.6g}") for k, v in physical(
            res["effect"], res["params"]).items() if k != SHIFT},
        "command_shift_s": float(f"{res['params'].get(SHIFT, 0.0):.4g}"),
        "uncertainty": {k: float(f"{v:.3g}") for k, v in res.get("uncertainty", {}).items()},
        "at_bound": res.get("at_bound", []),
        "refined": res["refined"],
        "sims": res["sims"],
        **({"params_applied": {k: float(f"{v:.10g}") for k, v in physical(
            res["effect"], res["applied"]["params"]).items() if k != SHIFT},
            "command_shift_applied_s": float(
                f"{res['applied']['params'].get(SHIFT, 0.0):.6g}"),
            "error_after_applied": round(res["applied"]["error_all"], 4)}
           if "applied" in res else {}),
        **({"nested": res["nested"]} if res.get("nested") else {}),
        **({"breakaway": res.get("applied", res).get("breakaway", res.get("breakaway"))}
           if res.get("breakaway") or res.get("applied", {}).get("breakaway") else {}),
        "seconds": res["seconds"],
        "explanation": res["explanation"],
        "signature": res["signature"],
    }


def _values(entry: dict[str, Any]) -> dict[str, float]:
    if "params_applied" in entry:
        return {**entry["params_applied"], SHIFT: entry["command_shift_applied_s"]}
    return {**entry["params"], SHIFT: entry["command_shift_s"]}


def form_ratio(target: Target, labels: np.ndarray, r: np.ndarray, sel: np.ndarray,
               signal: str) -> float:
    """RMS of the residual ``r`` over the window ``sel`` relative to the RMS *level* of the
    measured signal there: a pressure's gauge level, or how far any other signal (the
    position) has moved since its phase began (a speed a few per cent off accumulates as
    a position error of that share of the travel)."""
    y = target.observed[signal]
    idx = np.flatnonzero(sel)
    if not idx.size:
        return math.inf
    if target.measured.signals[signal].unit == "Pa":
        level = y[idx] - P_ATM
    else:
        j = int(idx[0])
        while j > 0 and labels[j - 1] == labels[idx[0]]:
            j -= 1
        level = y[idx] - y[j]
    den = float(np.sqrt(np.nanmean(level * level)))
    num = float(np.sqrt(np.mean(r * r)))
    return num / den if den > 0.0 else math.inf


def persisting(ev, signal: str, late: np.ndarray, threshold: float,
               smooth: float = 0.05) -> bool:
    """True when the residual of ``signal`` keeps a slow deviation over the samples ``late``
    (a line transient's part after it should have settled): its mean over ``smooth``
    seconds (several periods of the hoses' ringing, 4-20 ms on the rig, so the ringing
    averages out) stays above ``threshold`` noise floors, RMS over ``late``, and ``late``
    spans at least ``smooth``. A hose's water hammer and a valve's switching transient
    decay within the settling time; a leak, a force or a gain that the model lacks does not."""
    target = ev.target
    g = target.grid
    if late.sum() * (g[1] - g[0]) < smooth:
        return False
    n = max(round(smooth / (g[1] - g[0])), 1)
    r = np.nan_to_num(ev.residual[signal]) / target.noise[signal]
    slow = np.convolve(r, np.ones(n) / n, mode="same")
    return float(np.sqrt(np.mean(slow[late] ** 2))) > threshold


def attribute(base: Comparison, ev, labels: np.ndarray, events: np.ndarray,
              numerical: float | None, explained_by: str | None,
              form_tolerance: float = 0.02, early: np.ndarray | None = None
              ) -> list[dict[str, Any]]:
    """Each baseline failure window: what the final model ``ev`` leaves of it (RMS over its
    span, in noise floors); explained when that is below the failure threshold, else
    remaining, and then of what kind: line dynamics after a valve switching or at an end
    stop (most of it lies in a line transient), numerical (the model's own discretisation
    error is as large), model form (what is left is within ``form_tolerance`` of the
    signal's level, :func:`form_ratio`: two careful, independent models of one rig with the
    same parameters differ by that much, in hose losses, integrator and friction
    regularisation, and no missing effect is claimed on it), or unknown.

    ``early`` (the first ``settle`` seconds of each line transient): where a window's slow
    deviation persists in the transient beyond them (:func:`persisting`), only ``early``
    counts as the transient, and the rest of the window is judged as any other part of the
    run (a threshold leak that lowers the held pressure after the valve closes is not the
    hose's water hammer, though it starts at the switching)."""
    target = base.evaluation.target
    g = target.grid
    threshold = target.options.threshold
    out = []
    for w in base.windows:
        item = {k: w[k] for k in ("signal", "t_start", "t_end", "phase", "noise_floors")}
        sel = (g >= w["t_start"]) & (g <= w["t_end"]) & ev.mask()
        r = ev.residual[w["signal"]][sel]
        left = float(np.sqrt(np.mean(r * r)) / target.noise[w["signal"]]) if r.size else 0.0
        item["noise_floors_left"] = round(left, 3)
        if left <= threshold:
            item["status"] = f"explained by {explained_by}" if explained_by else "gone"
        else:
            # what lies in the line transients is judged by its share of the window's
            # squared residual (a long window can end in an end stop's spike); the rest of
            # the window by what it leaves outside them
            transient = events
            if early is not None and persisting(ev, w["signal"], sel & events & ~early,
                                                threshold):
                transient = early
            ev_in = transient[sel]
            share = float(np.sum(r[ev_in] ** 2) / np.sum(r * r)) if np.any(r) else 0.0
            rest = sel & ~transient
            r_rest = ev.residual[w["signal"]][rest]
            left_rest = (float(np.sqrt(np.mean(r_rest ** 2)) / target.noise[w["signal"]])
                         if r_rest.size else 0.0)
            ratio = form_ratio(target, labels, r_rest, rest, w["signal"])
            if share >= 0.5 or left_rest <= threshold:
                kind = ("line dynamics at an end stop" if w["phase"] in ("end of stroke",
                                                                          "impact")
                        else "line dynamics after a valve switching")
            elif numerical is not None and numerical >= 0.5 * left_rest:
                kind = "numerical (the model's step)"
            elif ratio <= form_tolerance:
                kind = f"model form ({100.0 * ratio:.2g} % of the level)"
            else:
                kind = "unknown"
            item.update(status="remaining", kind=kind,
                        share_of_level=round(ratio, 5) if math.isfinite(ratio) else None)
        out.append(item)
    return out


def _add_hints(cands: list[Candidate], ev) -> None:
    """Each candidate's starting points read off the baseline ``ev`` (:mod:`.hints`)."""
    from .hints import scan_hints

    for c in cands:
        c.hints = scan_hints(c.effect, ev)


def _add_force_hints(joint: list[Candidate], current: Candidate,
                     current_res: dict[str, Any], base: Comparison, events: np.ndarray,
                     log=None) -> None:
    """Starting points for the friction laws screened on top of a selection that holds a
    structural effect (``Effect.structural``: the hoses' wall friction), from the force
    the current model lacks against the rod's motion (:func:`.remainder.force_remainder`,
    :func:`.hints.force_hints`), with the structural effect's knobs back at the config's
    values (its defaults: the configured hoses' laminar resistance).

    A missing friction costs speed in the meter-out retraction, and the hose resistance
    fitted alone takes that speed (moc data with a hidden Stribeck law of F_c 153 N: a
    resistance factor of 1.18, where the no-effect runs fit about 1); from there, adding
    the right friction makes the fit worse (32.6 against 24.3 noise floors on the fitted
    blocks) and no point of the friction's global stage is better, so the law ranked 10th
    and was never refined. The force balance does not see the hoses (a line loss moves
    both port pressures so that it holds), so it gives the friction's level whatever the
    fitted resistance, and from the hoses' own resistance the joint fit starts where both
    are right (21.6). The hint only adds points (``_Fit.hint_search``)."""
    from .hints import force_hints
    from .remainder import force_remainder

    structural = [n for n in current.effect.split("+") if registry.get(n).structural]
    if not structural:
        return
    ev = _reference_ev(base, current.effect, current_res)
    rem = force_remainder(ev, events) if ev is not None else None
    if not rem:
        return
    cfg = base.evaluation.target.config
    reset: dict[str, float] = {}
    for k in joint[0].knobs if joint else []:
        name, _, param = k.name.rpartition(":")
        if name in structural and not param.endswith("]"):
            reset[k.name] = float(_resolved(name, {}, cfg)[param])
    for c in joint:
        new = c.effect.split("+")[-1]
        entry = (cfg.get("effects") or {}).get(new) or {}
        names = {k.name for k in c.knobs}
        for hint in force_hints(new, rem, entry):
            point = {f"{new}:{p}": v for p, v in hint.items() if f"{new}:{p}" in names}
            if point:
                c.hints = [*c.hints, {**point, **{k: v for k, v in reset.items()
                                                   if k in names}}]
                if log is not None:
                    log(f"force hint {c.effect:30s} {point} (lacking "
                        + ", ".join(f"{d} {rem[d]['force_n']:.0f} N" for d in
                                    ("extension", "retraction") if d in rem) + ")")


#: prefer_force_balance: a law leaving a mean force above this many noise floors of the
#: force (sigma_F per sample) is outranked by one that leaves at most a third of it (the
#: no-effect runs of both truth generators leave 0.3)
BALANCE_FLOORS = 1.0


def prefer_force_balance(ordered: list[dict[str, Any]], current: Candidate,
                         events: np.ndarray, opt: DiagnoseOptions, log=None
                         ) -> list[dict[str, Any]]:
    """A selection round on top of a structural effect (``Effect.structural``): the
    friction laws among its best ``second`` fits (``hints.FORCE_LAWS``)
    ordered by the force each leaves on the piston in steady motion
    (:func:`.remainder.force_remainder`, RMS over the two directions): when the best
    ranked law leaves more than ``BALANCE_FLOORS`` noise floors of the force, the best
    ranked one that leaves at most a third of that takes its place (the others keep their
    order).

    The held-out error cannot tell the laws apart there: what is left after the hoses'
    friction is mostly the line model's form, and the retraction's speed, which every
    force and the hoses' resistance move, dominates it (moc seed 5, hidden Stribeck F_c
    153 N: a viscous force of 2046 N s/m scores 0.200 on the held-out blocks and leaves 40
    N extending and -25 N retracting; the Stribeck law at the hidden values scores 0.288
    and leaves 0.5 and 1.1 N; the no-effect runs leave 1-3.6 N). The force balance is
    independent of the hoses, so it is the friction law's own signature. Measured limit
    (moc seed 5, all candidates): it did not put the hidden law first; the least squares pulls every
    refined law off the balance by the same retraction speed (the seal force fitted
    from its balanced start left 32 and 44 N), so the refined laws differ in it by less
    than a factor 3, and the viscous force (Stribeck hidden) or the seal force (LuGre
    hidden) was selected beside ``line_friction``. It decides a case (moc bench, seed 6 of
    the 2026-12-24 draws, seven friction cases instrumented: 15 rounds, one reordered): a
    hidden viscous force of 4526 N s/m, round 2 on top of ``line_friction``, the seal force
    ranked first leaving 13.0 / -11.3 N, the viscous law 3.2 / 2.1 N: the viscous law moved
    first and was selected (4526 fitted 4520)."""
    from .hints import FORCE_LAWS
    from .remainder import force_remainder

    if not any(registry.get(n).structural for n in current.effect.split("+")):
        return ordered
    laws = [i for i, r in enumerate(ordered[: opt.second])
            if r["effect"].split("+")[-1] in FORCE_LAWS]
    if len(laws) < 2:
        return ordered
    misfit: dict[int, float] = {}
    sigma = math.inf
    for i in laws:
        out = _evaluate(ordered[i]["effect"], ordered[i]["params"])
        rem = force_remainder(out[3], events) if out is not None else None
        forces = [rem[d]["force_n"] for d in ("extension", "retraction") if rem and d in rem]
        if forces:
            misfit[i] = float(np.sqrt(np.mean(np.square(forces))))
            sigma = rem["sigma_force_n"]
            ordered[i]["force_left_n"] = [rem[d]["force_n"] for d in ("extension",
                                                                     "retraction") if d in rem]
    first = laws[0]
    if first not in misfit or misfit[first] <= BALANCE_FLOORS * sigma:
        return ordered
    better = [i for i in laws if i in misfit and misfit[i] <= misfit[first] / 3.0]
    if not better:
        return ordered
    pick = better[0]
    out = list(ordered)
    moved = out.pop(pick)
    out.insert(first, moved)
    moved["force_balance"] = (f"ahead of {ordered[first]['effect']}, which leaves "
                              f"{misfit[first]:.0f} N of the piston's force balance in "
                              f"steady motion (this one {misfit[pick]:.1f} N)")
    if log is not None:
        log(f"force balance: {moved['effect']} ({misfit[pick]:.1f} N left) ahead of "
            f"{ordered[first]['effect']} ({misfit[first]:.0f} N left)")
    return out


def diagnose(measured, cfg: RigConfig, options: DiagnoseOptions | None = None,
             compare_options: CompareOptions | None = None, progress: bool = False
             ) -> Diagnosis:
    """Fit every candidate effect to ``measured``, rank them, select the missing ones
    (see the module doc)."""
    opt = options or DiagnoseOptions()
    t_start = time.perf_counter()
    base = compare(measured, cfg, compare_options)
    target = base.evaluation.target
    blocks = np.floor(target.grid / opt.block).astype(int)
    if opt.block_phase and blocks.size:
        phase = block_phase(_onsets(base.evaluation), opt.block)
        blocks = np.floor((target.grid - phase) / opt.block).astype(int)
        blocks -= 2 * (int(blocks.min()) // 2)  # from 0 or 1, parity kept
    masks = (blocks % 2 == 0, blocks % 2 == 1)
    events = event_mask(base.evaluation, base.labels, opt.event_window)
    bins = 2 * blocks + events.astype(int)
    _init(target, masks, bins)
    e_before_held = base.evaluation.error(masks[1])
    cands = candidates(cfg, opt)
    _add_hints(cands, base.evaluation)
    noise = {n: v for n, v in target.noise.items()}
    adequate = base.metrics["error"] <= opt.adequate and not base.windows
    workers = opt.workers or os.cpu_count() or 1

    def log(msg: str) -> None:
        if progress:
            print(f"  {time.perf_counter() - t_start:6.1f} s  {msg}", file=sys.stderr,
                  flush=True)

    log(f"baseline error {base.metrics['error']:.3g} noise floors; {len(cands)} candidates, "
        f"{workers} workers")
    if adequate:  # nothing to explain: no candidate is fitted
        return Diagnosis(base, [], "adequate",
                         f"the model is adequate: its error is {base.metrics['error']:.3g} "
                         "noise floors and no failure window is open; no candidate was fitted",
                         noise, {"total_s": round(time.perf_counter() - t_start, 2),
                                 "workers": workers, "candidates": len(cands),
                                 "simulations": 0})
    global _PARTS
    n_blocks = int(blocks.max()) + 1
    held_blocks = np.array([[2 * k, 2 * k + 1] for k in range(1, n_blocks, 2)])
    fit_blocks = np.array([[2 * k, 2 * k + 1] for k in range(0, n_blocks, 2)])
    all_blocks = np.array([[2 * k, 2 * k + 1] for k in range(n_blocks)])
    counts = np.bincount(bins[base.evaluation.mask()], minlength=2 * n_blocks) * len(
        target.names)
    base_bins = _bin_sse(base.evaluation)
    _PARTS = (base_bins, counts, fit_blocks, held_blocks)
    pool = (ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork"),
                                initializer=_init, initargs=(target, masks, bins))
            if workers > 1 else None)
    try:
        sims = _Sims(pool)
        scans = _search(cands, opt, sims, log)
        found = [r for r in scans if "params" in r]
        for r in found:  # ranked by what they leave of every part of the run
            r["part_score"] = _held_score(r["bins"])
        # unrounded, as _search chose its leader (and a nested law first: prefer_nested)
        found.sort(key=lambda r: (r.get("order", math.inf), r["part_score"]))
        ranking = [_entry(r, e_before_held) for r in found]
        by_name = {r["effect"]: r for r in found}
        cand_by_name = {c.effect: c for c in cands}
        # -- forward selection: add an effect while it removes a significant share of the
        # held-out error that is left, refitting all chosen effects together
        rng = np.random.default_rng(12345)
        current_bins, current_err = base_bins, e_before_held
        current: Candidate | None = None
        current_res: dict[str, Any] | None = None
        steps: list[dict[str, Any]] = []
        rounds: list[list[str]] = []
        swaps: list[dict[str, Any]] = []
        pathed = False  # (exchange_path: once)
        pool_order = [r["effect"] for r in ranking]
        # fits of sets of effects by their names, for the exchange step (swap_step)
        fitted: dict[frozenset, dict[str, Any]] = {frozenset([r["effect"]]): r
                                                   for r in found}
        for _ in range(opt.max_effects):
            if current is None:
                trial = [by_name[n] for n in pool_order[:2]]
            else:
                # every other candidate is screened again on top of the selection (the
                # first ranking was made against the baseline, where the first effect's
                # error hid the second's: a 1 bar offset under a leak ranks near the end)
                others = [n for n in pool_order if n not in current.effect.split("+")]
                joint = [combine(current, current_res["params"], cand_by_name[n])
                         for n in others]
                if not joint:
                    break
                cand_by_name.update({c.effect: c for c in joint})
                _add_force_hints(joint, current, current_res, base, events, log)
                log(f"on top of {current.effect}: {len(joint)} candidates screened again")
                sub = DiagnoseOptions(**{**opt.__dict__, "refine": opt.second})
                trial = [r for r in _search(joint, sub, sims, log, current_bins)
                         if "params" in r]
                fitted.update({frozenset(r["effect"].split("+")): r for r in trial})
            if not trial:
                break
            best, step = None, None
            ordered = sorted(trial, key=lambda r: (r.get("order", math.inf),
                                                   _held_score(r["bins"], current_bins)))
            if current is not None:  # (a friction law that balances the piston's forces)
                ordered = prefer_force_balance(ordered, current, events, opt, log)
            rounds.append([r["effect"] for r in ordered])
            if current is not None:  # the two best that lower what is left
                ordered = lowering(ordered, current_bins, all_blocks)
            ordered = ordered[:2]
            for res in ordered:
                step = _step(res, current_bins, current_err, all_blocks, counts, rng, opt,
                             first=current is None)
                if step["localized_point"] and not step["significant"]:
                    _localized_step(step, res, current_bins, _reference_ev(
                        base, current.effect if current else None, current_res), counts, opt)
                steps.append(step)
                log(f"selection: {res['effect']} part score {step['part_score']:.3f} "
                    f"(upper {step['part_score_upper']:.3f}), gain {step['gain']:.3f}; "
                    f"consistent {step['consistency']['consistent']} -> "
                    f"{'kept' if step['significant'] else 'not kept'}")
                if step["significant"]:
                    best = res
                    if "apply" in best:  # its values on the whole run (_search)
                        best.pop("apply")()
                    break
                # (the next one is judged too: its point score is higher, but its bound can
                # be lower; on MOC data a leak's was, behind a line_friction of wide bound)
            # exchange: a runner-up of this round that leaves significantly less error
            refined = [r for r in found if r.get("refined")] if current is None else trial
            best, tests = exchange(refined, best, current_bins, all_blocks, counts, rng, opt,
                                   current is None, log)
            swaps += tests
            pathed_now = False
            if best is None and current is not None and "+" not in current.effect \
                    and not pathed:  # nothing on top of the first choice: another path
                pathed = pathed_now = True
                alt, best, tests = exchange_path(current_res, found, cand_by_name, pool_order,
                                                 base_bins, sims, opt, log, rng, all_blocks,
                                                 counts)
                swaps += tests
                if alt is not None:
                    cand_by_name[alt.effect] = alt
            elif best is None and current is None and not pathed:  # nothing alone: a pair
                pathed = pathed_now = True  # whose effects mask each other (masked_pair)
                alt, best, tests = masked_pair(found, cand_by_name, pool_order, base_bins,
                                               sims, opt, log, rng, all_blocks, counts)
                swaps += tests
                if alt is not None:
                    cand_by_name[alt.effect] = alt
            if best is None:
                break
            if "apply" in best:  # (a replacement's values on the whole run)
                best.pop("apply")()
            current, current_res = cand_by_name[best["effect"]], best
            if "+" in best["effect"] and not pathed_now:  # exchange step: does an earlier
                # choice still belong? (a pair from exchange_path was compared already)
                current, current_res, tests = swap_step(
                    current, current_res, cand_by_name, fitted, pool_order, sims, opt, log,
                    rng, all_blocks, counts)
                swaps += tests
                cand_by_name[current.effect] = current
                best = current_res
            current_bins, current_err = best["bins"], best["error_after"]
            if current_err <= 2.0 * opt.explained:  # what is left is about the noise: an
                break  # effect of plausible size leaves far more than that
        selected_entry = _entry(current_res, e_before_held) if current_res else None
        final_ev = None
        if selected_entry is not None:
            out = _evaluate(selected_entry["effect"], _values(selected_entry))
            final_ev = out[3] if out is not None else None
    finally:
        _PARTS = None
        if pool is not None:
            pool.shutdown()
    # which baseline failure windows the leading candidates fix
    for entry in ranking[: opt.refine]:
        out = _evaluate(entry["effect"], _values(entry))
        if out is None:
            continue
        ev = out[3]
        fixed = []
        new_windows = failure_windows(ev, phases(ev), signatures=False)  # (open or not)
        for i, w in enumerate(base.windows):
            still = any(n["signal"] == w["signal"] and n["t_start"] <= w["t_end"]
                        and n["t_end"] >= w["t_start"] for n in new_windows)
            if not still:
                fixed.append(i)
        entry["fixes_windows"] = fixed
        entry["error_after_full_run"] = round(ev.error(), 4)
    verdict, summary, selected, mismatch = _verdict(
        base, opt, ranking, selected_entry, final_ev, events, e_before_held)
    verdict, summary = structural_remainder(verdict, summary, selected, final_ev, events,
                                            mismatch, opt)
    alike = lookalikes(ranking, opt) if selected and ranking and \
        ranking[0]["effect"] == selected[0]["effect"] else []
    if alike:
        summary += "; on this run it cannot be told from " + ", ".join(
            f"{a['effect']} (held-out part score within {a['part_score_margin']:.0%}, the "
            f"two fitted models {a['distance']:.3g} noise floors apart{_differ_note(a)})"
            for a in alike) + \
            ": `hydrig diagnose --advise` proposes a test run that separates them"
    if selected:
        summary += _nested_summary(ranking, opt)
    timings = {"total_s": round(time.perf_counter() - t_start, 2), "workers": workers,
               "candidates": len(cands),
               "simulations": sims.count,
               "simulations_ranking": sum(r["sims"] for r in ranking)}
    return Diagnosis(base, ranking, verdict, summary, noise, timings, selected, mismatch,
                     steps, selected_entry if selected else None, alike, rounds, swaps)


def _nests(rich: str, simple: str) -> bool:
    """Does the (combined) candidate ``rich`` nest ``simple``: the same effects but one,
    and that one of ``rich`` nests (``Effect.nests``, transitively) that one of ``simple``
    (``a+lugre_friction`` nests ``a+stribeck_friction``)."""
    from ..physics.effects.base import nested_effects

    a, b = rich.split("+"), simple.split("+")
    if len(a) != len(b):
        return False
    extra_a, extra_b = [n for n in a if n not in b], [n for n in b if n not in a]
    return len(extra_a) == len(extra_b) == 1 and extra_b[0] in nested_effects(extra_a[0])


def nest_point(values: dict[str, float], effect: str, to: Candidate,
               config: RigConfig) -> dict[str, float] | None:
    """The knobs of candidate ``to`` at the fitted ``values`` of ``effect``, where one of
    the two nests the other (:func:`_nests`): the richer law at the nested one's point (its
    limit, ``Effect.nest_values``: LuGre at a viscous fit is sigma2 = b with no Coulomb
    level), or the nested law at the richer one's point projected onto it (a Stribeck curve
    at LuGre's steady curve); clipped to the knobs' ranges. None when they do not nest."""
    if _nests(effect, to.effect):
        rich, simple, up = effect, to.effect, False
    elif _nests(to.effect, effect):
        rich, simple, up = to.effect, effect, True
    else:
        return None
    r = next(n for n in rich.split("+") if n not in simple.split("+"))
    s = next(n for n in simple.split("+") if n not in rich.split("+"))
    src = {n: _resolved(n, given, config) for n, given in
           parts(effect, {k: v for k, v in values.items() if k != SHIFT}, config).items()}
    own = src.pop(r if not up else s)
    link = registry.get(r).nest_values.get(s, {})
    if up:  # the richer law's parameters from the nested one's
        mapped = {n: (own[v] if isinstance(v, str) else v) for n, v in link.items()}
        names = registry.get(r).Params.specs()
    else:  # the nested law's from the richer one's (its limit values dropped)
        mapped = {v: own[n] for n, v in link.items() if isinstance(v, str)}
        names = registry.get(s).Params.specs()
    to_name = r if up else s  # (what the source leaves open: as the config gives it)
    src[to_name] = _resolved(to_name, {**{n: v for n, v in own.items() if n in names},
                                       **mapped}, config)
    first = to.effect.split("+")[0]
    point: dict[str, float] = {}
    for k in to.knobs:
        eff, _, param = k.name.rpartition(":")
        got = src.get(eff or first, {})
        if param.endswith(EXCESS):
            base = param[: -len(EXCESS)]
            over = registry.get(eff or first).excess_params[base]
            if base not in got or over not in got:
                return None
            x = float(got[base]) - float(got[over])
        elif param in got and isinstance(got[param], (int, float)):
            x = float(got[param])
        else:
            return None
        point[k.name] = min(max(x, k.lo), k.hi)
    if SHIFT in values:
        point[SHIFT] = values[SHIFT]
    return point


def _nested_starts(targets: list[_Fit], fits: list[_Fit], sims: _Sims, log) -> list[_Fit]:
    """Each of the ``targets`` tried at the fitted point of every other fit it nests or is
    nested in (:func:`nest_point`): a richer law fits the fitted blocks at least as well as
    the law it nests, at that law's point; a search that ended worse missed it (LuGre
    fitted with sigma2 = 31 N s/m for the hidden 784 N s/m, behind the Stribeck curve it
    contains), and the nested rule (:func:`prefer_nested`) would compare a miss, not the
    laws. And a nested law is tried at the richer one's steady curve. All such points are
    simulated at once; returns the targets whose fit they improved (to be polished again)."""
    work, before = [], {id(f): f.best["error_fit"] for f in targets}
    for a in targets:
        for b in fits:
            if a is b or "params" not in a.best or "params" not in b.best:
                continue
            point = nest_point(b.best["params"], b.cand.effect, a.cand, _TARGET.config)
            if point is not None:
                work.append((a, point))
    if not work:
        return []
    sims.batch(work)
    moved = [a for a in targets if a.best["error_fit"] < before[id(a)]]
    for a in moved:
        log(f"nested start {a.cand.effect:24s} error {before[id(a)]:.4g} -> "
            f"{a.best['error_fit']:.4g} (fit) at a nested law's fitted point")
    return moved


def prefer_nested(fits: list[tuple[str, np.ndarray | None, float]],
                  ref_bins: np.ndarray | None, opt: DiagnoseOptions, log=None
                  ) -> list[tuple[str, dict[str, Any] | None]]:
    """The ranking's order, with a law ahead of every richer law that nests it
    (``Effect.nests``) unless the richer one is significantly better on held-out data: the
    richer law goes just behind the simpler (the laws between keep their places: a third
    law that scores better than the simpler one is not pushed down by the move).

    ``fits``: (candidate, per-bin error, held-out part score). Sorted by part score first;
    then for each richer law ranked above a law it nests, the held-out part score of the
    richer against the simpler (:func:`part_score` with the simpler's bins as the base:
    the typical held-out part's share of the simpler law's squared error that the richer
    one leaves) and its upper confidence bound (block bootstrap over the held-out blocks,
    ``opt.confidence``). A richer law that fits more parameters always gains on the blocks
    it was fitted on; only when it leaves less on the held-out ones with confidence (upper
    bound below 1) does the run carry evidence for what it adds (a breakaway, bristles);
    otherwise the simpler is the diagnosis' answer (parsimony: the nested law is the null
    hypothesis) and the richer a look-alike the run cannot separate from it. Returns
    (candidate, note or None) in order; the note is on the simpler law now ahead."""
    order = sorted(fits, key=lambda f: f[2])
    notes: dict[str, dict[str, Any]] = {}
    if _PARTS is None or len(order) < 2:
        return [(f[0], None) for f in order]
    _, counts, _, held = _PARTS
    rng = np.random.default_rng(4242)
    for _ in range(len(order) ** 2):  # nesting is a strict order: this ends
        moved = False
        for i, (rich, rich_bins, _) in enumerate(order):
            for j in range(i + 1, len(order)):
                simple, simple_bins, _ = order[j]
                if simple_bins is None or rich_bins is None or not _nests(rich, simple):
                    continue
                score, upper = part_score(simple_bins, rich_bins, counts, held, rng,
                                          opt.bootstrap, opt.confidence)
                if upper < 1.0:
                    if log is not None:
                        log(f"nested: {rich} ahead of {simple} (which it nests; held-out part "
                            f"score {score:.3f}, upper {upper:.3f}: significantly better)")
                    continue  # the richer law earns its parameters
                notes[simple] = {"nested_in": rich, "part_score": round(score, 4),
                                 "part_score_upper": round(upper, 4),
                                 "limit": _nest_limit(rich, simple)}
                if log is not None:
                    log(f"nested: {simple} ahead of {rich} (which nests it; held-out part "
                        f"score {score:.3f}, upper {upper:.3f}: not significantly better)")
                order.insert(j, order.pop(i))  # the richer law just behind the simpler
                moved = True
                break
            if moved:
                break
        if not moved:
            break
    return [(f[0], notes.get(f[0])) for f in order]


def _nest_limit(rich: str, simple: str) -> str:
    """The parameter limit in which ``rich`` becomes ``simple`` (the chain's ``nests``)."""
    from ..physics.effects.base import nested_effects

    a = next(n for n in rich.split("+") if n not in simple.split("+"))
    b = next(n for n in simple.split("+") if n not in rich.split("+"))
    chain, here = [], a
    while here != b:  # along the declared links towards b
        links = registry.get(here).nests
        here = next(n for n in links if n == b or b in nested_effects(n))
        chain.append(f"{links[here]} ({here})")
    return "; then ".join(chain)


def _nested_summary(ranking: list[dict[str, Any]], opt: DiagnoseOptions) -> str:
    """The summary's sentence on a leader that a richer law nests and the run cannot
    separate from it (:func:`prefer_nested`)."""
    if not ranking or not ranking[0].get("nested"):
        return ""
    lead, note = ranking[0], ranking[0]["nested"]
    return (f"; {lead['effect']} is nested in {note['nested_in']} ({note['limit']}), which "
            f"is not significantly better on held-out data (it leaves "
            f"{100 * note['part_score']:.0f} % of {lead['effect']}'s typical held-out error, "
            f"<= {100 * note['part_score_upper']:.0f} % at {100 * opt.confidence:.0f} %): the "
            "simpler "
            "law is named, the richer is a look-alike this run cannot separate from it "
            "(`hydrig diagnose --advise` proposes a test run that separates them)")


def lookalikes(ranking: list[dict[str, Any]], opt: DiagnoseOptions) -> list[dict[str, Any]]:
    """The runners-up the run cannot tell from the leader: a held-out part score within
    ``lookalike_margin`` of the leader's, and fitted models that differ by less than the
    failure threshold or than 1.5 times what the better of the two leaves of the measurement
    (``identifiability.distance``; the structural mismatch is not white noise, so a
    difference no larger than it is no evidence for either). On a rig that moves at one speed
    per direction, Coulomb-like seal friction and LuGre or Stribeck friction are such.

    Each comes with what the run does say: the held-out samples where the two fitted models
    (both at their values fitted on the even blocks) differ by more than one noise floor
    (:func:`where_they_differ`), the squared error each leaves there, and which of the two
    they favour (``favours``, None within ``lookalike_margin``)."""
    from .identifiability import distance

    lead = ranking[0]
    if "part_score" not in lead:
        return []
    out_lead = _evaluate(lead["effect"], _values(lead))
    if out_lead is None:
        return []
    ev_lead = out_lead[3]
    target = ev_lead.target
    held_lead = _evaluate(lead["effect"], {**lead["params"], SHIFT: lead["command_shift_s"]})
    found = []
    for r in ranking[1:3]:
        margin = r.get("part_score", math.inf) / max(lead["part_score"], 1e-12) - 1.0
        if margin > opt.lookalike_margin:
            continue
        out = _evaluate(r["effect"], _values(r))
        if out is None:
            continue
        d = distance(target, ev_lead, out[3])
        if d < max(target.options.threshold, 1.5 * min(ev_lead.error(), out[3].error())):
            item = {"effect": r["effect"], "part_score_margin": round(max(margin, 0.0), 4),
                    "distance": round(d, 3)}
            if held_lead is not None and _MASKS is not None:
                item.update(where_they_differ(held_lead[3], out[3], _MASKS[1], lead["effect"],
                                              r["effect"], opt.lookalike_margin))
            found.append(item)
    return found


def _differ_note(item: dict[str, Any]) -> str:
    n = item.get("samples_where_they_differ")
    if not n:
        return ""
    fav = item.get("favours")
    return (f"; on the {n} held-out samples where they differ, "
            + (f"{fav} leaves less error" if fav else "neither leaves clearly less error"))


def where_they_differ(ev_a, ev_b, held: np.ndarray, name_a: str, name_b: str,
                      margin: float = 0.05) -> dict[str, Any]:
    """Two fitted models judged where they disagree: the held-out samples at which their
    outputs differ by more than one noise floor (sum over the signals of the squared
    difference in noise floors above 1), the squared error (noise floors squared) each
    leaves on them, and the name of the one with the smaller (None when they are within
    ``margin`` of each other, or when the models differ nowhere). Everywhere else the two are
    the same model, and the part score there only repeats the structural mismatch both
    leave; these samples are where a friction law's own signature (a breakaway, a
    velocity-proportional force at another speed) would show."""
    target = ev_a.target
    m = ev_a.mask() & ev_b.mask() & held
    diff = np.zeros(m.shape)
    sse_a = np.zeros(m.shape)
    sse_b = np.zeros(m.shape)
    for n in target.names:
        s = target.noise[n]
        diff += np.nan_to_num((ev_a.model[n] - ev_b.model[n]) / s) ** 2
        sse_a += np.nan_to_num(ev_a.residual[n] / s) ** 2
        sse_b += np.nan_to_num(ev_b.residual[n] / s) ** 2
    sel = m & (diff > 1.0)
    a, b = float(sse_a[sel].sum()), float(sse_b[sel].sum())
    favours = None
    if sel.any() and abs(a - b) > margin * max(min(a, b), 1e-12):
        favours = name_a if a < b else name_b
    grid = target.grid
    return {"samples_where_they_differ": int(sel.sum()),
            "times_where_they_differ_s": [round(float(grid[sel][0]), 3),
                                          round(float(grid[sel][-1]), 3)] if sel.any() else [],
            "held_out_sse_there": {name_a: round(a, 1), name_b: round(b, 1)},
            "favours": favours}


def _verdict(base: Comparison, opt: DiagnoseOptions, ranking: list[dict[str, Any]],
             chosen: dict[str, Any] | None, final_ev, events: np.ndarray,
             e_before_held: float) -> tuple[str, str, list[dict[str, Any]], dict[str, Any]]:
    """The verdict from the forward selection (module doc, "Verdicts")."""
    numerical = base.metrics.get("numerical_error")
    ev0 = base.evaluation
    labels = base.labels
    if chosen is None or final_ev is None:
        early = event_mask(ev0, labels, opt.settle)
        attr = attribute(base, ev0, labels, events, numerical, None, opt.form_tolerance,
                         early)
        unknown = [w for w in attr if w.get("kind") == "unknown"]
        mismatch = {"error": base.metrics["error"],
                    "error_in_line_transients": round(ev0.error(events), 3),
                    "error_elsewhere": round(ev0.error(~events), 3), "windows": attr}
        best = ranking[0] if ranking else None
        if unknown or not attr:
            summary = ("no candidate removes a significant share of the error: the missing "
                       "effect is not in the library yet (see the failure windows for its "
                       "signature)")
            if best:
                summary += f"; the best candidate, {best['effect']}, is not significant"
            return "not in library", summary, [], mismatch
        return ("no effect found",
                f"no candidate removes a significant share of the error; what remains "
                f"({base.metrics['error']:.3g} noise floors of structural mismatch) lies in "
                "the line transients after valve switchings and end stops, is numerical, or "
                f"is within {100 * opt.form_tolerance:.2g} % of the signals' levels (the "
                "model's form: hoses, line losses, integrator): no missing effect is claimed",
                [], mismatch)
    names = chosen["effect"].split("+")
    params = parts(chosen["effect"], _values(chosen))
    selected = [{"effect": n, "params": {k: v for k, v in params[n].items() if k != SHIFT},
                 "explanation": registry.get(n).explanation} for n in names]
    # the final model's own mid-stroke stops (a telescopic stage engaging) ring the lines
    # as the end stops do: line transients too, for the attribution
    events = events | stop_mask(final_ev, opt.event_window)
    early = event_mask(base.evaluation, base.labels, opt.settle) | stop_mask(final_ev,
                                                                             opt.settle)
    attr = attribute(base, final_ev, phases(final_ev), events, numerical, " + ".join(names),
                     opt.form_tolerance, early)
    err_all = round(final_ev.error(), 3)
    mismatch = {"error": err_all, "error_in_line_transients": round(final_ev.error(events), 3),
                "error_elsewhere": round(final_ev.error(~events), 3), "windows": attr}
    unknown = [w for w in attr if w.get("kind") == "unknown"]
    what = " + ".join(names)
    expl = "; ".join(f"{s['effect']}: {s['explanation']}" for s in selected)
    if err_all <= opt.explained or min(chosen["error_after"], chosen.get(
            "error_after_applied", math.inf)) <= opt.explained:
        return ("explained", f"missing: {what} ({expl}); it brings the held-out error from "
                f"{e_before_held:.3g} to {chosen['error_after']:.3g} noise floors",
                selected, mismatch)
    if not unknown:
        return ("explained", f"missing: {what} ({expl}); the held-out error falls from "
                f"{e_before_held:.3g} to {chosen['error_after']:.3g} noise floors, with "
                f"{err_all:.3g} noise floors of structural mismatch left (in the line "
                "transients after valve switchings and end stops, numerical, or within "
                f"{100 * opt.form_tolerance:.2g} % of the signals' levels)",
                selected, mismatch)
    return ("partly explained", f"{what} ({expl}) removes a significant share of the "
            f"error (held-out {e_before_held:.3g} -> {chosen['error_after']:.3g} noise "
            f"floors), but {len(unknown)} failure window(s) of unknown kind remain outside "
            "the line transients: something else is missing as well", selected, mismatch)


def structural_remainder(verdict: str, summary: str, selected: list[dict[str, Any]],
                         final_ev, events: np.ndarray, mismatch: dict[str, Any],
                         opt: DiagnoseOptions) -> tuple[str, str]:
    """The verdict once more where only structural effects were selected
    (``Effect.structural``: the hoses' wall friction, model form that every rig has).

    Such an effect explains a share of any run: that it was selected says nothing about
    whether something else is missing as well. What a line loss cannot explain is a force
    on the piston: in steady motion it moves both port pressures so that the piston's
    force balance holds (:mod:`.remainder`). So the force the final model lacks against
    the rod's motion (``mismatch["force_remainder"]``, recorded whenever something is selected) is
    judged (:func:`.remainder.judge`: above 3 noise floors of the force and 2 % of the
    force the chambers carry): where it is significant, an "explained" that rests on
    structural effects alone becomes *partly explained* (a level over the whole stroke: a
    friction or load that the library has, which the search did not fit), or *not in
    library* (a force over a part of the stroke only: no library effect gives one). On moc
    data with nothing hidden the force left is 1-3 N (0.3 noise floors, seeds 1-5), with a
    hidden Stribeck or LuGre law 240-330 N, with a friction band 650-950 N over 9 cm of
    the stroke; line transients (``events``, and the final model's own stops) are left
    out."""
    from .remainder import force_remainder, judge

    if final_ev is None:
        return verdict, summary
    rem = force_remainder(final_ev, events | stop_mask(final_ev, opt.event_window))
    if rem is None:
        return verdict, summary
    found = judge(rem, opt.form_tolerance)
    mismatch["force_remainder"] = {**rem, **found}
    names = [s["effect"] for s in selected]
    if verdict != "explained" or not names or not found["significant"] or not all(
            registry.get(n).structural for n in names):
        return verdict, summary
    what = " + ".join(names)
    parts_ = []
    for d in found["directions"]:
        r = rem[d]
        where = (f" over x = {r['stretch_m'][0]:.3g}-{r['stretch_m'][1]:.3g} m"
                 if "stretch_m" in r else "")
        peak = max((b[2] for b in r["bands"]), key=abs)
        parts_.append(f"{d} {r['force_n']:.0f} N on average ({r['noise_floors']:.3g} noise "
                      f"floors of the force; up to {peak:.0f} N{where}) at "
                      f"{1e3 * r['speed_m_s']:.0f} mm/s")
    lacking = "; ".join(parts_)
    left = mismatch.get("error_elsewhere")
    head = (f"{what} explains the hoses' share of the error, but a force on the piston that "
            f"no line loss gives remains ({left} noise floors outside the line transients): "
            f"in steady motion the measured pressures push against the rod's motion "
            f"harder than the model's: {lacking}")
    if found["localized"]:
        return ("not in library", head + "; it acts over a part of the stroke only, which "
                "no effect in the library gives (a friction band, a scored tube, a load from "
                "a position on): the missing effect is not in the library yet")
    kind = ("a friction against the motion (Coulomb, Stribeck, LuGre, viscous, seal) that "
            "the search did not fit" if found["against"] else
            "a force of one sign whichever way the rod moves: a load the model lacks, or "
            "an offset of a pressure transducer")
    return ("partly explained", head + f"; over the whole stroke: {kind}")


def apply(cfg: RigConfig, entry: dict[str, Any], path) -> RigConfig:
    """``cfg`` with the effect(s) of ``entry`` (a ranking row, or ``Diagnosis.chosen``)
    enabled at their fitted values, written to ``path``."""
    values = entry.get("params_applied", entry["params"])
    new = cfg
    for name, params in parts(entry["effect"], values, cfg).items():
        new = new.with_effect(name, True, **params)
    notes = new.raw.get("notes") or []
    notes = [*list(notes), f"{entry['effect']} enabled by hydrig diagnose --apply "
             f"(fitted: {values})"]
    new.raw["notes"] = notes
    new.dump(path)
    new.source = str(path)
    return new
