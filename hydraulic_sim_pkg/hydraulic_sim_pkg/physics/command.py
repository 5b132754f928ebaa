"""Valve command profiles: step, ramp, sine (seed 001) and PWM (seed 000).

``u(t)`` in volts. At the end of each exchange step the source writes to output ``u`` the
command for the valve's next interval ``[t_k, t_k + h]``: for the piecewise-constant profiles
(step, sequence, PWM) its *mean over that interval* (so a switch between two exchange instants,
as a replayed logger channel has, keeps its timing to first order), for ramp and sine its value
at ``t_k``:

- ``step``:  u = offset + amplitude            for t >= start (and t < stop)
- ``ramp``:  u = offset + amplitude * min((t - start) / ramp_time, 1)
- ``sine``:  u = offset + amplitude * sin(2 pi f (t - start))
- ``pwm``:   u = offset + amplitude * [((t - start) f mod 1) < duty]
- ``sequence``: piecewise constant, ``times`` [s] and ``values`` [V] (extend then retract ...)

Before ``start`` and after ``stop`` u = offset (0 V = centre, all ports closed).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .component import Component
from .params import ParamSet, nonneg, param, positive

PROFILES = ("step", "ramp", "sine", "pwm", "sequence")


@dataclass(frozen=True)
class CommandParams(ParamSet):
    section = "command"
    profile: str = param("step", "-", "one of step, ramp, sine, pwm, sequence")
    amplitude: float = param(10.0, "V", "amplitude", lo=-10.0, hi=10.0)
    offset: float = param(0.0, "V", "offset", lo=-10.0, hi=10.0)
    start: float = nonneg(0.5, "s", "start time")
    stop: float = positive(1.0e9, "s", "end time (back to the offset)")
    ramp_time: float = positive(1.0, "s", "ramp duration")
    frequency: float = positive(1.0, "Hz", "sine or PWM frequency")
    duty: float = param(0.5, "1", "PWM duty cycle", lo=0.0, hi=1.0)
    times: tuple = param((), "s", "sequence: switching times")
    values: tuple = param((), "V", "sequence: value from each switching time on",
                          lo=-10.0, hi=10.0)


def _edges(p: CommandParams) -> list[tuple[float, float]]:
    """(time, value from then on) of a piecewise-constant profile, from t = -inf."""
    if p.profile == "sequence":
        return [(-math.inf, p.offset), *zip(p.times, p.values, strict=True)]
    return [(-math.inf, p.offset), (p.start, p.offset + p.amplitude), (p.stop, p.offset)]


def interval_mean(p: CommandParams, t0: float, t1: float) -> float:
    """Mean of u over ``[t0, t1]`` (exact for step and sequence; PWM sampled finely)."""
    if p.profile == "pwm":
        n = 16
        return sum(command_value(p, t0 + (i + 0.5) * (t1 - t0) / n) for i in range(n)) / n
    edges = _edges(p)
    total = 0.0
    for i, (ts, value) in enumerate(edges):
        te = edges[i + 1][0] if i + 1 < len(edges) else math.inf
        lo, hi = max(ts, t0), min(te, t1)
        if hi > lo:
            total += value * (hi - lo)
    return total / (t1 - t0)


def command_value(p: CommandParams, t: float) -> float:
    """u(t) [V] for the profile in ``p``."""
    if p.profile == "sequence":
        i = bisect.bisect_right(p.times, t) - 1
        return p.offset if i < 0 else p.values[i]
    if t < p.start or t >= p.stop:
        return p.offset
    tau = t - p.start
    if p.profile == "step":
        return p.offset + p.amplitude
    if p.profile == "ramp":
        return p.offset + p.amplitude * min(tau / p.ramp_time, 1.0)
    if p.profile == "sine":
        return p.offset + p.amplitude * math.sin(2.0 * math.pi * p.frequency * tau)
    if p.profile == "pwm":
        return p.offset + (p.amplitude if (tau * p.frequency) % 1.0 < p.duty else 0.0)
    raise ConfigError(f"unknown profile {p.profile!r}; one of {', '.join(PROFILES)}",
                      key="command.profile")


class CommandSource(Component):
    kind = "command"
    Params = CommandParams

    def __init__(self, name: str, params: CommandParams) -> None:
        super().__init__(name)
        if params.profile not in PROFILES:
            raise ConfigError(f"unknown profile {params.profile!r}; one of "
                              f"{', '.join(PROFILES)}", key=f"{name}.profile")
        if params.profile == "sequence" and (
            len(params.times) != len(params.values) or list(params.times) != sorted(params.times)
        ):
            raise ConfigError("sequence needs as many values as times, times increasing",
                              key=f"{name}.times")
        self.p = params
        self._edges = _edges(params) if params.profile in ("step", "sequence") else []
        self._seg = 0  # index of the edge segment the last interval lay in

    def initialize(self, t0: float) -> None:
        self._seg = 0
        self.outputs["u"] = command_value(self.p, t0)

    def step(self, t: float, h: float) -> None:
        t0, t1 = t + h, t + 2.0 * h
        edges = self._edges
        if edges:  # step, sequence: inside one constant segment, the mean is its value
            i = self._seg
            while i + 1 < len(edges) and edges[i + 1][0] <= t0:
                i += 1
            self._seg = i
            if edges[i][0] <= t0 and (i + 1 == len(edges) or t1 <= edges[i + 1][0]):
                self.outputs["u"] = float(edges[i][1])
                return
        if self.p.profile in ("step", "sequence", "pwm"):
            self.outputs["u"] = interval_mean(self.p, t0, t1)
        else:
            self.outputs["u"] = command_value(self.p, t0)

    def steps(self, n: int, h: float) -> np.ndarray:
        """``u`` after each of the first ``n`` steps, as :meth:`step` gives it (the same
        numbers), vectorised for step and sequence profiles; leaves the source stepped."""
        out = np.empty(n)
        edges = self._edges
        if edges and n:
            t = np.arange(n) * h
            t0, t1 = t + h, t + 2.0 * h
            starts = np.array([e[0] for e in edges])
            i = np.searchsorted(starts, t0, side="right") - 1
            nxt = np.append(starts[1:], np.inf)[i]
            inside = t1 <= nxt
            out[:] = np.array([float(e[1]) for e in edges])[i]
            for k in np.flatnonzero(~inside):  # an edge inside the interval: its mean
                out[k] = interval_mean(self.p, float(t0[k]), float(t1[k]))
            self._seg = int(i[-1])
            self.outputs["u"] = float(out[-1])
            return out
        for k in range(n):
            self.step(k * h, h)
            out[k] = self.outputs["u"]
        return out

