"""In-process lockstep runner: every component steps once per exchange step.

Semantics (the ROS graph follows the same rules, so both give the same numbers):

- At step k (interval ``[t_k, t_k + h]``), a port's wave is ``c = e - Zs*f`` of the port at
  the other end of its line, as that end left it at the end of step ``k - n`` (n = the line's
  whole delay steps; before the start, the quiescent initial state), interpolated with step
  ``k - n - 1`` for the fractional part of the delay and filtered by the wall friction
  (``physics.line``: ``half_arrive`` / ``half_push``, the kernels every loop calls).
- A scalar signal reaches its destination one exchange step late (the value its source wrote
  at the end of step k-1). A high-rate (``samples``) signal is consumed in the same step by a
  sink (the transducer), which is stepped after its source.
- Components are otherwise independent within a step, so their order does not matter.
- A *deferrable* sink (the transducer: chunk-invariant, read by nobody) is fed its whole input
  in one block after the loop, which gives the same numbers as feeding it step by step (a
  test holds the two side by side) at a fraction of the cost.

Returns a :class:`Result` with every output and port signal at the exchange rate and every
high-rate sample stream, as numpy arrays.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from ..physics.line import line_arrive, line_push
from . import compiled
from .config import RigConfig
from .rig import Rig, build_rig


@dataclass
class Result:
    """A run: time base ``t`` [s] (step ends, t[0] = 0 initial state) and named signals."""

    rig: Rig
    t: np.ndarray
    signals: dict[str, np.ndarray]
    samples: dict[str, np.ndarray]
    sample_rate: dict[str, float]
    wall_time: float = 0.0
    info: dict = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        if key in self.signals:
            return self.signals[key]
        if key in self.samples:
            return self.samples[key]
        raise KeyError(f"no signal {key!r}; signals: {', '.join(sorted(self.signals))}; "
                       f"samples: {', '.join(sorted(self.samples))}")

    @property
    def duration(self) -> float:
        """The simulated time [s]: every exchange step, also when a decimated record
        (``record_every`` not dividing the steps) ends before the last, at ``t[-1]``."""
        if "steps" in self.info and "exchange_step" in self.info:
            return float(self.info["steps"] * self.info["exchange_step"])
        return float(self.t[-1])

    def sample_time(self, key: str) -> np.ndarray:
        """Time [s] of each high-rate sample of ``key`` (end of each sample interval)."""
        n = len(self.samples[key])
        return (np.arange(n) + 1.0) / self.sample_rate[key]


def _order(rig: Rig) -> list[str]:
    """Components with the consumers of same-step samples after their sources."""
    names = list(rig.components)
    after = {n: {s.src[0] for s in rig.signals if s.samples and s.dst[0] == n} for n in names}
    out: list[str] = []
    seen: set[str] = set()

    def visit(n: str, stack: tuple[str, ...]) -> None:
        if n in seen:
            return
        if n in stack:
            raise ConfigError(f"high-rate signals form a loop through {n}", key="signals")
        for m in sorted(after[n]):
            visit(m, (*stack, n))
        seen.add(n)
        out.append(n)

    for n in names:
        visit(n, ())
    return out


def run(
    rig: Rig | RigConfig,
    duration: float | None = None,
    *,
    progress: Callable[[float, float], None] | None = None,
    stream: bool = False,
    engine: str = "auto",
    record_every: int = 1,
) -> Result:
    """Simulate ``rig`` for ``duration`` seconds (default: the config's).

    ``stream=True`` steps deferrable sinks every exchange step too, as the ROS graph does.
    ``engine``: ``"python"`` steps the Python components (the reference, what the ROS nodes
    run); ``"compiled"`` runs the whole network in one compiled loop (``sim.compiled``: the
    same numbers, several times faster; an error if the rig has a part it does not cover);
    ``"auto"`` (default) takes the compiled loop when it covers the rig. ``HYDRIG_ENGINE``
    in the environment overrides ``"auto"``.
    ``record_every`` = N records the outputs and ports at every N-th exchange step only
    (steps 0, N, 2N, ... up to the last; ``Result.t`` on that grid), the same values as every
    N-th row of a whole record; the high-rate samples stay whole. The compiled loop spends
    about an eighth of its time at 0.1 ms zeroing the pages of a whole record.
    """
    if int(record_every) != record_every or record_every < 1:
        raise ValueError(f"record_every must be a whole number >= 1, not {record_every!r}")
    every = int(record_every)
    if engine not in ("auto", "python", "compiled"):
        raise ValueError(f"engine must be auto, python or compiled, not {engine!r}")
    if engine == "auto":
        engine = os.environ.get("HYDRIG_ENGINE", "auto") or "auto"
    if isinstance(rig, RigConfig):
        rig = build_rig(rig)
    h = rig.exchange_step
    duration = rig.duration if duration is None else duration
    n_steps = round(duration / h)
    referenced = {s.src[0] for s in rig.signals if not s.samples}
    referenced |= {s.src[0] for s in rig.signals if s.samples
                   and not rig.components[s.dst[0]].deferrable}
    referenced |= {c.a[0] for c in rig.connections} | {c.b[0] for c in rig.connections}
    deferred = [rig.components[n] for n in _order(rig)
                if rig.components[n].deferrable and n not in referenced and not stream]
    comps = [rig.components[n] for n in _order(rig) if rig.components[n] not in deferred]

    # lines: the state of both directions (physics.line: ring, fractional delay, friction)
    feeds = []
    for con in rig.connections:
        pa, pb = rig.port(con.a), rig.port(con.b)
        zs = con.line.zs
        st, par = con.line.state(pb.e - zs * pb.f, pa.e - zs * pa.f)
        feeds.append((pa, pb, st, par, zs))
    scalar = [(rig.components[s.src[0]].outputs, s.src[1], rig.components[s.dst[0]].inputs,
               s.dst[1]) for s in rig.signals if not s.samples]
    sampled = [(rig.components[s.src[0]].samples, s.src[1],
                rig.components[s.dst[0]].input_samples, s.dst[1])
               for s in rig.signals if s.samples and rig.components[s.dst[0]] not in deferred]
    deferred_feeds = [(rig.components[s.src[0]].samples, s.src[1],
                       rig.components[s.dst[0]], s.dst[1], [])
                      for s in rig.signals if s.samples and rig.components[s.dst[0]] in deferred]
    steppers = [(comp.step, [(src, skey, dst, dkey) for src, skey, dst, dkey in sampled
                             if dst is comp.input_samples]) for comp in comps]

    # recording: one row of values per component (outputs) and per connected port (e, f)
    out_rec = [(f"{c.name}.", list(c.outputs), c.outputs.values, []) for c in comps]
    ports = [(f"{c.name}.{n}.", p) for c in comps for n, p in c.ports.items() if p.connected]
    port_rows: list[tuple[float, ...]] = []

    def snapshot() -> None:
        for _, _, values, rows in out_rec:
            rows.append(tuple(values()))
        port_rows.append(tuple([v for _, p in ports for v in (p.e, p.f)]))

    everyone = comps + deferred
    sample_chunks: dict[str, list[np.ndarray]] = {
        f"{c.name}.{k}": [] for c in everyone for k in c.sample_rate}
    sample_rate = {f"{c.name}.{k}": r for c in everyone for k, r in c.sample_rate.items()}

    why = compiled.plan(rig, comps, deferred) if engine != "python" else "python asked for"
    if engine == "compiled" and why is not None:
        raise ConfigError(f"the compiled loop does not cover this rig: {why}", key="engine")
    if why is None:
        signals, streams_out, wall, cpu = compiled.run_compiled(rig, comps, n_steps, h,
                                                                progress, duration, every)
        t0, c0 = time.perf_counter(), time.thread_time()
        for s in rig.signals:  # the deferred sinks' whole input, from the loop's streams
            if s.samples and rig.components[s.dst[0]] in deferred:
                comp = rig.components[s.dst[0]]
                comp.input_samples[s.dst[1]] = streams_out[f"{s.src[0]}.{s.src[1]}"]
        for comp in deferred:
            comp.step(0.0, duration)
            for key in comp.sample_rate:
                streams_out[f"{comp.name}.{key}"] = comp.samples[key]
        samples = {k: streams_out.get(k, np.empty(0)) for k in sample_chunks}
        return Result(rig, np.arange(0, n_steps + 1, every) * h, signals, samples,
                      sample_rate, wall + time.perf_counter() - t0,
                      {"steps": n_steps, "exchange_step": h, "engine": "compiled",
                       "record_every": every,
                       "cpu_time_s": cpu + time.thread_time() - c0})

    streams = [(sample_chunks[f"{c.name}.{k}"], c.samples, k) for c in comps
               for k in c.sample_rate]
    snapshot()
    t0, c0 = time.perf_counter(), time.thread_time()
    report_every = max(1, n_steps // 20)
    for k in range(n_steps):
        t = k * h
        for pa, pb, st, par, _ in feeds:
            pa.c, pb.c = line_arrive(st, par, k)
        for src, skey, dst, dkey in scalar:
            dst[dkey] = src[skey]
        for step, feeds_in in steppers:
            for src, skey, dst, dkey in feeds_in:
                dst[dkey] = src[skey]
            step(t, h)
        for src, skey, _, _, chunks in deferred_feeds:
            chunks.append(src[skey])
        for pa, pb, st, par, zs in feeds:
            line_push(st, par, k, pa.e, pa.f, pb.e, pb.f, zs)
        if (k + 1) % every == 0:
            snapshot()
        for chunks, comp_samples, key in streams:
            chunks.append(comp_samples[key])
        if progress is not None and (k + 1) % report_every == 0:
            progress((k + 1) * h, duration)
    for _, _, comp, dkey, chunks in deferred_feeds:
        comp.input_samples[dkey] = np.concatenate(chunks) if chunks else np.empty(0)
    for comp in deferred:
        comp.step(0.0, duration)
        for key in comp.sample_rate:
            sample_chunks[f"{comp.name}.{key}"].append(comp.samples[key])
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0

    signals: dict[str, np.ndarray] = {}
    for prefix, keys, _, rows in out_rec:
        try:
            table = np.array(rows, dtype=float).reshape(len(rows), len(keys))
        except ValueError:
            raise RuntimeError(f"{prefix[:-1]} changed its outputs during the run") from None
        signals.update({prefix + key: table[:, j] for j, key in enumerate(keys)})
    if ports:
        table = np.array(port_rows)
        for j, (prefix, _) in enumerate(ports):
            signals[prefix + "e"] = table[:, 2 * j]
            signals[prefix + "f"] = table[:, 2 * j + 1]
    samples = {k: (np.concatenate(v) if v else np.empty(0)) for k, v in sample_chunks.items()}
    return Result(rig, np.arange(0, n_steps + 1, every) * h, signals, samples, sample_rate,
                  wall, {"steps": n_steps, "exchange_step": h, "engine": "python",
                         "record_every": every, "python_because": why, "cpu_time_s": cpu})


def print_progress(t: float, total: float) -> None:
    """A progress callback for long command-line runs (to stderr)."""
    print(f"\r  simulated {t:7.2f} / {total:.2f} s", end="" if t < total else "\n",
          file=sys.stderr, flush=True)
