"""sensor_gain: a span error of the transducer, ``y = (1 + k) * y``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class GainParams(ParamSet):
    gain_error: float = param(0.05, "1", "relative span error k", lo=-0.5, hi=0.5)


class SensorGain(Effect):
    name = "sensor_gain"
    target = "sensor"
    explanation = "the transducer's span is off: readings wrong in proportion to the pressure"
    signature = "error proportional to the pressure, zero at zero gauge"
    Params = GainParams

    def transform(self, samples: np.ndarray, dt: float) -> np.ndarray:
        return samples * (1.0 + self.params.gain_error)


EFFECT = SensorGain
