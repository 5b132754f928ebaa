"""Identification matrix: hide effects in turn, diagnose, record where they rank.

Each case: random plausible parameters for the hidden effect(s), transducer noise and 12-bit
quantisation, a random logger start offset, a fresh noise seed. The diagnosis must rank the
hidden effect first (and bring the error to within ``explained`` noise floors once applied).

Where the data come from (``truth``):

- the project's own model (a :class:`RigConfig`, the default: ``cfg`` itself; draws from
  ``PLAUSIBLE``), through :func:`.synthetic.measure`;
- any :class:`Generator`: an object with ``name``, ``draw(effect, rng)`` and
  ``measure(hidden, seed, offset) -> MeasuredRun`` -- such as the independent truth
  generator of the test suite (``tests/truthgen``, ``tests.truthgen.source.TruthGenerator``),
  whose data carry model-form mismatch as real measurements do.

A case hides nothing (the no-effect case: the diagnosis must claim nothing), one effect, two
at once (both should be named), or one the library lacks (the verdict must be "not in
library"). :func:`summary` gives the figures of issue 9's "Done when".
"""

from __future__ import annotations

import math
import time
import zlib
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..physics.effects import registry
from ..sim.config import RigConfig
from .diagnose import DiagnoseOptions, candidates, diagnose
from .measurement import MeasuredRun
from .synthetic import measure

#: effect -> parameter -> (low, high): the range hidden values are drawn from (log-uniform
#: when high/low > 5). Chosen to be physically plausible for the seed 000 rig and large
#: enough to matter; documented here so the tests say what they claim.
PLAUSIBLE: dict[str, dict[str, tuple[float, float]]] = {
    "viscous_friction": {"coefficient": (3e3, 2e4)},
    "stribeck_friction": {"coulomb_force": (100.0, 400.0), "static_force": (600.0, 1500.0),
                          "stribeck_velocity": (0.005, 0.03)},
    "lugre_friction": {"coulomb_force": (100.0, 400.0), "static_force": (600.0, 1500.0),
                       "viscous_coefficient": (500.0, 3000.0)},
    "seal_pressure_friction": {"base_force": (50.0, 300.0),
                               "pressure_coefficient": (5e-5, 3e-4)},
    "internal_leakage": {"coefficient": (5e-13, 5e-12)},
    "external_leakage": {"coefficient_a": (5e-13, 5e-12)},
    "pump_volumetric_efficiency": {"efficiency_at_rated": (0.8, 0.95)},
    "valve_time_constant": {"time_constant": (0.01, 0.08)},
    "valve_dead_time": {"dead_time": (0.02, 0.15)},
    "valve_overlap": {"overlap": (1.0, 4.0)},
    "entrained_air": {"air_fraction": (0.005, 0.05)},
    "chamber_air": {"air_fraction": (0.005, 0.05)},
    "hose_compliance": {"wall_modulus": (5e7, 5e8)},
    "telescopic_coupling": {"contact_position": (0.0, 0.05),
                            "return_conductance": (4e-8, 8e-8)},
    "end_cushion": {"damping": (5e4, 5e5)},
    "sensor_offset": {"offset": (0.3e5, 2e5)},
    "sensor_gain": {"gain_error": (0.02, 0.08)},
    "sensor_lag": {"time_constant": (0.005, 0.05)},
    "oil_temperature": {"temperature": (318.15, 343.15)},
}

CHANNELS = ("cylinder/port_a", "cylinder/port_b", "cylinder/position", "valve/command")


def effect_rng(seed: int, effect: str) -> np.random.Generator:
    """The random stream of one hidden effect of a case: its own per effect (keyed on the
    name), so that two cases of one seed do not share values (Stribeck and LuGre had the
    same F_c and F_s when both were drawn from the case's one stream)."""
    return np.random.default_rng([seed, zlib.crc32(effect.encode())])


def draw(effect: str, rng: np.random.Generator) -> dict[str, float]:
    """Random plausible parameters of ``effect``."""
    ranges = PLAUSIBLE.get(effect)
    if ranges is None:
        cls = registry.get(effect)
        ranges = {n: (0.5 * d, 2.0 * d) for n, (_, d) in cls.Params.specs().items()
                  if isinstance(d, float) and d > 0}
    out = {}
    for name, (lo, hi) in ranges.items():
        if lo > 0 and hi / lo > 5:
            out[name] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        else:
            out[name] = float(rng.uniform(lo, hi))
    return out


class Generator(Protocol):
    """A source of measurements with hidden effects (see the module doc)."""

    name: str

    def draw(self, effect: str, rng: np.random.Generator) -> dict[str, Any]: ...

    def measure(self, hidden: dict[str, dict[str, Any]], seed: int, offset: float
                ) -> MeasuredRun: ...


def _found_as(gen: Any, name: str) -> tuple[str, ...]:
    """The library effects that name the hidden ``name`` (``Generator.found_as``, optional:
    a generator whose effect of that name has the physics of more than one library effect
    says so; default: the effect of that name)."""
    fn = getattr(gen, "found_as", None)
    return tuple(fn(name)) if fn is not None else (name,)


#: a diagnosis that claims to have found something
CLAIMS = ("explained", "partly explained")


@dataclass
class Case:
    hidden: str | None  # the hidden effect, "a+b" for two, None for none
    params: dict[str, Any]  # its drawn parameters ({effect: params} for two)
    rank: int | None  # best 1-based rank of a hidden effect (None: not ranked / none hidden)
    verdict: str
    leader: str | None
    error_before: float
    error_after: float | None  # held-out error of the hidden effect, fitted
    error_applied: float | None  # whole-run error once applied (when it leads)
    seconds: float  # the diagnosis alone (not the making of the measurement)
    ranking: list[dict[str, Any]]
    truth: str = "own"
    hidden_names: list[str] = field(default_factory=list)
    ranks: dict[str, int | None] = field(default_factory=dict)
    top3: list[str] = field(default_factory=list)
    fitted: dict[str, dict[str, tuple[Any, Any]]] = field(default_factory=dict)  # (hidden, fit)
    noise_floor: dict[str, float] = field(default_factory=dict)
    in_library: bool = True  # every hidden effect is a registered one
    named_all: bool = False  # every hidden effect among the first len(hidden) (or selected)
    summary: str = ""
    selected: list[str] = field(default_factory=list)  # the effects the diagnosis selected
    #: hidden name -> the library effect that ranked best of those that name it
    found_as: dict[str, str | None] = field(default_factory=dict)
    #: ``rank`` in the first ranking (each candidate alone against the baseline); ``rank``
    #: is in the ranking the diagnosis reports: the missing effects, screened on top of a
    #: selected structural effect (``Diagnosis.model_form``) when there is one
    rank_first_round: int | None = None
    beside: list[str] = field(default_factory=list)  # Diagnosis.model_form's effects
    #: the forward selection's steps (Diagnosis.steps: each tried fit's figures, decision)
    steps: list[dict[str, Any]] = field(default_factory=list)
    #: the forward selection's rounds (Diagnosis.rounds: each round's fits, best first) and
    #: exchange tests (Diagnosis.swaps), to tell why a hidden effect was not selected
    rounds: list[list[str]] = field(default_factory=list)
    swaps: list[dict[str, Any]] = field(default_factory=list)
    made_seconds: float = 0.0  # the making of the measurement (the truth's run)

    @property
    def claims(self) -> bool:
        return self.verdict in CLAIMS

    @property
    def explained(self) -> bool:
        """The verdict "explained", or, for a hidden structural effect (``line_friction``
        hidden in the own model), "no effect found" with it reported as model form (no
        missing effect, the model's form corrected: ``analysis.model_form``)."""
        return self.verdict == "explained" or (
            self.verdict == "no effect found" and bool(self.hidden_names)
            and set(self.hidden_names) <= set(self.beside))


def _hidden_names(hidden: str | tuple[str, ...] | list[str] | None) -> list[str]:
    if hidden is None:
        return []
    if isinstance(hidden, str):
        return [h for h in hidden.split("+") if h]
    return list(hidden)


def run_case(cfg: RigConfig, hidden: str | tuple[str, ...] | list[str] | None, seed: int,
             options: DiagnoseOptions | None = None,
             truth: RigConfig | Generator | None = None,
             known: dict[str, tuple[str, ...]] | None = None,
             fixed: dict[str, dict[str, Any]] | None = None,
             own_streams: bool = False) -> Case:
    """Hide ``hidden`` (a name, "a+b" or a tuple for two, None for nothing) in ``truth``
    (default: ``cfg`` itself), measure, diagnose with ``cfg``.

    ``own_streams``: each hidden effect drawn from its own stream of ``seed``
    (:func:`effect_rng`), as ``bench_identify.py`` draws them, so that the cases of one seed
    share no values; else from the case's one stream (the tests' cases were drawn so).

    ``known``: effect -> parameters the user knows (a telescopic cylinder's stage geometry,
    read off its drawing): the diagnosis' config entry of that effect (disabled) carries
    their hidden values, so the search is centred on them and they are not drawn from the
    library's defaults. ``fixed``: effect -> parameter -> value that replaces the draw (the
    draw is made all the same, so the rest of the case, its noise and logger start, stays).

    A ``truth`` config with a finer exchange step than ``cfg`` makes data the model's own
    discretisation does not reproduce, as a real rig's would not (the logger's start is then
    on the truth's grid, off the model's). A :class:`Generator` makes data with model-form
    mismatch (and draws the hidden values itself)."""
    names = _hidden_names(hidden)
    rng = np.random.default_rng(seed)
    gen = truth if truth is not None and not isinstance(truth, RigConfig) else None
    drawn = {n: (gen.draw if gen else draw)(n, effect_rng(seed, n) if own_streams else rng)
             for n in names}
    offset = float(rng.uniform(0.05, 0.25))
    for n, values in (fixed or {}).items():
        if n in drawn:
            drawn[n] = {**drawn[n], **values}
    for n, params in (known or {}).items():
        if n in drawn:
            given = {p: list(drawn[n][p]) if isinstance(drawn[n][p], tuple | list)
                     else drawn[n][p] for p in params if p in drawn[n]}
            cfg = cfg.with_effect(n, n in cfg.enabled_effects(), **given)
    t0 = time.perf_counter()
    if gen is not None:
        measured = gen.measure(drawn, seed, offset)
        truth_name = gen.name
    else:
        measured = measure(truth or cfg, drawn, offset=offset, seed=seed,
                           channels=CHANNELS).measured
        truth_name = "own"
    # (the diagnosis is timed alone: the moc generator takes 4-5 s to make a run, which
    # a user's measurement does not)
    made = time.perf_counter() - t0
    t0 = time.perf_counter()
    diag = diagnose(measured, cfg, options or DiagnoseOptions())
    seconds = time.perf_counter() - t0
    accept = {n: _found_as(gen, n) for n in names}
    form = [s["effect"] for s in diag.model_form]
    # the ranking the diagnosis reports (the missing effects, on top of a selected structural
    # effect: analysis.model_form); a hidden structural effect (line_friction hidden in the
    # own model) is reported as model form, and its place is in the first ranking
    rows = {n: diag.first_ranking if all(a in registry.available()
                                          and registry.get(a).structural for a in accept[n])
            else diag.ranking for n in names}
    found_as, ranks = {}, {}
    for n in names:
        ranked_n = [r["effect"] for r in rows[n]]
        found_as[n] = min((a for a in accept[n] if a in ranked_n), key=ranked_n.index,
                          default=None)
        ranks[n] = ranked_n.index(found_as[n]) + 1 if found_as[n] else None
    ranked = [r["effect"] for r in diag.ranking]
    best = min((r for r in ranks.values() if r), default=None)
    best_name = min((n for n in names if ranks[n]), key=lambda n: ranks[n], default=None)
    selected = [s["effect"] for s in diag.selected] + [f for f in form if any(
        f in accept[n] for n in names)]
    first = [r["effect"] for r in diag.first_ranking]
    first_best = min((first.index(a) + 1 for n in names for a in accept[n] if a in first),
                     default=None)
    rank_entry = rows[best_name][best - 1] if best else None
    after = rank_entry["error_after"] if rank_entry else None
    applied = rank_entry.get("error_after_applied") if best == 1 else None
    # the values fitted: a selected effect's from the selection's joint fit (all chosen
    # effects refitted together, Diagnosis.chosen: what ``apply`` writes), else its own fit
    # in the first ranking
    joint: dict[str, dict[str, Any]] = {}
    if diag.chosen:
        first = diag.chosen["effect"].split("+")[0]
        for key, v in diag.chosen.get("params_applied", diag.chosen["params"]).items():
            name, _, param = key.rpartition(":")
            joint.setdefault(name or first, {})[param] = v
    fitted: dict[str, dict[str, tuple[Any, Any]]] = {}
    for n in names:
        own = next((a for a in accept[n] if a in joint), None)
        if own is not None or ranks[n]:
            if own is not None:
                values = joint[own]
            else:
                entry = rows[n][ranks[n] - 1]
                values = entry.get("params_applied", entry["params"])
            fitted[n] = {p: (drawn[n][p], values[p]) for p in values if p in drawn[n]}
            for p in values:  # an element of a tuple parameter: "stage_areas[2]"
                name, _, index = p.rstrip("]").partition("[")
                if index and isinstance(drawn[n].get(name), tuple | list):
                    fitted[n][p] = (drawn[n][name][int(index)], values[p])
    registered = set(registry.available())
    named_all = bool(names) and all(set(accept[n]) & set(selected) for n in names)
    label = "+".join(names) if names else None
    return Case(label, drawn[names[0]] if len(names) == 1 else drawn, best, diag.verdict,
                ranked[0] if ranked else None, diag.baseline.metrics["error"], after, applied,
                seconds, diag.ranking[:5], truth_name, names, ranks,
                ranked[:3], fitted, dict(diag.noise_floor),
                all(n in registered for n in names), named_all, diag.summary, selected,
                found_as, first_best, form, list(diag.steps), list(diag.rounds),
                list(diag.swaps), made)


def _says_not_in_library(c: Case) -> bool:
    """The diagnosis of a run with an effect the library lacks says so: "not in library",
    or, where it selected only a structural effect the model lacks (``line_friction`` on
    moc data, :attr:`Case.beside`: model form), "partly explained" (that effect explains a
    share, and failure windows of unknown kind remain: something else is missing as well)."""
    if c.verdict == "not in library":
        return True
    return c.verdict == "partly explained" and not c.selected and bool(c.beside)


def summary(cases: list[Case]) -> dict[str, Any]:
    """The identification figures (issue 9, "Done when") over ``cases``."""
    single = [c for c in cases if len(c.hidden_names) == 1 and c.in_library]
    pairs = [c for c in cases if len(c.hidden_names) == 2 and c.in_library]
    none = [c for c in cases if not c.hidden_names]
    outside = [c for c in cases if c.hidden_names and not c.in_library]
    leaders = [c for c in single if c.rank == 1]

    def pct(k: int, n: int) -> float | None:
        return round(100.0 * k / n, 1) if n else None

    return {
        "single": len(single),
        "hidden_first_percent": pct(sum(c.rank == 1 for c in single), len(single)),
        # in the first ranking (each candidate alone against the baseline: on moc data a
        # missing line_friction leads it)
        "hidden_first_in_first_round_percent": pct(
            sum(c.rank_first_round == 1 for c in single), len(single)),
        "top3_percent": pct(sum(c.rank is not None and c.rank <= 3 for c in single),
                            len(single)),
        "explained_of_correct_leaders_percent": pct(
            sum(c.explained for c in leaders), len(leaders)),
        "hidden_selected_percent": pct(sum(c.named_all for c in single), len(single)),
        "selected_only_hidden_percent": pct(
            sum(c.named_all and set(c.selected) <= set(c.hidden_names)
                | {f for f in c.found_as.values() if f} for c in single), len(single)),
        "no_effect_runs": len(none),
        "no_effect_claims": sum(c.claims for c in none),
        # those that name model form (Diagnosis.model_form: a structural effect the model
        # lacks, the MOC's hose friction), which is not a claim
        "no_effect_model_form": sum(bool(c.beside) for c in none),
        "no_effect_error_noise_floors": [round(c.error_before, 1) for c in none],
        "not_in_library_runs": len(outside),
        "not_in_library_said": sum(_says_not_in_library(c) for c in outside),
        "pairs": len(pairs),
        "pairs_named_both_percent": pct(sum(c.named_all for c in pairs), len(pairs)),
        "median_seconds": float(np.median([c.seconds for c in cases])) if cases else None,
        "median_made_seconds": float(np.median([c.made_seconds for c in cases]))
        if cases else None,
    }


def hideable(cfg: RigConfig) -> list[str]:
    """Registered effects that the config does not enable and that have something to act on
    in its rig (what can be hidden: the diagnosis's candidates; not the seed 004 pump's
    effects on a rig with a fixed pump)."""
    return [c.effect for c in candidates(cfg)]
