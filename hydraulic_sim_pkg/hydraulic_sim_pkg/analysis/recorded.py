"""The model's run as a bag recorded it, held against a logger file (or a second bag).

``hydrig compare --model BAG --measured FILE`` takes the twin's run from the bag the node
graph recorded (with the commands it really got, its overruns, any parameter changed at run
time) instead of re-simulating it from a config. The steps:

1. **Read the bag** (:func:`read_recorded`): each rig signal from the topics the channel map's
   ``topics`` column names (default: the project's topic contract), in the bag's time base:
   the messages' sim-time stamps, or wall-clock stamps (Unix epoch, counted from the bag's
   first stamp). The component ``JointState`` topics give the model's own signals (the
   cylinder's ``x``, ``v``, ``p_a``, the command ``u``) for phases and signatures.
2. **Align the time bases** (:func:`align`). Model time of a logger sample at logger time
   ``t_log`` (seconds since its first sample, on the logger's own clock)::

       t_model = offset + (1 + rate) * t_log        drift_ppm = (1 / (1 + rate) - 1) * 1e6

   ``offset`` is the model time of the logger's first sample; ``drift_ppm`` how much faster
   the logger's clock runs than the bag's. With a common clock (wall-clock stamps in the bag
   and a start time in the logger file) the coarse offset comes from the clocks and must
   leave the two records overlapping; without one (sim-time stamps) it is found by
   cross-correlating the pressure gradients over all lags. Both are then refined together by
   least squares on the primary signal (the transducer), sub-sample: the logger's samples
   against the model's record interpolated at ``offset + (1 + rate) t_log``. A fit on the
   pressure takes any timing error of the model (a missing effect that slows the stroke) for
   clock drift; so when both records hold the valve command, its changes are the common
   events instead (offset from the first, drift from a line through them if they span more
   than a second) and the pressure is not used to align.
3. **Compare** (:func:`compare_recorded`): the model's record is put into logger time and the
   rest is :mod:`.compare`'s: the grid and noise floors (``prepare``), metrics, phases,
   failure windows and timing, the same summary, report arrays and ledger entry.
"""

from __future__ import annotations

import calendar
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BagError, ConfigError
from ..io.channel_map import ChannelMap, load_channel_map
from .compare import (
    CompareOptions,
    Comparison,
    Evaluation,
    failure_windows,
    phases,
    prepare,
    resample,
    signal_metrics,
    timing,
)
from .measurement import MeasuredRun, Series, hydac_run

WALL_CLOCK_NS = 5 * 10**17  # stamps after 1985 (5e8 s) are wall clock, not sim time
_FLUID = "sensor_msgs/msg/FluidPressure"
_JOINT = "sensor_msgs/msg/JointState"
_FLOAT = "std_msgs/msg/Float64"
_BATCH = "std_msgs/msg/Float64MultiArray"


@dataclass
class RecordedRun:
    """The model's run from a bag: rig signals and component signals in the bag's time base.

    ``series``: rig signal -> Series (t [s] from ``epoch_ns``); ``topics``: rig signal -> the
    topic (and entry) it came from; ``clock``: ``sim time`` or ``wall clock``; ``epoch_ns``:
    the stamp of t = 0 (0 for sim time); ``components``: component -> {entry: values} from
    its ``JointState`` topic, with its stamps under ``"t"``.
    """

    source: str
    series: dict[str, Series]
    topics: dict[str, str]
    clock: str
    epoch_ns: int
    components: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    @property
    def time_range(self) -> tuple[float, float]:
        ts = [s.t for s in self.series.values() if s.t.size]
        return min(float(t[0]) for t in ts), max(float(t[-1]) for t in ts)


def _find_topic(spec: str, types: dict[str, str]) -> str | None:
    """The bag topic that relative ``spec`` names: ``/spec`` or one ``/<ns>/spec``."""
    exact = "/" + spec
    if exact in types:
        return exact
    found = [t for t in types if t.endswith(exact)]
    return found[0] if len(found) == 1 else None


def _stamps(msgs: list[tuple[int, Any]]) -> np.ndarray:
    return np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                     for _, m in msgs], dtype=np.int64)


def _decode(topic: str, msgtype: str, entry: str | None, msgs: list[tuple[int, Any]],
            path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """(stamps [ns], values, rate [Hz]) of one topic (or JointState entry)."""
    if msgtype == _FLUID:
        return _stamps(msgs), np.array([m.fluid_pressure for _, m in msgs]), 0.0
    if msgtype == _FLOAT:
        return np.array([s for s, _ in msgs], dtype=np.int64), np.array(
            [m.data for _, m in msgs]), 0.0
    if msgtype == _BATCH:
        starts, values, rate = [], [], 0.0
        for _, m in msgs:
            off = m.layout.data_offset
            data = np.asarray(m.data, dtype=np.float64)
            rate = float(data[1])
            n = data.size - off
            starts.append(data[0] + (np.arange(n) + 1.0) / rate)
            values.append(data[off:])
        t = np.concatenate(starts) if starts else np.zeros(0)
        return np.round(t * 1e9).astype(np.int64), np.concatenate(values) if values else t, rate
    if msgtype == _JOINT:
        names = list(msgs[0][1].name) if msgs else []
        key, _, part = (entry or "").partition(".")
        if key not in names:
            raise BagError(f"{path}: topic {topic} has no entry {key!r} (entries: "
                           f"{', '.join(names)})")
        i = names.index(key)
        attr = {"e": "effort", "f": "velocity"}.get(part, "position")
        return _stamps(msgs), np.array([getattr(m, attr)[i] for _, m in msgs]), 0.0
    raise BagError(f"{path}: topic {topic} is {msgtype}; expected FluidPressure, Float64, "
                   "Float64MultiArray or JointState")


def _unit(signal: str, msgtype: str) -> str:
    if msgtype in (_FLUID, _BATCH) or signal.endswith(("port_a", "port_b")):
        return "Pa"
    return {"valve/command": "V", "cylinder/position": "m"}.get(signal, "1")


def read_recorded(path: str | Path, cmap: ChannelMap | None = None,
                  signals: list[str] | None = None, rates: dict[str, float] | None = None,
                  *, optional: list[str] | None = None) -> RecordedRun:
    """Read the model's run from the bag at ``path`` (see the module docstring, step 1).

    ``signals``: the rig signals wanted (default: every signal of the map's topic column);
    one the bag has none of the topics for is a :class:`BagError` naming the topics looked
    for and the bag's topics. ``rates``: the measured rate per signal: a high-rate batch
    (``samples/raw``) is taken only for a measurement sampled at least half as fast.
    ``optional``: more signals, read when the bag has them.
    """
    from ..io.bagfile import bag_topics, read_bag

    path = Path(path)
    topics = (cmap.topics if cmap is not None and cmap.topics else None) or \
        load_channel_map(None).topics
    types = bag_topics(path)
    wanted = signals if signals is not None else list(topics)
    chosen: dict[str, tuple[str, str | None]] = {}
    candidates: dict[str, list[tuple[str, str | None]]] = {}
    for signal in wanted + [s for s in optional or [] if s not in wanted]:
        required = signal in wanted
        specs = topics.get(signal)
        if not specs and not required:
            continue
        if not specs:
            raise ConfigError(f"no topic for rig signal {signal!r} in the channel map's "
                              "'topics' column", source=cmap.source if cmap else None,
                              key=f"topics.{signal}")
        present = []
        for spec in specs:
            name, _, entry = spec.partition(":")
            topic = _find_topic(name, types)
            if topic is not None:
                present.append((topic, entry or None))
        if not present and not required:
            continue
        if not present:
            raise BagError(
                f"{path}: the model's {signal} is on none of the topics "
                f"{', '.join('/' + s for s in specs)} (the bag has: "
                f"{', '.join(sorted(types)) or 'no topics'}; map the signal to one of them "
                "in the channel map's 'topics' column)")
        chosen[signal] = present[0]
        candidates[signal] = present
    joints = sorted(t for t, mt in types.items() if mt == _JOINT and t.endswith("/ports"))
    need = sorted({t for p in candidates.values() for t, _ in p} | set(joints))
    data = read_bag(path, need)
    decoded: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
    for signal, present in candidates.items():
        meas_rate = (rates or {}).get(signal)
        for i, (topic, entry) in enumerate(present):
            stamps, values, rate = _decode(topic, types[topic], entry, data[topic], path)
            slow = meas_rate is not None and rate > 0 and meas_rate < 0.5 * rate
            if not stamps.size or (slow and i + 1 < len(present)):
                continue  # empty, or a raw batch faster than the logger: the next one
            chosen[signal] = (topic, entry)
            decoded[signal] = (stamps, values, rate)
            break
        else:
            raise BagError(f"{path}: no message on {', '.join(t for t, _ in present)} "
                           f"(the model's {signal})")
    if not decoded:
        return RecordedRun(str(path), {}, {}, "sim time", 0, {})
    clocks = {sig: int(st[0]) > WALL_CLOCK_NS for sig, (st, _, _) in decoded.items()}
    if len(set(clocks.values())) > 1:  # e.g. a real driver in wall time beside the sim time
        def listing(wall: bool) -> str:
            return ", ".join(chosen[s][0] for s, w in clocks.items() if w == wall)

        raise BagError(f"{path}: {listing(True)} stamped in wall-clock time but "
                       f"{listing(False)} in sim time: one record needs one time base "
                       "(compare them in separate runs, or map only one clock's topics)")
    first = min(int(s[0]) for s, _, _ in decoded.values())
    wall = first > WALL_CLOCK_NS
    epoch = first if wall else 0
    series = {}
    for signal, (stamps, values, _) in decoded.items():
        topic = chosen[signal][0]
        order = np.argsort(stamps, kind="stable")
        series[signal] = Series((stamps[order] - epoch) * 1e-9, values[order].astype(float),
                                _unit(signal, types[topic]))
    components: dict[str, dict[str, np.ndarray]] = {}
    for topic in joints:
        msgs = data[topic]
        if not msgs:
            continue
        comp = topic.rsplit("/", 2)[-2]
        if (int(_stamps(msgs[:1])[0]) > WALL_CLOCK_NS) != wall:
            continue  # another time base than the compared signals: not the same record
        names = list(msgs[0][1].name)
        entries: dict[str, np.ndarray] = {"t": (_stamps(msgs) - epoch) * 1e-9}
        for i, n in enumerate(names):
            entries[n] = np.array([m.position[i] for _, m in msgs])
            entries[f"{n}.e"] = np.array([m.effort[i] for _, m in msgs])
            entries[f"{n}.f"] = np.array([m.velocity[i] for _, m in msgs])
        components[comp] = entries
    return RecordedRun(str(path), series,
                       {s: t + (f":{e}" if e else "") for s, (t, e) in chosen.items()},
                       "wall clock" if wall else "sim time", epoch, components)


# -- the measured side ------------------------------------------------------------------------
@dataclass
class LoggerRun:
    """A measured run with what the alignment needs: its start on its own clock, if known."""

    run: MeasuredRun
    start_ns: int | None  # wall time of its t = 0 (logger clock, taken as UTC), if known
    period: float


def load_logger(path: str | Path, map_path: str | Path | None = None) -> LoggerRun:
    """A HYDAC export (through the channel map) or a bag, as a measured run with its start."""
    from .measurement import load_measured

    path = Path(path)
    if not path.exists():
        raise ConfigError("no such measurement file or bag", source=str(path))
    if path.is_dir() or path.suffix in (".mcap", ".db3"):
        # a second bag (a real driver's, or another run): its signals through the same
        # topic column; a bag that follows none of it, as measurement.from_bag reads it
        cmap = load_channel_map(map_path) if map_path is not None else None
        rec = read_recorded(path, cmap, [], optional=list(
            (cmap.topics if cmap is not None and cmap.topics else None)
            or load_channel_map(None).topics))
        if rec.series:
            t0 = min(float(s.t[0]) for s in rec.series.values())
            signals = {k: Series(v.t - t0, v.values, v.unit) for k, v in rec.series.items()}
            run = MeasuredRun(str(path), signals)
            start = rec.epoch_ns + round(t0 * 1e9) if rec.clock == "wall clock" else None
        else:
            run, start = load_measured(path, map_path), None
        t = next(iter(run.signals.values())).t
        return LoggerRun(run, start, float(np.median(np.diff(t))) if t.size > 1 else 1e-3)
    from ..io.hydac import read_hydac

    meas = read_hydac(path)
    start = None
    if meas.start_time is not None:
        st = meas.start_time
        start = calendar.timegm(st.timetuple()) * 1_000_000_000 + st.microsecond * 1000
    run = hydac_run(path, meas, map_path)
    return LoggerRun(run, start, meas.sample_period)


def _as_transducer_output(name: str, meas: Series, model_rate: float, cfg: Any | None
                          ) -> tuple[Series, str]:
    """``meas`` (the transducer's raw samples) as the twin's transducer output would read
    them: its anti-alias FIR and decimation (``physics.transducer``, the config's sensor or the
    default one at these rates), so that a 10 kHz logger and the model's 1 kHz FluidPressure
    carry the same filter and its group delay."""
    from scipy.signal import lfilter, lfilter_zi

    from ..physics.transducer import PressureTransducer, TransducerParams

    sensor = None
    if cfg is not None:
        from ..sim.rig import build_rig

        sensor = next((c for c in build_rig(cfg).components.values() if c.kind == "sensor"),
                      None)
    if sensor is None or abs(sensor.p.sample_rate - meas.rate) > 0.01 * meas.rate:
        sensor = PressureTransducer("sensor", TransducerParams(
            sample_rate=round(meas.rate), output_rate=round(model_rate)))
    taps, m = sensor.taps, sensor.decimation
    y, _ = lfilter(taps, 1.0, meas.values, zi=lfilter_zi(taps, 1.0) * meas.values[0])
    note = (f"{name}: the logger's {meas.rate:g} Hz samples are put through the transducer's "
            f"anti-alias filter and decimated to the model's {model_rate:g} Hz output (the "
            f"model's record is that output; group delay {sensor.group_delay * 1e3:g} ms)")
    return Series(meas.t[m - 1::m], y[m - 1::m], meas.unit), note


# -- alignment --------------------------------------------------------------------------------
@dataclass
class Alignment:
    """``t_model = offset + (1 + rate) * t_log`` (see the module docstring)."""

    offset: float
    rate: float
    method: str
    model_range: tuple[float, float]
    logger_range: tuple[float, float]
    notes: list[str] = field(default_factory=list)
    drift_resolution_ppm: float | None = None  # one logger sample over the overlap

    @property
    def drift_ppm(self) -> float:
        return (1.0 / (1.0 + self.rate) - 1.0) * 1e6

    def to_model(self, t_log: np.ndarray) -> np.ndarray:
        return self.offset + (1.0 + self.rate) * t_log

    def to_logger(self, t_model: np.ndarray) -> np.ndarray:
        return (t_model - self.offset) / (1.0 + self.rate)

    def as_dict(self) -> dict[str, Any]:
        res = self.drift_resolution_ppm
        return {"offset_s": round(self.offset, 7), "drift_ppm": round(self.drift_ppm, 2),
                **({"drift_resolution_ppm": round(res, 2)} if res is not None else {}),
                "method": self.method,
                "model_range_s": [round(v, 6) for v in self.model_range],
                "logger_range_s": [round(v, 6) for v in self.logger_range]}


def _iso(epoch_ns: int, t: float) -> str:
    stamp = datetime.fromtimestamp(epoch_ns * 1e-9 + t, tz=UTC)
    return stamp.strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"


def _xcorr_offset(model: Series, meas: Series, rate: float, window: tuple[float, float]
                  ) -> float:
    """Model time of the logger's t = 0 that best lines up the two gradients (1/rate grid),
    searched over ``window`` (seconds of model time)."""
    from scipy.signal import correlate

    gm = np.arange(float(model.t[0]), float(model.t[-1]), 1.0 / rate)
    gl = np.arange(0.0, float(meas.t[-1]), 1.0 / rate)
    a = np.nan_to_num(np.gradient(resample(model.t, model.values, gm, rate)))
    b = np.nan_to_num(np.gradient(resample(meas.t, meas.values, gl, rate)))
    corr = correlate(a, b, mode="full", method="fft")
    lags = (np.arange(corr.size) - (b.size - 1)) / rate + gm[0]  # model time of logger t=0
    ok = (lags >= window[0]) & (lags <= window[1])
    if not ok.any():
        return float(np.clip(0.0, *window))
    return float(lags[ok][int(np.argmax(corr[ok]))])


def _edges(series: Series, tol: float = 5e-3) -> np.ndarray:
    """Times of the first sample after each change of a piecewise-constant command."""
    return series.t[np.flatnonzero(np.abs(np.diff(series.values)) > tol) + 1]


def _command_edges(recorded: RecordedRun, logger: LoggerRun
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """(model times, logger times) of the valve command's changes, when both records hold
    the command and change it equally often; None otherwise."""
    name = "valve/command"
    if name not in recorded.series or name not in logger.run.signals:
        return None
    model, meas = _edges(recorded.series[name]), _edges(logger.run.signals[name])
    if not model.size or model.size != meas.size:
        return None
    return model, meas


def _align_on_command(recorded: RecordedRun, logger: LoggerRun,
                      edges: tuple[np.ndarray, np.ndarray], drift: bool,
                      model_range: tuple[float, float], duration: float) -> Alignment:
    """The command's changes as the common events: a change first seen at logger sample
    ``t_i`` happened in ``(t_i-1, t_i]`` and is taken at ``t_i``; the model applies command
    ``u_k`` from its stamp. One change gives the offset; changes spread over more than a
    second also give the drift (a straight line through them)."""
    model, meas = edges
    notes = []
    spread = float(meas[-1] - meas[0])
    if drift and model.size >= 2 and spread > 1.0:
        slope, off = np.polyfit(meas, model, 1)
        rate = float(slope) - 1.0
        method = f"the valve command's {model.size} changes (common events)"
    else:
        rate, off = 0.0, float(model[0] - meas[0])
        method = "the valve command's first change (a common event)"
        if drift:
            notes.append("clock drift not measurable from the command's changes (fewer than "
                         "two, or within a second): taken as 0")
    m0, m1 = model_range
    if off > m1 or off + duration < m0:
        raise ConfigError(f"no overlap in time: the model's record covers {m0:.4f} to "
                          f"{m1:.4f} s, the logger's, placed by the command at {off:.4f} s, "
                          f"{off:.4f} to {off + duration:.4f} s", source=logger.run.source)
    return Alignment(float(off), rate, method, model_range, (0.0, duration), notes)


def align(recorded: RecordedRun, logger: LoggerRun, signal: str, *,
          offset: float | None = None, drift: bool = True, rate: float = 1000.0
          ) -> Alignment:
    """Find ``offset`` and drift between the model's record and the logger's (module doc).

    ``offset``: the model time of the logger's first sample when a common event gives it
    (then only the drift and a sub-sample correction are fitted). Raises
    :class:`ConfigError` naming the two time ranges when the records do not overlap.
    """
    from scipy.optimize import least_squares

    model = recorded.series[signal]
    meas = logger.run.signals[signal]
    m0, m1 = recorded.time_range
    duration = float(meas.t[-1])
    notes: list[str] = []
    edges = _command_edges(recorded, logger)
    if offset is None and edges is not None:
        return _align_on_command(recorded, logger, edges, drift, (m0, m1), duration)
    if offset is not None:
        coarse, method = offset, "the given offset (--time-offset), refined by least squares"
    elif recorded.clock == "wall clock" and logger.start_ns is not None:
        coarse = (logger.start_ns - recorded.epoch_ns) * 1e-9
        if coarse > m1 or coarse + duration < m0:
            raise ConfigError(
                f"no overlap in time: the model's bag {recorded.source} runs "
                f"{_iso(recorded.epoch_ns, m0)} to {_iso(recorded.epoch_ns, m1)}, the logger "
                f"file runs {_iso(logger.start_ns, 0.0)} to {_iso(logger.start_ns, duration)} "
                "(both clocks taken as UTC; give --time-offset S if the clocks disagree)",
                source=logger.run.source)
        coarse = _xcorr_offset(model, meas, rate, (coarse - 2.0, coarse + 2.0))
        method = "wall clocks, refined by cross-correlation and least squares"
    else:
        coarse = _xcorr_offset(model, meas, rate, (m0 - duration, m1))
        why = ("no start time in the logger file" if logger.start_ns is None else
               f"the bag in {recorded.clock}: no clock in common with the logger's")
        method = f"cross-correlation ({why}), refined by least squares"
    if coarse > m1 or coarse + duration < m0:
        raise ConfigError(f"no overlap in time: the model's record covers {m0:.4f} to "
                          f"{m1:.4f} s, the logger's, placed at offset {coarse:.4f} s, "
                          f"{coarse:.4f} to {coarse + duration:.4f} s", source=logger.run.source)
    # least squares on the primary signal, both on a grid of the logger's time
    grid = np.arange(0.0, duration, 1.0 / rate)
    observed = resample(meas.t, meas.values, grid, rate)
    step_in = float(np.median(np.diff(model.t))) if model.t.size > 1 else 1.0 / rate
    k = max(1, round(1.0 / (rate * step_in)))
    from .compare import smooth

    ys = smooth(model.values, k) if k > 1 else model.values
    scale = float(np.nanstd(observed)) or 1.0

    def residual(p: np.ndarray) -> np.ndarray:
        tm = p[0] + (1.0 + p[1]) * grid
        r = (np.interp(tm, model.t, ys, left=np.nan, right=np.nan) - observed) / scale
        return np.nan_to_num(r)

    fit_drift = drift and (min(m1, coarse + duration) - max(m0, coarse)) > 2.0
    if drift and not fit_drift:
        notes.append("overlap shorter than 2 s: drift not fitted (taken as 0)")
    if fit_drift:
        sol = least_squares(residual, [coarse, 0.0], x_scale=[1e-4, 1e-5],
                            diff_step=[1e-7, 1e-7])
        off, rate_fit = float(sol.x[0]), float(sol.x[1])
    else:
        sol = least_squares(lambda p: residual(np.array([p[0], 0.0])), [coarse],
                            x_scale=[1e-4], diff_step=[1e-7])
        off, rate_fit = float(sol.x[0]), 0.0
    overlap = min(m1, off + duration) - max(m0, off)
    resolution = logger.period / overlap * 1e6 if fit_drift else None
    al = Alignment(off, rate_fit, method, (m0, m1), (0.0, duration), notes,
                   drift_resolution_ppm=resolution)
    if resolution is not None and abs(al.drift_ppm) < resolution:
        notes.append(f"clock drift {al.drift_ppm:+.1f} ppm is below the resolution of one "
                     f"logger sample over the {overlap:.1f} s overlap ({resolution:.0f} ppm): "
                     "not significant")
    return al


# -- the comparison ---------------------------------------------------------------------------
@dataclass
class _Part:
    name: str
    kind: str
    p: Any


@dataclass
class _Rig:
    components: dict[str, Any]


@dataclass
class RecordedResult:
    """The model's record in logger time, shaped as :class:`..sim.runner.Result` is for the
    functions of :mod:`.compare` (``t``, ``signals``, ``rig.components``)."""

    rig: Any
    t: np.ndarray
    signals: dict[str, np.ndarray]
    samples: dict[str, np.ndarray] = field(default_factory=dict)
    sample_rate: dict[str, float] = field(default_factory=dict)


def _result(recorded: RecordedRun, al: Alignment, cfg: Any | None) -> tuple[RecordedResult,
                                                                            list[str]]:
    notes: list[str] = []
    comps = recorded.components
    base = next((c for c in ("cylinder", *comps) if c in comps), None)
    if base is None:
        notes.append("no component JointState topics (<component>/ports) in the bag: no "
                     "phases or timing from the model's own signals")
        return RecordedResult(_Rig({}), np.zeros(1), {}), notes
    t_model = comps[base]["t"]
    signals: dict[str, np.ndarray] = {}
    for comp, entries in comps.items():
        for key, values in entries.items():
            if key != "t":
                signals[f"{comp}.{key}"] = np.interp(t_model, entries["t"], values)
    if cfg is not None:
        from ..sim.rig import build_rig

        rig: Any = build_rig(cfg)
    else:
        parts: dict[str, Any] = {}
        for comp, entries in comps.items():
            if {"x", "v", "p_a"} <= set(entries):
                stroke = float(np.nanmax(entries["x"]))
                parts[comp] = _Part(comp, "cylinder", _Stroke(stroke))
                notes.append(f"no config: {comp}'s stroke taken as the largest position it "
                             f"reached ({stroke * 1e3:.1f} mm)")
            elif "u" in entries:
                parts[comp] = _Part(comp, "command", None)
        rig = _Rig(parts)
    return RecordedResult(rig, al.to_logger(t_model), signals), notes


@dataclass
class _Stroke:
    stroke: float


class _NoConfig:
    """What :func:`.compare.prepare` and the summary read of a config, when none is given."""

    model = "network"

    def __init__(self, source: str) -> None:
        self.source = source

    def digest(self) -> str:
        import hashlib

        return hashlib.sha256(self.source.encode()).hexdigest()[:12]

    def enabled_effects(self) -> list[str]:
        return []


def compare_recorded(model_bag: str | Path, logger: LoggerRun, cfg: Any | None = None,
                     options: CompareOptions | None = None, map_path: str | Path | None = None,
                     *, offset: float | None = None, drift: bool = True) -> Comparison:
    """The comparison of the model's recorded run with the logger's (module docstring)."""
    opt = options or CompareOptions(check_step=False)
    measured = logger.run
    cmap = load_channel_map(map_path) if map_path is not None else None
    names = [n for n in measured.signals if n != "valve/command"]
    names.sort(key=lambda n: (n != "cylinder/port_a", n))
    if not names:
        raise ConfigError(f"nothing to compare: the measurement has "
                          f"{', '.join(measured.signals)}", source=measured.source)
    rates = {n: measured.signals[n].rate for n in names}
    # the valve command, if both records hold it, is a common event for the alignment
    optional = ["valve/command"] if "valve/command" in measured.signals else []
    recorded = read_recorded(model_bag, cmap, names, rates, optional=optional)
    filter_notes: list[str] = []
    signals = dict(measured.signals)
    for n in names:
        meas, rec = measured.signals[n], recorded.series[n]
        if meas.unit == "Pa" and rec.rate < 0.5 * meas.rate:
            signals[n], note = _as_transducer_output(n, meas, rec.rate, cfg)
            filter_notes.append(note)
    if filter_notes:
        measured = MeasuredRun(measured.source, signals, measured.meta, measured.notes)
        logger = LoggerRun(measured, logger.start_ns, logger.period)
    al = align(recorded, logger, names[0], offset=offset, drift=drift, rate=opt.rate)
    config = cfg if cfg is not None else _NoConfig(f"{model_bag} (recorded run)")
    target = prepare(measured, config, opt)  # grid, observed, noise floors in logger time
    res, notes = _result(recorded, al, cfg)
    model = {n: resample(al.to_logger(recorded.series[n].t), recorded.series[n].values,
                         target.grid, opt.rate) for n in target.names}
    resid = {n: target.observed[n] - model[n] for n in target.names}
    ev = Evaluation(target, config, res, 0.0, model, resid)  # type: ignore[arg-type]
    labels = phases(ev)
    windows = failure_windows(ev, labels)
    metrics = {
        "measured": measured.source,
        "model_bag": str(model_bag),
        "config": f"{model_bag} (recorded run)",
        "config_hash": config.digest() if cfg is None else f"rec-{cfg.digest()}",
        "enabled_effects": cfg.enabled_effects() if cfg is not None else [],
        "time_offset_s": al.offset,
        "time_offset_note": "model time of the logger's first sample (" + al.method + ")",
        "clock_drift_ppm": round(al.drift_ppm, 2),
        "clock_drift_note": "how much faster the logger's clock runs than the bag's; "
                            "corrected before comparing",
        "alignment": {**al.as_dict(), "model_clock": recorded.clock,
                      "topics": recorded.topics},
        "command_shift_s": 0.0,
        "error": round(ev.error(), 4),
        "error_unit": "noise floors (RMS over signals of RMSE / noise floor)",
        "signals": signal_metrics(ev, labels),
        "timing": timing(ev),
        "notes": [n for n in target.notes if "command profile" not in n] + al.notes + notes
        + filter_notes + measured.notes,
    }
    return Comparison(ev, labels, metrics, windows)
