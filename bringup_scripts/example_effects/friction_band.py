"""The README's plug-in example: a friction band over part of the stroke, as compiled laws
(``bench_diagnose.py --plugin`` registers it as an entry point would)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hydraulic_sim_pkg.physics.effects.base import Effect
from hydraulic_sim_pkg.physics.layout import param_layout
from hydraulic_sim_pkg.physics.params import ParamSet, nonneg, positive


@dataclass(frozen=True)
class FrictionBandParams(ParamSet):
    force: float = positive(1500.0, "N", "extra friction inside the band")
    start: float = nonneg(0.15, "m", "where the band begins (piston position)")
    end: float = positive(0.22, "m", "where it ends")
    edge: float = positive(2e-3, "m", "width of the band's smoothed edges")
    slip_velocity: float = positive(1e-3, "m/s", "tanh regularisation of the sign")

BAND = param_layout("BandRow", FrictionBandParams)  # p[BAND.force], p[BAND.start], ...

def band_force(p, s, x, v, pa, pb):                  # N, +x = extending
    """F = -F_b box(x) tanh(v / v_s), box = (tanh((x - x0)/w) - tanh((x - x1)/w)) / 2"""
    box = 0.5 * (math.tanh((x - p[BAND.start]) / p[BAND.edge])
                 - math.tanh((x - p[BAND.end]) / p[BAND.edge]))
    return -p[BAND.force] * box * math.tanh(v / p[BAND.slip_velocity])

class FrictionBand(Effect):
    name = "friction_band"
    target = "cylinder"
    explanation = "extra friction over part of the stroke (a scored tube, a tight seal)"
    signature = "pressure raised in a position window while moving"
    Params = FrictionBandParams
    force_law = band_force
