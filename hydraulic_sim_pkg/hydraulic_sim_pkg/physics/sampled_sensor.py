"""A sensor read over a field bus: sample-and-hold at a fixed rate, first-order prefilter.

Seed 004: the supply pressure is received over CAN at 100 Hz and pre-filtered at 40 Hz with
a first-order filter. Input ``value`` (any scalar: a pressure [Pa], a flow [m^3/s]) is
sampled every ``1/sample_rate`` s (a whole number of exchange steps), filtered at each
sample by the exact discrete form of ``1/(s/(2 pi f_c) + 1)`` at the sampling interval T:

    y[n] = a y[n-1] + (1 - a) u[n],   a = exp(-2 pi f_c T)

and held between samples (output ``value``). ``prefilter_hz = 0`` passes the samples
through. The signal reaches the sensor one exchange step late, as every scalar signal does.

The equations are :func:`sampled_sensor_step`, compiled, called by :meth:`SampledSensor.step`
and by the in-process compiled loop alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .component import Component
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, nonneg, param, positive


@dataclass(frozen=True)
class SampledSensorParams(ParamSet):
    section = "sampled_sensor"
    sample_rate: float = positive(100.0, "Hz", "bus rate (seed 004: 100 Hz over CAN)")
    prefilter_hz: float = nonneg(40.0, "Hz", "first-order prefilter corner (seed 004: 40 Hz)")
    initial_value: float = param(0.0, "1", "output before the first sample, in the input's "
                                 "unit (SI)")


#: the kernel's rows: parameters (then the sampling interval in exchange steps and the
#: filter's pole ``a``), state, outputs, inputs
SENSOR = param_layout("SampledSensorRow", SampledSensorParams, ("every", "a"))
SENSOR_STATE = layout("SampledSensorState", ("count", "y"))
SENSOR_OUT = layout("SampledSensorOut", ("value",))
SENSOR_IN = layout("SampledSensorIn", ("value",))


def sampled_sensor_step(prm: np.ndarray, st: np.ndarray, out: np.ndarray, u: float) -> None:
    """One exchange step: a sample of ``u`` through the prefilter every ``every`` steps,
    held between (``st`` in ``SENSOR_STATE``, ``out`` gets ``SENSOR_OUT``)."""
    count = int(st[SENSOR_STATE.count])
    if count % int(prm[SENSOR.every]) == 0:
        a = prm[SENSOR.a]
        st[SENSOR_STATE.y] = a * st[SENSOR_STATE.y] + (1.0 - a) * u
    st[SENSOR_STATE.count] = count + 1
    out[SENSOR_OUT.value] = st[SENSOR_STATE.y]


if JIT:
    sampled_sensor_step = kernel(sampled_sensor_step)


class SampledSensor(Component):
    kind = "sampled_sensor"
    Params = SampledSensorParams

    def __init__(self, name: str, params: SampledSensorParams) -> None:
        super().__init__(name)
        self.p = params
        self.inputs["value"] = params.initial_value
        self.state_row = pack(SENSOR_STATE, count=0.0, y=params.initial_value)
        self.param_row = np.empty(0)  # set by prepare(h)
        self._h = 0.0
        self._out = np.zeros(len(SENSOR_OUT))

    def initialize(self, t0: float) -> None:
        self._h = 0.0
        self.state_row[:] = pack(SENSOR_STATE, count=0.0, y=self.p.initial_value)
        self.inputs["value"] = self.p.initial_value
        self.outputs["value"] = self.p.initial_value

    def prepare(self, h: float) -> None:
        """The parameter row for the exchange step ``h`` (a whole number of steps per
        sample, else a :class:`ConfigError`)."""
        if self._h == h:
            return
        n = 1.0 / (self.p.sample_rate * h)
        if abs(n - round(n)) > 1e-6 or round(n) < 1:
            raise ConfigError(f"{self.name}: sample_rate {self.p.sample_rate:g} Hz is not a "
                              f"whole number of exchange steps of {h:g} s",
                              key=f"components.{self.name}.sample_rate")
        fc = self.p.prefilter_hz
        a = math.exp(-2.0 * math.pi * fc / self.p.sample_rate) if fc > 0 else 0.0
        self.param_row = pack(SENSOR, self.p, every=round(n), a=a)
        self._h = h

    def step(self, t: float, h: float) -> None:
        self.prepare(h)
        sampled_sensor_step(self.param_row, self.state_row, self._out, self.inputs["value"])
        self.outputs["value"] = float(self._out[SENSOR_OUT.value])
