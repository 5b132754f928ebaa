"""A sensor read over a field bus: sample-and-hold at a fixed rate, first-order prefilter.

Seed 004: the supply pressure is received over CAN at 100 Hz and pre-filtered at 40 Hz with
a first-order filter. Input ``value`` (any scalar: a pressure [Pa], a flow [m^3/s]) is
sampled every ``1/sample_rate`` s (a whole number of exchange steps), filtered at each
sample by the exact discrete form of ``1/(s/(2 pi f_c) + 1)`` at the sampling interval T:

    y[n] = a y[n-1] + (1 - a) u[n],   a = exp(-2 pi f_c T)

and held between samples (output ``value``). ``prefilter_hz = 0`` passes the samples
through. The signal reaches the sensor one exchange step late, as every scalar signal does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError
from .component import Component
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class SampledSensorParams(ParamSet):
    section = "sampled_sensor"
    sample_rate: float = positive(100.0, "Hz", "bus rate (seed 004: 100 Hz over CAN)")
    prefilter_hz: float = nonneg(40.0, "Hz", "first-order prefilter corner (seed 004: 40 Hz)")
    initial_value: float = param(0.0, "1", "output before the first sample, in the input's "
                                 "unit (SI)")


class SampledSensor(Component):
    kind = "sampled_sensor"
    Params = SampledSensorParams

    def __init__(self, name: str, params: SampledSensorParams) -> None:
        super().__init__(name)
        self.p = params
        self.inputs["value"] = params.initial_value
        self._every = 0
        self._count = 0
        self._y = params.initial_value
        self._a = 0.0

    def initialize(self, t0: float) -> None:
        self._count = 0
        self._every = 0
        self._y = self.p.initial_value
        self.inputs["value"] = self.p.initial_value
        self.outputs["value"] = self._y

    def step(self, t: float, h: float) -> None:
        if not self._every:
            n = 1.0 / (self.p.sample_rate * h)
            if abs(n - round(n)) > 1e-6 or round(n) < 1:
                raise ConfigError(f"{self.name}: sample_rate {self.p.sample_rate:g} Hz is not a "
                                  f"whole number of exchange steps of {h:g} s",
                                  key=f"components.{self.name}.sample_rate")
            self._every = round(n)
            fc = self.p.prefilter_hz
            self._a = math.exp(-2.0 * math.pi * fc / self.p.sample_rate) if fc > 0 else 0.0
        if self._count % self._every == 0:
            self._y = self._a * self._y + (1.0 - self._a) * self.inputs["value"]
        self._count += 1
        self.outputs["value"] = self._y
