"""end_cushion: the cushioning spear at each end of stroke throttles the outlet oil.

Within ``length`` of an end and moving towards it, a damping force grows linearly with the
depth into the cushion (a tapered spear closing the outlet):

    F = -b_max * (depth / length) * v
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import kernels as K
from ..params import ParamSet, nonneg, positive
from .base import Effect


@dataclass(frozen=True)
class CushionParams(ParamSet):
    length: float = positive(0.02, "m", "cushion length at each end")
    damping: float = nonneg(2.0e5, "N s/m", "damping at the end of the cushion b_max")


class EndCushion(Effect):
    name = "end_cushion"
    target = "cylinder"
    explanation = "end-of-stroke cushions brake the piston in the last centimetres"
    signature = "slow-down and pressure rise just before each end of stroke"
    Params = CushionParams
    fit_params = ("damping",)

    def kernel_terms(self, t, component) -> bool:
        t[K.T_CUSH_L] = self.params.length
        t[K.T_CUSH_B] = self.params.damping
        return True


EFFECT = EndCushion
