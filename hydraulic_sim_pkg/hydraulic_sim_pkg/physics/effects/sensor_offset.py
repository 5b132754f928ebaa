"""sensor_offset: a zero error of the transducer, ``y = y + offset``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class OffsetParams(ParamSet):
    offset: float = param(1.0e5, "Pa", "zero offset", lo=-20e5, hi=20e5)


class SensorOffset(Effect):
    name = "sensor_offset"
    target = "sensor"
    explanation = "the transducer's zero has drifted: every reading is off by the same amount"
    signature = "constant pressure offset, also at rest"
    Params = OffsetParams

    def transform(self, samples: np.ndarray, dt: float) -> np.ndarray:
        return samples + self.params.offset


EFFECT = SensorOffset
