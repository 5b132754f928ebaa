"""valve_overlap: spool overlap (positive lap): no opening until the spool has moved past it.

    U_eff = sign(U) * max(|U| - U_ov, 0)      so  Q = Cv * U_eff * sign(dp) sqrt(|dp|)
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class OverlapParams(ParamSet):
    overlap: float = param(1.0, "V", "overlap in command units", lo=0.0, hi=9.0)


class ValveOverlap(Effect):
    name = "valve_overlap"
    target = "valve"
    explanation = "overlapped spool lands: part of the command opens nothing (dead band)"
    signature = "smaller opening for small commands; higher valve pressure drop"
    Params = OverlapParams

    def configure_valve(self, valve) -> None:
        valve.overlap = self.params.overlap


EFFECT = ValveOverlap
