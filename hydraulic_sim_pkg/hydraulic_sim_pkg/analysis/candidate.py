"""The candidates of a diagnosis: its options, the knobs (fitted parameters) of each
registered effect that the rig can host, and how knob values become effect parameters.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from ..errors import ConfigError
from ..physics.effects import registry
from ..sim.config import RigConfig
from . import state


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
    held_split: bool = True  # ... or max_part_score and the held-out half (selection._held_split)
    balance_fit: bool = True  # friction laws' steady knobs held to the piston's force
    #                           balance (force_balance.balance_fit; README, "Friction laws
    #                           held to the force balance")
    strong_gain: float = 0.75  # ... outside the transients too, unless it removes this
    strong_gain_lower: float = 0.5  # share of all of it (and this share with confidence)
    strong_gain_lower_next: float = 0.0  # the same bound for the second and third effect
    #                                      (selection._step: what strong means there)
    max_outside_growth: float = 1.5  # a strong gain is no finding where outside the
    #                                  transients the typical part keeps more than this
    #                                  times its error (selection._step: another form)
    consistency_tolerance: float = 0.25  # see consistency()
    confidence: float = 0.95  # ... with this confidence (block bootstrap)
    max_effects: int = 3  # forward selection: at most this many effects together
    second: int = 6  # candidates refined on top of the current selection (all are screened;
    #                  with 4 a viscous force under a valve lag was screened 5th and never
    #                  refined: lumped-generator pairs named both in 3 of 5, with 6 in 7 of 8)
    model_form_first: bool = True  # a structural fit that passes a round's test as well as
    #                                its choice goes first (selection.model_form_first)
    exchange_dominant: float = 0.5  # first-round exchange (swap_test): a runner-up leaving
    #                                 at most this share of the choice's held-out error need not be
    #                                 better outside the transients too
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
    #                                   run's samples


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
                key, v = f"{name}{sep}{base}", _given(eff, over, own, state._TARGET.config
                                                      if state._TARGET is not None else None) + v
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


def fmt_values(values: dict[str, float]) -> str:
    """Knob values for the progress log: ``name value`` (4 significant digits), comma-joined."""
    return ", ".join(f"{k} {v:.4g}" for k, v in values.items())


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
