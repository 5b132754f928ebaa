"""Which test run would tell two look-alike effects apart?

For each pair of candidates that the measured run cannot tell apart
(:mod:`analysis.identifiability`), each at the values fitted to that run, a small set of
test runs that the rig can do is simulated with each effect: the same rig and instruments,
another valve command profile (``RUNS``: a slower extension, a longer hold at full pressure,
a partial stroke held with the valve closed, retraction at full speed, a throttled
retraction with chamber A holding the load pressure, speed steps). The *separation* of a
run is how far apart the two models' readings are, in the measured run's noise floors
(RMS over the measured signals of RMS(model_a - model_b) / noise floor, as the comparison's
error combines them); the run that separates them most is recommended, with its config
written beside the diagnosis so that it can be run on the rig (the command profile is all
that changes).

Times are in units of ``T``, the reference run's extension time in the model (command on
to full stroke), so that the runs fit another rig's speed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, SimulationError
from ..sim.runner import run
from .compare import _component

#: name -> (what it does, segments (duration in T or s, command V)); durations "T" scale
RUNS: dict[str, tuple[str, list[tuple[float, str, float]]]] = {
    "slow_extension": ("extend at 3 V (slower), hold, retract at -4 V",
                       [(1.5, "T", 3.0), (1.0, "s", 0.0), (1.2, "T", -4.0)]),
    "long_hold": ("extend at 10 V and hold 3 s against the relief valve, retract at -4 V",
                  [(1.0, "T", 10.0), (3.0, "s", 10.0), (0.4, "s", 0.0), (1.2, "T", -4.0)]),
    "partial_stroke_hold": ("extend half the stroke, close the valve for 3 s (trapped "
                            "pressure), extend to the end, retract at -4 V",
                            [(0.5, "T", 10.0), (3.0, "s", 0.0), (0.7, "T", 10.0),
                             (0.5, "s", 0.0), (1.2, "T", -4.0)]),
    "fast_retraction": ("extend at 10 V, retract at -10 V (full speed)",
                        [(1.1, "T", 10.0), (1.0, "s", 0.0), (1.2, "T", -10.0)]),
    "throttled_retraction": ("extend at 10 V, retract throttled at -2 V (meter-out: chamber "
                             "A holds the load pressure)",
                             [(1.1, "T", 10.0), (1.0, "s", 0.0), (2.0, "T", -2.0)]),
    "speed_steps": ("extend at 3, 6 and 10 V in turn, hold, retract at -4 V",
                    [(0.4, "T", 3.0), (0.4, "T", 6.0), (0.6, "T", 10.0), (1.0, "s", 0.0),
                     (1.2, "T", -4.0)]),
}


@dataclass
class AdviseOptions:
    runs: tuple[str, ...] | None = None  # default: all of RUNS
    tail: float = 0.5  # s after the last segment
    enough: float = 10.0  # noise floors: a separation this large is called clear


def extension_time(ev) -> float:
    """The reference run's extension time in the model [s] (command on to full stroke)."""
    res = ev.result
    u = next((res.signals[k] for k in res.signals if k.endswith(".u")), None)
    cyl = next((n for n, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if u is None or cyl is None:
        return 4.0
    on = np.flatnonzero(u > 1e-6)
    x = res.signals[f"{cyl}.x"]
    end = np.flatnonzero(x >= res.rig.components[cyl].p.stroke - 1e-3)
    if not on.size or not end.size or end[0] <= on[0]:
        return 4.0
    return float(res.t[end[0]] - res.t[on[0]])


def run_config(cfg, name: str, t_ext: float, t_on: float, tail: float):
    """``cfg`` with the command profile of test run ``name`` (starting at ``t_on``)."""
    _, segments = RUNS[name]
    times, values = [0.0], [0.0]
    t = t_on
    for dur, unit, volts in segments:
        times.append(round(t, 3))
        values.append(volts)
        t += dur * t_ext if unit == "T" else dur
    times.append(round(t, 3))
    values.append(0.0)
    new = cfg.copy()
    comps = new.raw["components"]
    cmd = _component(new, "command")
    if cmd is None:
        raise ConfigError("advice needs a command component in the rig", source=cfg.source)
    comps[cmd] = {"type": "command", "profile": "sequence", "times": times, "values": values}
    h = float(new.get("exchange_step", 1e-3))
    new.raw["duration"] = round((t + tail) / h) * h
    return new


def _start(cfg) -> float:
    """When the reference profile switches the valve on (the test runs start there too)."""
    cmd = cfg.raw["components"].get(_component(cfg, "command") or "", {})
    if cmd.get("profile") == "sequence":
        on = [float(t) for t, v in zip(cmd.get("times", []), cmd.get("values", []),
                                        strict=False) if abs(float(v)) > 1e-6]
        return on[0] if on else 1.0
    return float(cmd.get("start", 1.0))


def _readings(target, res, duration: float) -> dict[str, np.ndarray]:
    """The model's readings of the measured signals on a grid over ``duration``."""
    grid = np.arange(0.0, duration, 1.0 / target.options.rate)
    return dataclasses.replace(target, grid=grid).model_on_grid(res)


def _ideal_sensor(cfg):
    new = cfg.copy()
    sensor = _component(new, "pressure_transducer")
    if sensor is not None:
        comps = new.raw["components"]
        comps[sensor] = {**comps[sensor], "noise_std": 0.0, "bits": 24}
    return new


def separation(target, a: dict[str, np.ndarray], b: dict[str, np.ndarray],
               skip: float) -> float:
    """Combined RMS difference of two sets of readings [noise floors]."""
    vals = []
    for n in target.names:
        sel = np.isfinite(a[n]) & np.isfinite(b[n])
        sel[: int(skip * target.options.rate)] = False
        d = a[n][sel] - b[n][sel]
        vals.append(float(np.sqrt(np.mean(d * d))) / target.noise[n] if d.size else 0.0)
    return float(np.sqrt(np.mean(np.square(vals))))


def advise_pair(comparison, pair: dict[str, Any], out_dir: str | Path | None = None,
                options: AdviseOptions | None = None) -> dict[str, Any]:
    """Simulate every test run with each effect of ``pair`` (an identifiability pair:
    ``pair``, ``params``, ``distance``); the best one, with its config written to
    ``out_dir``."""
    opt = options or AdviseOptions()
    target = comparison.evaluation.target
    cfg = target.config
    t_ext = extension_time(comparison.evaluation)
    t_on = _start(cfg)
    (ea, eb), (va, vb) = pair["pair"], pair["params"]
    rows = []
    for name in opt.runs or tuple(RUNS):
        rc = _ideal_sensor(run_config(cfg, name, t_ext, t_on, opt.tail))
        try:
            ra = run(rc.with_effect(ea, True, **va))
            rb = run(rc.with_effect(eb, True, **vb))
        except (SimulationError, ConfigError) as exc:
            rows.append({"run": name, "what": RUNS[name][0], "separation": None,
                         "note": f"not simulated: {exc}"})
            continue
        dur = float(rc.raw["duration"])
        a, b = _readings(target, ra, dur), _readings(target, rb, dur)
        rows.append({"run": name, "what": RUNS[name][0], "duration_s": round(dur, 3),
                     "separation": round(separation(target, a, b, target.options.skip_start),
                                         3),
                     "traces": {"t": _readings_grid(target, dur), "a": a, "b": b}})
    ok = [r for r in rows if r.get("separation") is not None]
    best = max(ok, key=lambda r: r["separation"]) if ok else None
    out = {"pair": [ea, eb], "params": [va, vb],
           "separation_on_this_run": pair["distance"], "extension_time_s": round(t_ext, 3),
           "runs": [{k: v for k, v in r.items() if k != "traces"} for r in rows]}
    if best is not None:
        out["recommended"] = best["run"]
        out["separation"] = best["separation"]
        out["text"] = (f"to tell {ea} from {eb}: run '{best['run']}' ({best['what']}); the two "
                       f"fitted models then differ by {best['separation']:.3g} noise floors "
                       f"(on this run: {pair['distance']:.3g})"
                       + ("" if best["separation"] >= opt.enough else
                          f"; less than {opt.enough:g}: a longer or repeated run helps"))
        if out_dir is not None:
            path = Path(out_dir) / f"advice-{ea}-vs-{eb}.yaml"
            path.parent.mkdir(parents=True, exist_ok=True)
            rc = run_config(cfg, best["run"], t_ext, t_on, opt.tail)
            rc.raw["notes"] = [*(rc.raw.get("notes") or []), f"test run '{best['run']}' "
                               f"advised by hydrig diagnose --advise to tell {ea} from {eb} "
                               f"({best['what']})"]
            rc.dump(path)
            out["config"] = str(path)
        out["_traces"] = best["traces"]
    return out


def _readings_grid(target, duration: float) -> np.ndarray:
    return np.arange(0.0, duration, 1.0 / target.options.rate)


def advise(comparison, ident, out_dir: str | Path | None = None,
           options: AdviseOptions | None = None, max_pairs: int = 3) -> list[dict[str, Any]]:
    """Advice for each look-alike pair of ``ident`` (closest first, at most ``max_pairs``)."""
    return [advise_pair(comparison, p, out_dir, options)
            for p in ident.indistinguishable[:max_pairs]]
