"""sensor_lag: extra first-order lag in the measuring chain (long sensor line, damping
screw, logger filter): ``y[n] = a y[n-1] + (1 - a) x[n]``, ``a = exp(-dt/tau)``
(``physics.filters.first_order_lag``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..filters import first_order_lag
from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class LagParams(ParamSet):
    time_constant: float = param(0.02, "s", "lag time constant", lo=1e-4, hi=2.0)


class SensorLag(Effect):
    name = "sensor_lag"
    target = "sensor"
    explanation = "a damped sensor line or filter: the reading trails fast pressure changes"
    signature = "error proportional to the rate of pressure change; peaks rounded and late"
    Params = LagParams

    def __init__(self, params: LagParams, **kw) -> None:
        super().__init__(params, **kw)
        self._zi: np.ndarray | None = None

    def transform(self, samples: np.ndarray, dt: float) -> np.ndarray:
        if samples.size == 0:
            return samples
        a = math.exp(-dt / self.params.time_constant)
        if self._zi is None:
            self._zi = np.array([samples[0] * a])
        return first_order_lag(samples, a, self._zi)


EFFECT = SensorLag
