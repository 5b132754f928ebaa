"""Compare the model with a measured run: replay, align, resample, metrics, failure windows.

The steps (DESIGN.md, "the main job"):

1. **Replay.** The measured valve command (``valve/command``) becomes the model's command as a
   piecewise-constant sequence (and the config's other event times, such as the motor's
   ``start_time``, move with the command's start); without one, the config's profile is
   used and the time axes are aligned by cross-correlating the pressure gradients (an
   offset found that way also absorbs any pure delay in the rig, such as a valve dead
   time; it is reported).
2. **Model the measurement.** The model's transducer is run noise-free and unquantised (the
   expected reading); a measured signal at the sampling rate is compared with the model's
   raw transducer samples, a decimated one with its decimated output (same filter).
3. **Common grid.** Both sides are low-pass filtered (moving mean over one grid interval) and
   interpolated onto ``rate`` Hz.
4. **Metrics** per signal: RMSE, NRMSE (by the measured range), fit % (``100 (1 - |r|/|y -
   mean y|)``), R^2, maximum error; the *normalised error* ``RMSE / noise floor`` per signal
   and combined (RMS over signals) is what the diagnosis minimises.
5. **Noise floor** from the quiet phase before the command (standard deviation after removing
   a linear trend), on the same grid.
6. **Phases** from the model's own events: rest, build-up, motion, end of stroke, hold,
   impact; errors are also given per phase.
7. **Failure windows**: where the residual smoothed over ``smooth`` seconds exceeds
   ``threshold`` noise floors, with time range, phase, size and the residual's *signature*
   (offset; proportional to velocity, to pressure, to the rate of pressure change (a lag);
   a step at a stroke position; an oscillation faster or slower than the model's).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..sim.config import RigConfig
from ..sim.runner import Result, run
from ..units import P_ATM
from .measurement import DEFAULT_MODEL_SIGNALS, MeasuredRun, Series


@dataclass
class CompareOptions:
    rate: float = 1000.0  # Hz, the comparison grid
    threshold: float = 4.0  # noise floors, for failure windows
    smooth: float = 0.02  # s, residual smoothing for the windows
    min_window: float = 0.02  # s
    skip_start: float = 0.05  # s left out at the start (initial transients)
    signals: tuple[str, ...] | None = None  # measured signals to compare (default: all)
    model_signals: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_MODEL_SIGNALS))
    command_shift: float = 0.0  # s, the replayed command's sub-sample timing (diagnose fits it)
    check_step: bool = True  # estimate the model's numerical error (one run at half the step)


@functools.lru_cache(maxsize=16)
def _smooth_counts(size: int, n: int) -> np.ndarray:
    """How many samples :func:`smooth`'s window holds at each point (read-only; the
    diagnosis resamples thousands of model runs of one length)."""
    den = np.convolve(np.ones(size), np.ones(n), mode="same")
    den.flags.writeable = False
    return den


def smooth(y: np.ndarray, n: int) -> np.ndarray:
    """Centred moving mean over ``n`` samples (edges use what is there)."""
    if n <= 1:
        return y
    num = np.convolve(y, np.ones(n), mode="same")
    return num / _smooth_counts(y.size, n)


def resample(t: np.ndarray, y: np.ndarray, grid: np.ndarray, rate: float,
             rate_in: float | None = None) -> np.ndarray:
    """Anti-alias (moving mean over one grid interval) and interpolate onto ``grid``.
    ``rate_in``: the samples' rate when it is known (a model run's; default: the median of
    ``t``'s spacing)."""
    if t.size < 2:
        return np.full(grid.shape, np.nan)
    if rate_in is None:
        rate_in = 1.0 / float(np.median(np.diff(t)))
    n = round(rate_in / rate)
    ys = smooth(y, n) if n > 1 else y
    return np.interp(grid, t, ys, left=np.nan, right=np.nan)


def robust_sigma(y: np.ndarray) -> float:
    """Standard deviation of the white noise on ``y``, from its second differences
    (``var(y[i+1] - 2 y[i] + y[i-1]) = 6 sigma^2`` for white noise; a linear trend cancels)
    through their median absolute deviation (``1.4826 MAD`` estimates a Gaussian's sigma):
    steps and transients, a small part of the samples, do not move it. Needs no quiet phase."""
    y = y[np.isfinite(y)]
    if y.size < 8:
        return float("nan")
    d2 = y[2:] - 2.0 * y[1:-1] + y[:-2]
    mad = float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))
    if mad > 0.0:
        return mad
    # quantised to coarser steps than the noise (most differences are exactly 0): the RMS of
    # the differences without their largest 2 % (the switchings), corrected for the trim
    a = np.sort(np.abs(d2))[: max(1, int(0.98 * d2.size))]
    return float(np.sqrt(np.mean(a * a) / 6.0) / np.sqrt(0.873))


def input_range(cfg: Any, name: str, unit: str, model_signals: dict[str, str]
                ) -> tuple[float, float, float] | None:
    """``(lowest, highest, resolution)`` [Pa, absolute] that the input of pressure channel
    ``name`` can read: the range of the config's transducer that models it (a model signal
    ``sensor:NAME``), else of the default transducer (``physics.transducer``: -1 to 600 bar
    gauge), the resolution its LSB (full scale / 2^bits). None for other channels: their
    range is not known, so nothing on them is taken as clipped."""
    if unit != "Pa":
        return None
    from ..physics.transducer import TransducerParams

    key = model_signals.get(name, "")
    entry = None
    if key.startswith("sensor:") and isinstance(getattr(cfg, "raw", None), dict):
        entry = (cfg.raw.get("components") or {}).get(key.split(":", 1)[1])
        if not isinstance(entry, dict) or entry.get("type") != "pressure_transducer":
            entry = None
    prm = TransducerParams.from_mapping(
        {k: v for k, v in entry.items() if k != "type"} if isinstance(entry, dict) else None,
        source=getattr(cfg, "source", None))
    return (P_ATM + prm.range_min, P_ATM + prm.range_max, prm.range_max / 2 ** int(prm.bits))


def clipped_spans(y: np.ndarray, limits: tuple[float, float, float],
                  min_run: int = 20) -> list[tuple[int, int, float]]:
    """Runs of samples held at the input's range end: ``(start, stop, value)``.

    An analogue input saturates at its range end (a transducer's offset pushing tank
    pressure below its 0 or -1 bar, an over-pressure spike beyond full scale); the logger
    then writes that one value over and over, without the noise every other sample has.
    ``min_run`` equal samples at the lowest or highest value of the record that lies within
    one resolution step of (or beyond) an end of ``limits`` (:func:`input_range`) are taken
    as clipped. A signal held at a value inside the range (a port exactly at ambient pressure
    before the pump builds up, in a record of the model) is not."""
    y = np.asarray(y, dtype=float)
    fin = np.isfinite(y)
    if y.size < 2 * min_run or not fin.any():
        return []
    lo, hi, res = limits
    out = []
    for value in (float(np.min(y[fin])), float(np.max(y[fin]))):
        if lo + res < value < hi - res:
            continue
        at = np.concatenate(([False], y == value, [False]))
        edges = np.flatnonzero(np.diff(at.astype(np.int8)))
        for a, b in zip(edges[0::2], edges[1::2], strict=True):
            if b - a >= min_run:
                out.append((int(a), int(b), value))
    return out


def sample_gaps(t: np.ndarray, min_gap: float = 0.0, factor: float = 1.5
                ) -> list[tuple[int, float, float]]:
    """Gaps in a record's time stamps: ``(index before, time before, time after)`` [s].

    A logger samples at a fixed period; a step between consecutive samples longer than
    ``factor`` times the median step means samples are missing there (a lost buffer, a
    paused recording, a record put together from pieces). Interpolating across it would
    invent the signal in between, so :func:`prepare` leaves the gap out of the comparison.
    Only steps longer than ``min_gap`` [s] count (:func:`prepare`: two grid intervals, so
    that a single missing sample, or a bag's jittery stamps, is interpolated as before)."""
    t = np.asarray(t, dtype=float)
    if t.size < 3:
        return []
    step = np.diff(t)
    period = float(np.median(step))
    idx = np.flatnonzero(step > max(factor * period, min_gap))
    return [(int(i), float(t[i]), float(t[i + 1])) for i in idx]


@dataclass(frozen=True)
class CommandChanges:
    """A logged command as a piecewise-constant profile (see :func:`command_changes`)."""

    index: np.ndarray  # sample index at which each level is first seen (index[0] = 0)
    values: np.ndarray  # V, the level from there on
    threshold: float  # V, the smallest change taken as a switching
    noise: float  # V, the channel's noise (robust_sigma)
    over_range: tuple[int, float, float] | None  # (samples, worst value, its time) beyond
    # the command's range, clipped to it


#: the valve command's range [V] (the command source's declared bounds)
COMMAND_RANGE = (-10.0, 10.0)


def command_changes(cmd: Series, tol: float = 5e-3) -> CommandChanges:
    """Denoise a logged valve command into its switching points and levels.

    A command written by the rig's controller into the log is exact, but one logged through an
    analogue input carries noise and quantisation (a few mV, 12 bit over +-10 V) and may sit
    slightly beyond the range. The channel's noise ``sigma`` is estimated robustly
    (:func:`robust_sigma`); a switching is a change larger than ``max(tol, 8 sigma)`` that
    *persists* (the next ``m`` samples stay beyond it on the same side, ``m`` = 3, or 8 when
    the channel is noisy); a level is the median of its samples; a level within the threshold
    of 0 V is exactly 0 (closed centre); values beyond the range are clipped to it and
    reported. Cached on the series, since the diagnosis replays the same command thousands
    of times."""
    cached = getattr(cmd, "_changes", None)
    if cached is not None and cached[0] == tol:
        return cached[1]
    v = np.asarray(cmd.values, dtype=float)
    lo, hi = COMMAND_RANGE
    over = np.flatnonzero((v < lo) | (v > hi))
    over_range = None
    if over.size:
        worst = int(over[np.argmax(np.abs(v[over]))])
        over_range = (int(over.size), float(v[worst]), float(cmd.t[worst]))
        v = np.clip(v, lo, hi)
    dv = np.diff(v)
    if np.count_nonzero(dv) <= max(2, v.size // 1000):  # a clean channel: every change
        sigma = 0.0                                       # is a switching
    else:
        sigma = robust_sigma(v)
        sigma = sigma if np.isfinite(sigma) else 0.0
        steps = np.abs(dv[dv != 0.0])
        quantum = float(np.min(steps)) if steps.size else 0.0
        sigma = max(sigma, quantum / np.sqrt(12.0))
    thr = max(tol, 8.0 * sigma)
    if sigma == 0.0:
        keep = np.flatnonzero(np.abs(np.diff(v)) > tol) + 1
        idx = np.concatenate(([0], keep)).astype(int)
        levels = v[idx]
    else:
        m = 8
        idx_list, lvl_list = [0], []
        start, n = 0, v.size
        level = float(np.median(v[: m]))
        i = 1
        while i < n:
            dev = v[i:] - level
            out = np.flatnonzero(np.abs(dev) > thr)
            if not out.size:
                break
            j = i + int(out[0])
            seg = v[j: j + m] - level
            if seg.size == m and (np.all(seg > thr) or np.all(seg < -thr)):
                lvl_list.append(float(np.median(v[start:j])))
                idx_list.append(j)
                start = j
                # the new level from its first samples; refined as its median below
                level = float(np.median(v[j: j + 4 * m]))
                i = j + 1
            else:
                i = j + 1
        lvl_list.append(float(np.median(v[start:])))
        idx = np.array(idx_list, dtype=int)
        levels = np.array(lvl_list)
    levels = np.where(np.abs(levels) < thr, 0.0, levels)
    out = CommandChanges(idx, levels, thr, sigma, over_range)
    object.__setattr__(cmd, "_changes", (tol, out))
    return out


def command_sequence(cmd: Series, tol: float = 5e-3, shift: float = 0.0
                     ) -> tuple[list[float], list[float]]:
    """A measured command as change points (times, values) for the ``sequence`` profile
    (denoised and clipped to its range by :func:`command_changes`).

    A change first seen at sample ``t_i`` happened somewhere in ``(t_i-1, t_i]``; it is
    placed at ``t_i + shift`` (``shift`` in ``[-1 sample, 0]``: the diagnosis refits it with
    each leading candidate, as the one baseline parameter a logger always leaves uncertain).
    """
    ch = command_changes(cmd, tol)
    cached = getattr(cmd, "_in_gaps", None)  # (the record's gaps: once per record)
    if cached is None or cached[0] is not ch:
        cached = (ch, {i: (a + b) / 2 for i, a, b, *_ in changes_in_gaps(cmd, ch)})
        object.__setattr__(cmd, "_in_gaps", cached)
    hidden = cached[1]
    times = [max(0.0, hidden.get(int(i), float(cmd.t[i]) + (shift if i else 0.0)))
             for i in ch.index]
    return times, [float(x) for x in ch.values]


def changes_in_gaps(cmd: Series, ch: CommandChanges | None = None
                    ) -> list[tuple[int, float, float, float, float]]:
    """Command changes that happened in a gap of the record: ``(index first seen, time
    before the gap, time after it, level before, level after)``. Where the logger lost
    samples, a switching's time is known only to lie in the gap: :func:`command_sequence`
    puts it in the gap's middle (at most half the gap off) and :func:`prepare` says so."""
    ch = command_changes(cmd) if ch is None else ch
    t = np.asarray(cmd.t, dtype=float)
    before = {i for i, _, _ in sample_gaps(t)}
    return [(int(i), float(t[i - 1]), float(t[i]), float(ch.values[k - 1]), float(ch.values[k]))
            for k, i in enumerate(ch.index) if k and int(i) - 1 in before]


def _component(cfg: RigConfig, kind: str) -> str | None:
    for name, entry in (cfg.get("components") or {}).items():
        if (entry or {}).get("type") == kind:
            return name
    return None


def model_config(cfg: RigConfig, measured: MeasuredRun, replay: bool = True,
                 shift: float = 0.0) -> RigConfig:
    """The config for simulating ``measured``: replayed command, duration, ideal sensor."""
    new = cfg.copy()
    comps = new.raw["components"]
    cmd = _component(new, "command")
    h = float(new.get("exchange_step", 1e-3))

    def snap(t: float) -> float:  # onto the exchange grid when it is there to round-off
        k = round(t / h)
        return k * h if abs(t - k * h) < 1e-9 else t

    if replay and "valve/command" in measured.signals and cmd is not None:
        times, values = command_sequence(measured.signals["valve/command"], shift=shift)
        times = [snap(t) for t in times]
        # times in the config (the motor's start, a release) follow the command's start
        old = comps[cmd]
        if old.get("profile", "step") == "sequence":
            on = [t for t, v in zip(old.get("times", []), old.get("values", []), strict=False)
                  if abs(float(v)) > 1e-6]
            t_old = float(on[0]) if on else 0.0
        else:
            t_old = float(old.get("start", 0.5))
        active = [t for t, v in zip(times, values, strict=True) if abs(v) > 1e-6]
        moved = (active[0] - t_old) if active else 0.0
        for name, entry in comps.items():
            for key in ("start_time", "release_time"):
                if name != cmd and key in entry:
                    entry[key] = snap(max(0.0, float(entry[key]) + moved))
        comps[cmd] = {"type": "command", "profile": "sequence", "times": times,
                      "values": values}
    sensor = _component(new, "pressure_transducer")
    if sensor is not None:
        comps[sensor] = {**comps[sensor], "noise_std": 0.0, "bits": 24}
    new.raw["duration"] = round(measured.duration / h) * h
    return new


@dataclass
class Target:
    """A measured run prepared for repeated comparison (the diagnosis evaluates many models)."""

    measured: MeasuredRun
    config: RigConfig  # the base config as given
    options: CompareOptions
    grid: np.ndarray
    names: list[str]
    observed: dict[str, np.ndarray]
    noise: dict[str, float]
    replayed: bool
    notes: list[str] = field(default_factory=list)
    command_shift: float = 0.0  # s, fitted sub-sample timing of the replayed command

    def model_config(self, cfg: RigConfig | None = None) -> RigConfig:
        return model_config(cfg or self.config, self.measured, self.replayed,
                            self.command_shift)

    def model_on_grid(self, res: Result, offset: float = 0.0) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for name in self.names:
            key = self.options.model_signals[name]
            if key.startswith("sensor:"):
                comp = res.rig.components[key.split(":", 1)[1]]
                raw = self._rate(name) > 0.5 * comp.p.sample_rate
                k = f"{comp.name}.{'raw' if raw else 'out'}"
                t, y, rate_in = res.sample_time(k), res.samples[k], res.sample_rate[k]
            elif key in res.samples:  # a high-rate stream (the chamber at 10 kHz)
                t, y, rate_in = res.sample_time(key), res.samples[key], res.sample_rate[key]
            else:
                t, y = res.t, res.signals[key]
                rate_in = 1.0 / float(res.info["exchange_step"]) if "exchange_step" in \
                    res.info else None
            out[name] = resample(t + offset if offset else t, y, self.grid, self.options.rate,
                                 rate_in)
        return out

    def _rate(self, name: str) -> float:
        """The measured signal's sample rate (``Series.rate``, a median: once per target)."""
        rates = self.__dict__.setdefault("_rates", {})
        if name not in rates:
            rates[name] = self.measured.signals[name].rate
        return rates[name]

    def align(self, model: dict[str, np.ndarray], res: Result) -> float:
        """Offset [s] to add to model time, by cross-correlating the primary gradients."""
        if self.replayed:
            return 0.0
        name = self.names[0]
        a = np.nan_to_num(np.gradient(self.observed[name]))
        b = np.nan_to_num(np.gradient(model[name]))
        n = a.size
        max_lag = min(n - 1, int(2.0 * self.options.rate))
        corr = np.correlate(a, b, mode="full")[n - 1 - max_lag: n + max_lag]
        lag = int(np.argmax(corr)) - max_lag
        return lag / self.options.rate

    def evaluate(self, cfg: RigConfig | None = None) -> Evaluation:
        """Simulate the model for this measurement and compare."""
        mcfg = self.model_config(cfg)
        res = run(mcfg)
        model = self.model_on_grid(res)
        offset = self.align(model, res)
        if offset:
            model = self.model_on_grid(res, offset)
        resid = {n: self.observed[n] - model[n] for n in self.names}
        return Evaluation(self, mcfg, res, offset, model, resid)


def _noise_floor(t: np.ndarray, y: np.ndarray, quiet: np.ndarray) -> float:
    sel = quiet & np.isfinite(y)
    if sel.sum() < 20:
        return float("nan")
    coef = np.polyfit(t[sel], y[sel], 1)
    return float(np.std(y[sel] - np.polyval(coef, t[sel])))


def _noise_floor_robust(series: Series, rate: float) -> float:
    """The noise floor on the comparison grid without a quiet phase: the raw samples' white
    noise (:func:`robust_sigma`), divided by the square root of the samples that the grid's
    moving mean averages (as :func:`resample` does)."""
    sigma = robust_sigma(np.asarray(series.values, dtype=float))
    n = max(1, round(series.rate / rate)) if np.isfinite(series.rate) else 1
    return sigma / np.sqrt(n)


def prepare(measured: MeasuredRun, cfg: RigConfig, options: CompareOptions | None = None
            ) -> Target:
    """Pick the signals, build the grid, estimate the noise floors."""
    opt = options or CompareOptions()
    if cfg.model != "network":
        raise ConfigError("compare needs a component-network config", source=cfg.source,
                          key="model")
    names = [n for n in (opt.signals or measured.signals) if n != "valve/command"]
    unknown = [n for n in names if n not in opt.model_signals]
    if unknown:
        raise ConfigError(f"no model signal for measured {', '.join(unknown)}; known: "
                          f"{', '.join(opt.model_signals)}", source=measured.source)
    names = [n for n in names if n in measured.signals]
    if not names:
        raise ConfigError(f"nothing to compare: the measurement has {', '.join(measured.signals)}"
                          f"; the model offers {', '.join(opt.model_signals)}",
                          source=measured.source)
    names.sort(key=lambda n: (n != "cylinder/port_a", n))  # the transducer first
    grid = np.arange(0.0, measured.duration, 1.0 / opt.rate)
    observed = {n: resample(measured.signals[n].t, measured.signals[n].values, grid, opt.rate)
                for n in names}
    replayed = "valve/command" in measured.signals
    notes: list[str] = []
    if replayed:
        cmd = measured.signals["valve/command"]
        ch = command_changes(cmd)
        active = ch.index[ch.values != 0.0]
        t_cmd = float(cmd.t[active[0]]) if active.size else float(grid[-1])
        if ch.over_range is not None:
            count, worst, at = ch.over_range
            notes.append(f"{measured.source}, channel valve/command: {count} samples beyond "
                         f"the command range {COMMAND_RANGE[0]:g}..{COMMAND_RANGE[1]:g} V "
                         f"(worst {worst:.4g} V at t = {at:.4f} s), clipped to it")
        for _, a, b, v0, v1 in changes_in_gaps(cmd, ch):
            notes.append(f"{measured.source}, channel valve/command: the command changed from "
                         f"{v0:.4g} to {v1:.4g} V inside a gap of the record (t = {a:.4f} to "
                         f"{b:.4f} s): its time is not known to better than that; the model "
                         f"switches in the gap's middle, {(a + b) / 2:.4f} s, so the residual "
                         f"after it carries up to {(b - a) / 2 * 1e3:.3g} ms of timing error")
        if ch.noise > 0.0:
            notes.append(f"valve/command is noisy ({ch.noise * 1e3:.2g} mV): replayed as "
                         f"{ch.index.size} levels (changes over {ch.threshold * 1e3:.2g} mV "
                         "that persist)")
    else:
        notes.append("no valve command in the measurement: the config's command profile is "
                     "used and the time axes are aligned by cross-correlation")
        t_cmd = None
    if t_cmd is None:  # quiet part: before the primary signal starts to change
        y = observed[names[0]]
        first = np.flatnonzero(np.isfinite(y))
        head = y[first[0]: first[0] + max(10, int(0.1 * opt.rate))] if first.size else y[:1]
        base, spread = float(np.median(head)), float(np.std(head))
        moving = np.flatnonzero(np.isfinite(y) & (np.abs(y - base) > 10 * spread + 1e3))
        t_cmd = float(grid[moving[0]]) if moving.size else float(grid[-1])
    for n in names:  # an input at its range end reads nothing of the rig: left out
        ser = measured.signals[n]
        limits = input_range(cfg, n, ser.unit, opt.model_signals)
        spans = clipped_spans(ser.values, limits) if limits is not None and robust_sigma(
            np.asarray(ser.values, float)) > 0.0 else []
        if not spans:
            continue
        t_ser = np.asarray(ser.t, dtype=float)
        dt = 1.0 / opt.rate
        count = 0
        for a, b, _ in spans:
            t0, t1 = float(t_ser[a]), float(t_ser[b - 1])
            observed[n][(grid >= t0 - dt) & (grid <= t1 + dt)] = np.nan
            count += b - a
        a, b, value = max(spans, key=lambda s_: s_[1] - s_[0])
        end = "lower" if value <= np.nanmin(ser.values) else "upper"
        notes.append(f"{measured.source}, channel {n}: {count} samples in {len(spans)} run(s) "
                     f"held at the input's {end} range end {value:.6g} {ser.unit} (the longest "
                     f"from t = {float(ser.t[a]):.4f} to {float(ser.t[b - 1]):.4f} s): the "
                     "input is clipped at its range end there; those samples are left out "
                     "of the comparison")
    for n in names:  # samples missing: the gap is not interpolated (see sample_gaps)
        gaps = sample_gaps(measured.signals[n].t, 2.0 / opt.rate)
        if not gaps:
            continue
        dt = 1.0 / opt.rate  # (and the grid points whose moving mean reaches across it)
        for _, t0, t1 in gaps:
            observed[n][(grid > t0 - dt) & (grid < t1 + dt)] = np.nan
        ser = measured.signals[n]
        period = float(np.median(np.diff(ser.t)))
        missing = sum(round((t1 - t0) / period) - 1 for _, t0, t1 in gaps)
        _, t0, t1 = max(gaps, key=lambda g: g[2] - g[1])
        notes.append(f"{measured.source}, channel {n}: about {missing} samples missing in "
                     f"{len(gaps)} gap(s) of the time stamps (the longest from t = {t0:.4f} "
                     f"to {t1:.4f} s, sampling period {period:.4g} s): the gaps are left out "
                     "of the comparison, not interpolated")
    finite = np.isfinite(observed[names[0]])
    t_first = float(grid[np.argmax(finite)]) if finite.any() else 0.0
    quiet = (grid > t_first + opt.skip_start) & (grid < t_cmd - 0.02)
    noise = {}
    for n in names:
        sigma = _noise_floor(grid, observed[n], quiet)
        robust = _noise_floor_robust(measured.signals[n], opt.rate)
        if np.isfinite(sigma) and np.isfinite(robust) and 0.0 < sigma < 0.25 * robust:
            notes.append(f"{n}: the quiet phase is flatter ({sigma:.3g}) than the noise of "
                         f"the whole record ({robust:.3g} {measured.signals[n].unit}): held "
                         "or clipped there; the record's noise is used")
            sigma = robust
        if not np.isfinite(sigma) or sigma <= 0.0:
            sigma = robust
            unit = measured.signals[n].unit
            if np.isfinite(sigma) and sigma > 0.0:
                notes.append(f"{n}: no quiet phase before the command; noise floor "
                             f"{sigma:.3g} {unit} from the whole record (robust: MAD of "
                             "second differences)")
            else:
                sigma = 1e3 if unit == "Pa" else 1e-4
                notes.append(f"{n}: no quiet phase and no measurable noise; noise floor "
                             f"assumed {sigma:g} {unit}")
        finite_n = observed[n][np.isfinite(observed[n])]
        span = float(np.ptp(finite_n)) if finite_n.size else 0.0
        finest = span * 2.0 ** -24 / np.sqrt(12.0)  # a 24-bit converter over the record
        if 0.0 < sigma < finest:
            unit = measured.signals[n].unit
            notes.append(f"{n}: noise floor {sigma:.3g} {unit} is below a 24-bit "
                         f"converter's over the record's span (noise-free data, a model's "
                         f"own output?): {finest:.3g} {unit} is used")
            sigma = finest
        noise[n] = sigma
    target = Target(measured, cfg, opt, grid, names, observed, noise, replayed, notes,
                    command_shift=opt.command_shift)
    return target


@dataclass
class Evaluation:
    target: Target
    config: RigConfig
    result: Result
    offset: float
    model: dict[str, np.ndarray]
    residual: dict[str, np.ndarray]

    def mask(self, extra: np.ndarray | None = None) -> np.ndarray:
        g = self.target.grid
        m = g >= self.target.options.skip_start
        for r in self.residual.values():
            m &= np.isfinite(r)
        return m if extra is None else m & extra

    def rmse(self, name: str, sel: np.ndarray | None = None, *,
             mask: np.ndarray | None = None) -> float:
        m = self.mask(sel) if mask is None else mask
        r = self.residual[name][m]
        return float(np.sqrt(np.mean(r * r))) if r.size else float("nan")

    def error(self, sel: np.ndarray | None = None) -> float:
        """Combined normalised error: RMS over signals of RMSE / noise floor."""
        m = self.mask(sel)
        vals = [self.rmse(n, mask=m) / self.target.noise[n] for n in self.target.names]
        return float(np.sqrt(np.mean(np.square(vals))))

    def stacked_residual(self, sel: np.ndarray | None = None) -> np.ndarray:
        """All signals' residuals over noise floor, one vector (for least squares)."""
        m = self.mask(sel)
        return np.concatenate([self.residual[n][m] / self.target.noise[n]
                               for n in self.target.names])


# -- phases -------------------------------------------------------------------------------
PHASES = ("rest", "build-up", "motion", "end of stroke", "hold", "retraction", "impact")


def phases(ev: Evaluation) -> np.ndarray:
    """Phase label of every grid point, from the model's own events (see module doc)."""
    g = ev.target.grid
    res = ev.result
    t = res.t + ev.offset
    labels = np.full(g.shape, "hold", dtype=object)
    u = next((res.signals[k] for k in res.signals if k.endswith(".u")), None)
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if u is None or cyl is None:
        return labels
    ug = np.interp(g, t, u)
    on = np.flatnonzero(np.abs(ug) > 1e-6)
    t_cmd = float(g[on[0]]) if on.size else float(g[-1]) + 1.0
    x = np.interp(g, t, res.signals[f"{cyl}.x"])
    v = np.interp(g, t, res.signals[f"{cyl}.v"])
    stroke = res.rig.components[cyl].p.stroke
    vmax = max(float(np.max(np.abs(v))), 1e-9)
    labels[g < t_cmd] = "rest"
    after = g >= t_cmd
    moving = np.abs(v) > 0.3 * vmax
    first_move = np.flatnonzero(after & moving)
    t_move = float(g[first_move[0]]) if first_move.size else float(g[-1])
    labels[after & (g < t_move)] = "build-up"
    labels[after & (g >= t_move) & (v > 0.3 * vmax)] = "motion"
    labels[after & (g >= t_move) & (v < -0.3 * vmax)] = "retraction"
    at_end = np.flatnonzero(after & (x >= stroke - 1e-3))
    if at_end.size:
        t_end = float(g[at_end[0]])
        labels[(g >= t_end) & (g < t_end + 0.6) & ~moving] = "end of stroke"
    imp = next((n for n, c in res.rig.components.items() if c.kind == "impact"), None)
    if imp is not None:
        f = np.interp(g, t, res.signals[f"{imp}.contact_force"])
        hit = np.flatnonzero(f > 0)
        if hit.size:
            t_hit = float(g[hit[0]])
            labels[(g >= t_hit - 0.02) & (g < t_hit + 0.5)] = "impact"
    return labels


# -- failure windows and signatures -----------------------------------------------------------
def _r2(r: np.ndarray, g: np.ndarray) -> float:
    """R^2 of r against a*g + b."""
    if np.std(g) < 1e-15 or np.std(r) < 1e-15:
        return 0.0
    c = np.corrcoef(r, g)[0, 1]
    return float(c * c)


def _fmt(value: float, unit: str) -> str:
    return f"{value / 1e5:+.3g} bar" if unit == "Pa" else f"{value:+.3g} {unit}"


def signature(ev: Evaluation, name: str, sel: np.ndarray) -> dict[str, Any]:
    """What the residual in ``sel`` looks like, from least-squares fits of simple shapes."""
    g = ev.target.grid[sel]
    r = ev.residual[name][sel]
    res = ev.result
    t = res.t + ev.offset
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    out: dict[str, Any] = {}
    if r.size < 8:
        return {"kind": "spike", "text": "a short spike"}
    mean, spread = float(np.mean(r)), float(np.std(r))
    scores: dict[str, float] = {}
    if abs(mean) > 2.0 * spread:
        scores["offset"] = 0.95
    if cyl is not None:
        v = np.interp(g, t, res.signals[f"{cyl}.v"])
        pa = np.interp(g, t, res.signals[f"{cyl}.p_a"]) - P_ATM
        x = np.interp(g, t, res.signals[f"{cyl}.x"])
        scores["proportional to velocity"] = _r2(r, v)
        scores["proportional to pressure"] = _r2(r, pa)
        scores["lag (proportional to the rate of pressure change)"] = _r2(r, np.gradient(pa))
        # a step: best split into two constant levels
        n = r.size
        cs = np.cumsum(r)
        k = np.arange(1, n)
        left = cs[:-1] / k
        right = (cs[-1] - cs[:-1]) / (n - k)
        gain = k * (n - k) / n * (left - right) ** 2
        j = int(np.argmax(gain))
        sse_step = float(np.sum((r - np.where(np.arange(n) <= j, left[j], right[j])) ** 2))
        sse0 = float(np.sum((r - mean) ** 2)) or 1e-30
        scores["step"] = 1.0 - sse_step / sse0
        out["step_at_s"] = float(g[j])
        out["step_at_position_m"] = float(x[j])
        out["step_size"] = float(right[j] - left[j])
    # oscillation: dominant frequency of the residual against the model's
    if r.size >= 64:
        spec = np.abs(np.fft.rfft(r - mean))
        freqs = np.fft.rfftfreq(r.size, 1.0 / ev.target.options.rate)
        i = int(np.argmax(spec[1:])) + 1
        share = float(spec[i] ** 2 / max(np.sum(spec[1:] ** 2), 1e-30))
        if share > 0.3 and freqs[i] > 2.0:
            mspec = np.abs(np.fft.rfft(ev.model[name][sel] - np.mean(ev.model[name][sel])))
            fm = float(freqs[int(np.argmax(mspec[1:])) + 1])
            scores["oscillation"] = share
            out["frequency_hz"] = float(freqs[i])
            out["model_frequency_hz"] = fm
    unit = ev.target.measured.signals[name].unit
    faster = out.get("frequency_hz", 0.0) > out.get("model_frequency_hz", 0.0)
    kind = max(scores, key=scores.get) if scores else "unclear"
    if scores.get(kind, 0.0) < 0.3:
        kind = "unclear"
    text = {
        "offset": f"a constant offset of {_fmt(mean, unit)}",
        "step": (f"a step of {_fmt(out.get('step_size', 0), unit)} at t = "
                 f"{out.get('step_at_s', 0):.2f} s (stroke position "
                 f"{out.get('step_at_position_m', 0) * 1e3:.0f} mm)"),
        "oscillation": (f"an oscillation at {out.get('frequency_hz', 0):.1f} Hz, "
                        f"{'faster' if faster else 'slower'}"
                        f" than the model's {out.get('model_frequency_hz', 0):.1f} Hz"),
    }.get(kind, kind)
    out.update(kind=kind, text=text, scores={k: round(v, 3) for k, v in scores.items()})
    return out


def _split(r: np.ndarray, i0: int, i1: int, min_len: int, depth: int = 0) -> list[tuple[int, int]]:
    """Split ``[i0, i1)`` at the step that best explains ``r`` there, while it explains most
    of it (more than 85 % of the variance; a ramp, 75 %, stays whole) and both parts stay
    longer than ``min_len``."""
    seg = r[i0:i1]
    n = seg.size
    if depth >= 4 or n < 2 * min_len:
        return [(i0, i1)]
    cs = np.cumsum(seg)
    k = np.arange(1, n)
    left = cs[:-1] / k
    right = (cs[-1] - cs[:-1]) / (n - k)
    gain = k * (n - k) / n * (left - right) ** 2
    gain[: min_len] = 0.0
    gain[n - min_len:] = 0.0
    j = int(np.argmax(gain))
    total = float(np.sum((seg - seg.mean()) ** 2)) or 1e-30
    if gain[j] / total < 0.85:
        return [(i0, i1)]
    cut = i0 + j + 1
    return _split(r, i0, cut, min_len, depth + 1) + _split(r, cut, i1, min_len, depth + 1)


def failure_windows(ev: Evaluation, labels: np.ndarray, signatures: bool = True
                    ) -> list[dict[str, Any]]:
    """Windows where the smoothed residual exceeds the threshold; a window is cut where the
    phase changes and where the residual steps (so each window has one signature).
    ``signatures=False``: the windows without their ``signature`` (the diagnosis asks only
    which windows are still open after a fit; the signatures were ~70 % of the time)."""
    opt = ev.target.options
    n_s = max(1, round(opt.smooth * opt.rate))
    out = []
    for name in ev.target.names:
        r = np.nan_to_num(ev.residual[name])
        sigma = ev.target.noise[name]
        bad = np.abs(smooth(r, n_s)) > opt.threshold * sigma
        bad &= ev.target.grid >= opt.skip_start
        # merge gaps shorter than the smoothing window, drop short runs
        idx = np.flatnonzero(bad)
        if not idx.size:
            continue
        splits = np.flatnonzero(np.diff(idx) > 2 * n_s) + 1
        spans = []
        for run_idx in np.split(idx, splits):
            a, b = int(run_idx[0]), int(run_idx[-1]) + 1
            cuts = [a] + [i for i in range(a + 1, b) if labels[i] != labels[i - 1]] + [b]
            for c0, c1 in itertools.pairwise(cuts):
                spans += _split(r, c0, c1, max(int(0.2 * opt.rate), 2 * n_s))
        for i0, i1 in spans:
            if (i1 - i0) / opt.rate < opt.min_window:
                continue
            sel = np.zeros(r.shape, bool)
            sel[i0:i1] = True
            vals, counts = np.unique(labels[i0:i1], return_counts=True)
            seg = r[i0:i1]
            unit = ev.target.measured.signals[name].unit
            scale = 1e5 if unit == "Pa" else 1.0
            out.append({
                "signal": name,
                "t_start": round(float(ev.target.grid[i0]), 4),
                "t_end": round(float(ev.target.grid[i1 - 1]), 4),
                "phase": str(vals[int(np.argmax(counts))]),
                "peak": round(float(seg[np.argmax(np.abs(seg))]) / scale, 5),
                "rms": round(float(np.sqrt(np.mean(seg ** 2))) / scale, 5),
                "unit": "bar" if unit == "Pa" else unit,
                "noise_floors": round(float(np.sqrt(np.mean(seg ** 2))) / sigma, 2),
            })
            if signatures:
                out[-1]["signature"] = signature(ev, name, sel)
    out.sort(key=lambda w: -w["noise_floors"])
    return out


# -- timing ---------------------------------------------------------------------------------
def timing(ev: Evaluation) -> dict[str, Any]:
    """Extension time and pressure build-up delay, measured against model."""
    tg = ev.target
    g = tg.grid
    out: dict[str, Any] = {}
    res = ev.result
    u = next((res.signals[k] for k in res.signals if k.endswith(".u")), None)
    if u is None:
        return out
    ug = np.interp(g, res.t + ev.offset, u)
    on = np.flatnonzero(np.abs(ug) > 1e-6)
    if not on.size:
        return out
    t_cmd = float(g[on[0]])
    name = tg.names[0]
    for side, y in (("measured", tg.observed[name]), ("model", ev.model[name])):
        before = y[(g < t_cmd) & (g > tg.options.skip_start)]
        before = before[np.isfinite(before)]  # (none where the input was clipped)
        base = float(np.median(before)) if before.size else float(y[0])
        rise = np.flatnonzero((g >= t_cmd) & (y > base + 0.5e5))
        out[f"buildup_delay_s_{side}"] = round(float(g[rise[0]]) - t_cmd, 4) if rise.size \
            else None
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if cyl is not None:
        stroke = res.rig.components[cyl].p.stroke
        xm = np.interp(g, res.t + ev.offset, res.signals[f"{cyl}.x"])
        end = np.flatnonzero((g >= t_cmd) & (xm >= stroke - 1e-3))
        out["extension_time_s_model"] = round(float(g[end[0]]) - t_cmd, 3) if end.size \
            else None
        if "cylinder/position" in tg.observed:
            xo = tg.observed["cylinder/position"]
            endo = np.flatnonzero((g >= t_cmd) & (xo >= stroke - 1e-3))
            out["extension_time_s_measured"] = round(float(g[endo[0]]) - t_cmd, 3) \
                if endo.size else None
        else:  # end of stroke seen in the pressure: it climbs to the relief setting
            pump = next((c for c in res.rig.components.values() if c.kind == "pump"), None)
            if pump is not None:
                y = tg.observed[name]
                high = np.flatnonzero((g >= t_cmd) & (y > 0.9 * (pump.p.relief_pressure - P_ATM)
                                                      + P_ATM))
                if high.size:
                    # back off to where the final climb started (last time below 30 % of it)
                    low = np.flatnonzero((g < g[high[0]]) & (y < 0.3 * (
                        pump.p.relief_pressure - P_ATM) + P_ATM))
                    i = low[-1] if low.size else high[0]
                    out["extension_time_s_measured_estimate"] = round(float(g[i]) - t_cmd, 3)
                    out["extension_time_note"] = "estimated from the pressure climbing to the " \
                        "relief setting (no position channel): the end of stroke, unless the " \
                        "relief opened earlier for another reason"
    return out


@dataclass
class Comparison:
    evaluation: Evaluation
    labels: np.ndarray
    metrics: dict[str, Any]
    windows: list[dict[str, Any]]

    def summary(self) -> dict[str, Any]:
        return {**self.metrics, "failure_windows": self.windows}


def signal_metrics(ev: Evaluation, labels: np.ndarray) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in ev.target.names:
        m = ev.mask()
        y = ev.target.observed[name][m]
        r = ev.residual[name][m]
        unit = ev.target.measured.signals[name].unit
        scale = 1e5 if unit == "Pa" else 1.0
        rng = float(np.ptp(y)) or 1.0
        rmse = float(np.sqrt(np.mean(r * r)))
        ss = float(np.sum((y - y.mean()) ** 2)) or 1e-30
        per_phase = {}
        for ph in PHASES:
            sel = labels == ph
            if sel.any() and np.any(ev.mask(sel)):
                per_phase[ph] = round(ev.rmse(name, sel) / scale, 5)
        out[name] = {
            "unit": "bar" if unit == "Pa" else unit,
            "rmse": round(rmse / scale, 5),
            "nrmse": round(rmse / rng, 6),
            "fit_percent": round(100.0 * (1.0 - np.linalg.norm(r) / np.sqrt(ss)), 3),
            "r2": round(1.0 - float(np.sum(r * r)) / ss, 6),
            "max_error": round(float(np.max(np.abs(r))) / scale, 5),
            "noise_floor": round(ev.target.noise[name] / scale, 6),
            "error_noise_floors": round(rmse / ev.target.noise[name], 3),
            "rmse_by_phase": per_phase,
        }
    return out


def compare(measured: MeasuredRun, cfg: RigConfig, options: CompareOptions | None = None
            ) -> Comparison:
    """The whole comparison of ``cfg`` against ``measured``."""
    target = prepare(measured, cfg, options)
    ev = target.evaluate()
    labels = phases(ev)
    windows = failure_windows(ev, labels)
    metrics = {
        "measured": measured.source,
        "config": cfg.source,
        "config_hash": ev.config.digest(),
        "enabled_effects": cfg.enabled_effects(),
        "time_offset_s": ev.offset,
        "command_shift_s": target.command_shift,
        "time_offset_note": "0: the measured valve command was replayed" if target.replayed
        else "model time shifted by this to match the measurement",
        "error": round(ev.error(), 4),
        "error_unit": "noise floors (RMS over signals of RMSE / noise floor)",
        "signals": signal_metrics(ev, labels),
        "timing": timing(ev),
        "notes": target.notes + measured.notes,
    }
    if target.options.check_step:
        metrics.update(numerical_error(target, ev))
        if (metrics.get("numerical_error") or 0.0) > 1.0:
            metrics["notes"] = [*metrics["notes"], metrics["numerical_error_note"]]
    return Comparison(ev, labels, metrics, windows)


def numerical_error(target: Target, ev: Evaluation) -> dict[str, Any]:
    """How much the model's output moves with a finer exchange step (half, else a fifth or a
    tenth, the first that is a whole number of samples), in noise floors
    (combined as the error is): the part of any residual that is the model's discretisation
    (integration over the step, line delays rounded to whole steps), not missing physics."""
    h = float(ev.config.get("exchange_step", 1e-3))
    half, why = None, ""
    for div in (2, 5, 10):  # the first finer step that is a whole number of samples
        cfg = target.config.copy()
        cfg.raw["exchange_step"] = h / div
        try:
            half = target.evaluate(cfg)
            break
        except ConfigError as exc:
            why = str(exc)
    if half is None:
        return {"numerical_error": None, "numerical_error_note": f"not estimated: {why}"}
    m = ev.mask() & half.mask()
    vals = [float(np.sqrt(np.mean((ev.model[n][m] - half.model[n][m]) ** 2)))
            / target.noise[n] for n in target.names]
    err = round(float(np.sqrt(np.mean(np.square(vals)))), 3)
    note = (f"the model's discretisation is worth {err:.3g} noise floors (its output moves "
            f"that much with a {div}x finer exchange step than {h:g} s: the step, line delays "
            "rounded to it): residuals of that size, in fast transients, may be numerical "
            "rather than missing physics")
    if err > 1.0:
        note += f"; compare with exchange_step={h / div:g} to tell"
    return {"numerical_error": err, "numerical_error_step_s": h / div,
            "numerical_error_note": note}
