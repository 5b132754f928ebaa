"""Identification matrix: hide each registered effect in turn, diagnose, record its rank.

Each case: random plausible parameters for the hidden effect (``PLAUSIBLE``; a user effect
without an entry draws within a factor of two of its defaults), transducer noise and 12-bit
quantisation, a random logger start offset, a fresh noise seed. The diagnosis must rank the
hidden effect first (and bring the error to within ``explained`` noise floors once applied).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..physics.effects import registry
from ..sim.config import RigConfig
from .diagnose import DiagnoseOptions, diagnose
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


@dataclass
class Case:
    hidden: str | None
    params: dict[str, float]
    rank: int | None  # 1-based rank of the hidden effect (None: not ranked / none hidden)
    verdict: str
    leader: str | None
    error_before: float
    error_after: float | None  # held-out error of the hidden effect, fitted
    error_applied: float | None  # whole-run error once applied (when it leads)
    seconds: float
    ranking: list[dict[str, Any]]


def run_case(cfg: RigConfig, hidden: str | None, seed: int,
             options: DiagnoseOptions | None = None, truth: RigConfig | None = None) -> Case:
    """Hide ``hidden`` in ``truth`` (default: ``cfg`` itself), measure, diagnose with ``cfg``.

    A ``truth`` with a finer exchange step than ``cfg`` makes data the model's own
    discretisation does not reproduce, as a real rig's would not (the logger's start is then
    on the truth's grid, off the model's)."""
    rng = np.random.default_rng(seed)
    params = draw(hidden, rng) if hidden else {}
    offset = float(rng.uniform(0.05, 0.25))
    t0 = time.perf_counter()
    syn = measure(truth or cfg, {hidden: params} if hidden else {}, offset=offset, seed=seed,
                  channels=CHANNELS)
    diag = diagnose(syn.measured, cfg, options or DiagnoseOptions())
    names = [r["effect"] for r in diag.ranking]
    rank = names.index(hidden) + 1 if hidden in names else None
    after = diag.ranking[rank - 1]["error_after"] if rank else None
    applied = diag.ranking[0].get("error_after_applied") if rank == 1 else None
    return Case(hidden, params, rank, diag.verdict, names[0] if names else None,
                diag.baseline.metrics["error"], after, applied, time.perf_counter() - t0,
                diag.ranking[:5])


def hideable(cfg: RigConfig) -> list[str]:
    """Registered effects that the config does not enable (what can be hidden)."""
    enabled = set(cfg.enabled_effects())
    return [n for n in sorted(registry.available()) if n not in enabled]
