"""Pressure transducer and its data acquisition (seed 000: 0-600 bar, sampled at 10 kHz).

Signal chain, per 10 kHz sample ``n`` (dt = 1e-4 s), input ``p`` absolute [Pa]:

    g[n] = p[n] - p_ref                                  gauge (HSI sensors read relative)
    y[n] = a*y[n-1] + (1-a)*g[n],  a = exp(-dt/tau)      first-order response (exact ZOH)
    y    = effects(y)                                    sensor_lag, sensor_gain, sensor_offset
    y    = (1 + gain_error)*y + offset_error + noise     datasheet errors, white noise (seeded)
    y    = clip(y, range_min, range_max)                 saturation
    y    = range_min + LSB*round((y - range_min)/LSB)    quantisation, LSB = full scale / 2^bits
                                                         (clipped again to the range)
    out  = clip(FIR(y)[::M], range_min, range_max)       anti-alias filter, decimation M = fs/fo

The FIR is a Hamming-windowed low-pass (``physics.filters``: ``scipy.signal.firwin``'s
design, computed with numpy) with cut-off 0.8 * fo/2 and 4M+1 taps, so its group delay is
2M samples (2 ms at 10 kHz -> 1 kHz); ``group_delay`` says so. Every stage keeps its state
across calls, so feeding the samples in chunks (one exchange step at a time, as the ROS node
does) gives the same numbers, to the bit, as one call with the whole signal.

Outputs (``samples``): ``raw`` at the sampling rate (what a 10 kHz logger records) and ``out``
at the output rate, both as *absolute* pressure (``reading + p_ref``), the quantity
``sensor_msgs/FluidPressure`` carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import buffers
from ..errors import ConfigError
from ..units import P_ATM
from .component import Component
from .filters import (
    fir_decimated,
    fir_decimated_into,
    fir_outputs,
    first_order_lag,
    hamming_lowpass,
    lag_sample,
)
from .jit import JIT, kernel
from .params import ParamSet, nonneg, param, positive


def acquire_sample(v: float, gain: float, offset: float, noise: float, lo: float, hi: float,
                   lsb: float) -> float:
    """One sample of the datasheet errors, the noise, the saturation and the quantisation of
    the module docstring (the numbers of the numpy expressions ``clip(gain * y + offset +
    noise, lo, hi)``, then ``clip(lo + lsb * round((y - lo) / lsb), lo, hi)``)."""
    v = gain * v + offset + noise
    v = min(max(v, lo), hi)
    v = lo + lsb * np.rint((v - lo) / lsb)
    return min(max(v, lo), hi)


def acquire(y: np.ndarray, gain: float, offset: float, noise: np.ndarray, lo: float,
            hi: float, lsb: float) -> np.ndarray:
    """:func:`acquire_sample` over ``y``, with the noise ``noise[n]`` (none when empty)."""
    out = np.empty(y.size)
    noisy = noise.size > 0
    for n in range(y.size):
        out[n] = acquire_sample(y[n], gain, offset, noise[n] if noisy else 0.0, lo, hi, lsb)
    return out


if JIT:
    acquire_sample = kernel(acquire_sample)
    acquire = kernel(acquire)


def transducer_chunk(p: np.ndarray, ref: float, a: float, lag: np.ndarray, gain: float,
                     offset: float, noise_std: float, z: np.ndarray, lo: float, hi: float,
                     lsb: float, taps: np.ndarray, hist: np.ndarray, fresh: bool, phase: int,
                     m: int, raw: np.ndarray, buf: np.ndarray, out: np.ndarray) -> None:
    """:meth:`PressureTransducer.process` without effects in one compiled pass over the
    samples, the same sample kernels in the same order (the same numbers, to the bit): gauge,
    ``filters.lag_sample`` (state ``lag``), :func:`acquire_sample` with the noise
    ``noise_std * z[n]`` (none when ``z`` is empty), then with ``m > 1`` the FIR over ``hist``
    (the last ``len(taps) - 1`` inputs, updated in place; filled with the first sample when
    ``fresh``) at the output phase ``phase``, clipped. ``buf`` (``hist.size + p.size``) is
    the FIR's input, written here; ``raw`` (``p.size``, may be ``z`` itself: each noise
    draw is read before its slot is written) gets the raw samples, ``out`` the output
    samples (``p.size``, or ``filters.fir_outputs`` of them with ``m > 1``); both absolute
    [Pa]. Nothing is allocated (it runs without numba's runtime, and as a native library:
    ``physics.jit.kernel(network=True, native=True)``); each temporary the size of the
    input was a fresh mapping whose page faults cost more than the pass itself."""
    nh = hist.size if m > 1 else 0
    b0 = 1.0 - a
    state = lag[0]
    noisy = z.size > 0
    for n in range(p.size):
        y, state = lag_sample(state, p[n] - ref, a, b0)
        buf[nh + n] = acquire_sample(y, gain, offset, noise_std * z[n] if noisy else 0.0, lo,
                                     hi, lsb)
    lag[0] = state
    if m <= 1:
        for n in range(p.size):
            out[n] = buf[n] + ref
    else:
        if fresh:
            for i in range(nh):
                hist[i] = buf[nh]
        for i in range(nh):
            buf[i] = hist[i]
        fir_decimated_into(buf, taps, (m - 1 - phase) % m, m, out)
        for i in range(nh):
            hist[i] = buf[buf.size - nh + i]
        for j in range(out.size):
            v = out[j]
            if v < lo:
                v = lo
            elif v > hi:
                v = hi
            out[j] = v + ref
    for n in range(p.size):
        raw[n] = buf[nh + n] + ref


if JIT:
    transducer_chunk = kernel(transducer_chunk, network=True, native=True)


@dataclass(frozen=True)
class TransducerParams(ParamSet):
    section = "transducer"
    sample_rate: float = positive(1.0e4, "Hz", "sampling rate of the acquisition (seed 000)")
    output_rate: float = positive(1.0e3, "Hz", "decimated output rate")
    time_constant: float = positive(5.0e-4, "s", "first-order response time constant")
    range_min: float = param(-1.0e5, "Pa", "lowest reading (gauge); vacuum")
    range_max: float = positive(600.0e5, "Pa", "full scale (gauge), seed 000: 600 bar")
    bits: float = param(12, "1", "ADC resolution over 0..full scale", lo=4, hi=24)
    noise_std: float = nonneg(0.05e5, "Pa", "white noise, standard deviation")
    offset_error: float = param(0.0, "Pa", "zero offset error", lo=-10e5, hi=10e5)
    gain_error: float = param(0.0, "1", "relative gain error", lo=-0.1, hi=0.1)
    reference_pressure: float = positive(P_ATM, "Pa", "reference of the gauge reading")
    seed: float = param(0, "1", "noise generator seed", lo=0, hi=2**32 - 1)


class PressureTransducer(Component):
    kind = "sensor"
    deferrable = True
    Params = TransducerParams

    def __init__(self, name: str, params: TransducerParams) -> None:
        super().__init__(name)
        ratio = params.sample_rate / params.output_rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(f"sample_rate {params.sample_rate} Hz must be an integer "
                              f"multiple of output_rate {params.output_rate} Hz",
                              key=f"{name}.output_rate")
        self.p = params
        self.decimation = round(ratio)
        self.dt = 1.0 / params.sample_rate
        self.input_samples["pressure"] = np.empty(0)
        self.sample_rate["raw"] = params.sample_rate
        self.sample_rate["out"] = params.output_rate
        m = self.decimation
        self.taps = (hamming_lowpass(4 * m + 1, 0.8 * params.output_rate / 2.0,
                                     params.sample_rate) if m > 1 else np.ones(1))
        self.group_delay = (len(self.taps) - 1) / 2.0 / params.sample_rate
        self.lsb = params.range_max / 2 ** int(params.bits)
        self.reset()

    def reset(self) -> None:
        prm = self.p
        self._a = math.exp(-self.dt / prm.time_constant)
        self._lag_state: np.ndarray | None = None
        self._fir_history: np.ndarray | None = None  # the FIR's last len(taps)-1 inputs
        self._phase = 0  # samples since the last output sample
        self._rng = np.random.default_rng(int(prm.seed))

    def initialize(self, t0: float) -> None:
        self.reset()
        self.samples["raw"] = np.empty(0)
        self.samples["out"] = np.empty(0)
        self.outputs["p"] = self.p.reference_pressure

    def process(self, pressure: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Absolute pressures at the sampling rate -> (raw, decimated), absolute [Pa]."""
        prm = self.p
        pressure = np.asarray(pressure, dtype=float)
        if pressure.size == 0:
            return np.empty(0), np.empty(0)
        if self._lag_state is None:  # start settled at the first value
            self._lag_state = np.array([(float(pressure[0]) - prm.reference_pressure)
                                        * self._a])
        if JIT and not self.effects:  # one compiled call (the same numbers)
            p = np.ascontiguousarray(pressure)
            # one compiled signature: a read-only view (a message's buffer) would be another,
            # compiled at its first call, mid-run
            return self._process_compiled(p if p.flags.writeable else p.copy())
        x = pressure - prm.reference_pressure
        y = first_order_lag(x, self._a, self._lag_state)
        for eff in self.effects:
            y = eff.transform(y, self.dt)
        noise = (prm.noise_std * self._rng.standard_normal(y.size) if prm.noise_std > 0.0
                 else np.empty(0))  # the draws of rng.normal(0, noise_std), to the bit
        y = acquire(y, 1.0 + prm.gain_error, prm.offset_error, noise, prm.range_min,
                    prm.range_max, self.lsb)
        m = self.decimation
        if m > 1:
            if self._fir_history is None:  # start settled at the first value
                self._fir_history = np.full(self.taps.size - 1, y[0])
            buf = np.concatenate((self._fir_history, y))
            start = (m - 1 - self._phase) % m
            out = fir_decimated(buf, self.taps, start, m)
            self._fir_history = buf[buf.size - (self.taps.size - 1):]
            self._phase = (self._phase + y.size) % m
            out = np.clip(out, prm.range_min, prm.range_max)  # the FIR rings at clipped edges
        else:
            out = y
        ref = prm.reference_pressure
        return y + ref, out + ref

    def _process_compiled(self, pressure: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        prm = self.p
        n = pressure.size
        m = self.decimation
        fresh = m > 1 and self._fir_history is None
        if fresh:
            self._fir_history = np.empty(self.taps.size - 1)
        hist = self._fir_history if m > 1 else np.empty(0)
        # the draws of rng.normal(0, noise_std), to the bit (scaled in the kernel), into the
        # array that then carries the raw samples; fresh arrays on huge pages (``buffers``)
        if prm.noise_std > 0.0:
            z = buffers.zeros(n)
            self._rng.standard_normal(out=z)
            raw = z
        else:
            z, raw = np.empty(0), buffers.zeros(n)
        buf = buffers.zeros(hist.size + n)
        out = np.empty(fir_outputs(n, (m - 1 - self._phase) % m, m) if m > 1 else n)
        transducer_chunk(pressure, prm.reference_pressure, self._a, self._lag_state,
                         1.0 + prm.gain_error, prm.offset_error, prm.noise_std, z,
                         prm.range_min, prm.range_max, self.lsb, self.taps, hist, fresh,
                         self._phase, m, raw, buf, out)
        if m > 1:
            self._phase = (self._phase + n) % m
        return raw, out

    def step(self, t: float, h: float) -> None:
        raw, out = self.process(self.input_samples["pressure"])
        self.samples["raw"] = raw
        self.samples["out"] = out
        if out.size:
            self.outputs["p"] = float(out[-1])
