"""Synthetic measurements with a hidden effect: what the tests and the shipped example use.

The project's own simulation, with one effect switched on that the user's model lacks, run
through the transducer with noise and 12-bit quantisation, recorded by a "logger" that starts
``offset`` seconds after the simulation's t = 0 (so the time axes disagree), written as a
HYDAC export and as a rosbag2. Every file says in its header that it is synthetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..sim.config import RigConfig
from ..sim.runner import Result, run
from ..units import P_ATM
from .measurement import MeasuredRun, Series


@dataclass
class Synthetic:
    measured: MeasuredRun
    result: Result
    hidden: dict[str, dict[str, Any]]
    offset: float


def hide(cfg: RigConfig, hidden: dict[str, dict[str, Any]], *, noise: float | None = None,
         seed: int = 0) -> RigConfig:
    """``cfg`` with the ``hidden`` effects enabled and the transducer's noise seeded."""
    new = cfg.copy()
    for name, params in hidden.items():
        new = new.with_effect(name, True, **params)
    for entry in new.raw["components"].values():
        if entry.get("type") == "pressure_transducer":
            entry["seed"] = seed
            if noise is not None:
                entry["noise_std"] = noise
    return new


def measure(cfg: RigConfig, hidden: dict[str, dict[str, Any]], *, offset: float = 0.2,
            noise: float | None = None, seed: int = 0, channels: tuple[str, ...] = (
                "cylinder/port_a", "valve/command"), position_noise: float = 2e-5,
            ) -> Synthetic:
    """Simulate with ``hidden`` and sample like a 10 kHz logger started at ``offset`` s.

    ``channels``: which rig signals the logger records: ``cylinder/port_a`` (the transducer,
    10 kHz, quantised), ``cylinder/port_b`` (a second transducer of the same model, for
    richer test data: the chamber pressure plus the same noise), ``cylinder/position``,
    ``valve/command``.
    """
    h = float(cfg.get("exchange_step", 1e-3))
    # The logger's start is put on the model's exchange grid. Off the grid, the replayed model
    # samples the same fast transients (valve switching, line waves of 1-2 ms) at another
    # phase of its 1 ms grid, and that discretisation difference (up to ~0.5 bar in the
    # transients) is 25-100 noise floors of a 0.05 bar transducer: it would be reported as
    # model error, which it is, but not the error these datasets are made to test.
    offset = round(offset / h) * h
    res = run(hide(cfg, hidden, noise=noise, seed=seed))
    sensor = next(n for n, c in res.rig.components.items() if c.kind == "sensor")
    t_raw = res.sample_time(f"{sensor}.raw")
    keep = t_raw >= offset
    t = t_raw[keep] - offset
    rng = np.random.default_rng(seed + 1000)
    signals: dict[str, Series] = {}
    comp = res.rig.components[sensor]
    for name in channels:
        if name == "cylinder/port_a":
            signals[name] = Series(t, res.samples[f"{sensor}.raw"][keep], "Pa")
        elif name == "cylinder/port_b":
            pb = res.samples["cylinder.p_b"][keep] + rng.normal(0, comp.p.noise_std, t.size)
            lsb = comp.lsb
            pb = P_ATM + lsb * np.round((pb - P_ATM) / lsb)
            signals[name] = Series(t, pb, "Pa")
        elif name == "cylinder/position":
            x = np.interp(t_raw[keep], res.t, res.signals["cylinder.x"])
            signals[name] = Series(t, x + rng.normal(0, position_noise, t.size), "m")
        elif name == "valve/command":
            u = res.signals["command.u"]
            # the valve's input during [t_k, t_k+1) is u[k]: what a logger samples then
            # (in integer steps: the float time grid k*h need not round like the samples)
            idx = np.clip(np.floor(t_raw[keep] / h + 1e-6).astype(int), 0, u.size - 1)
            signals[name] = Series(t, u[idx], "V")
        else:
            raise KeyError(f"unknown channel {name}")
    meta = {"Comment": "SYNTHETIC DATA made by hydraulic_sim_pkg (not a measurement): "
            f"hidden {', '.join(hidden) or 'nothing'}", "Device": "HMG 4000 (emulated)"}
    return Synthetic(MeasuredRun(f"<synthetic: {', '.join(hidden) or 'none'}>", signals, meta),
                     res, hidden, offset)


_LOGGER_CHANNELS = {  # rig signal -> (logger letter, name, unit)
    "cylinder/port_a": ("A", "P1", "bar"),
    "cylinder/port_b": ("B", "P2", "bar"),
    "cylinder/position": ("C", "s", "mm"),
    "valve/command": ("D", "U", "V"),
}


def write_hydac_file(syn: Synthetic, path: str | Path, dialect=None) -> Path:
    """Write the synthetic run as a HYDAC export (gauge bar, as an HSI sensor reads)."""
    from ..io.hydac_writer import ChannelSpec, write_hydac

    specs = []
    t = None
    for name, series in syn.measured.signals.items():
        letter, label, unit = _LOGGER_CHANNELS[name]
        values = series.values - P_ATM if series.unit == "Pa" else series.values
        specs.append(ChannelSpec(label, unit, values, logger_id=letter))
        t = series.t
    path = Path(path)
    write_hydac(path, t, specs, dialect=dialect, synthetic=True, time_decimals=4,
                metadata=syn.measured.meta)
    return path


def write_map(path: str | Path, signals) -> Path:
    """The channel map for a file written by :func:`write_hydac_file`."""
    lines = ["# channel map for the synthetic example (logger channel -> rig signal)",
             "channels:"]
    for name in signals:
        lines.append(f"  {_LOGGER_CHANNELS[name][1]}: {name}")
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def write_bag(syn: Synthetic, path: str | Path) -> Path:
    """The run as the ROS graph would record it: FluidPressure at the transducer's output
    rate on ``/cylinder/port_a/pressure``, the command on ``/valve/command``, and the rod's
    position on ``/cylinder/position`` as the logger took it (with its noise: a noiseless
    channel has no noise floor, 1e-16 m, and a model's round-off against it counts as
    millions of noise floors)."""
    from ..io.bagfile import BagWriter, float64_cdr, fluid_pressure_cdr

    res = syn.result
    sensor = next(n for n, c in res.rig.components.items() if c.kind == "sensor")
    t_out = res.sample_time(f"{sensor}.out")
    keep = t_out >= syn.offset
    base_ns = 1_700_000_000 * 10**9
    stamps = base_ns + np.round((t_out[keep] - syn.offset) * 1e9).astype(np.int64)
    p = res.samples[f"{sensor}.out"][keep]
    tc = res.t
    kc = tc >= syn.offset
    stamps_c = base_ns + np.round((tc[kc] - syn.offset) * 1e9).astype(np.int64)
    scalars = {"/valve/command": res.signals["command.u"]}
    if "cylinder/position" in syn.measured.signals:
        logged = syn.measured.signals["cylinder/position"]
        scalars["/cylinder/position"] = np.interp(tc - syn.offset, logged.t, logged.values)
    path = Path(path)
    with BagWriter(path) as bag:
        bag.add_connection("/cylinder/port_a/pressure", "sensor_msgs/msg/FluidPressure")
        for topic in scalars:
            bag.add_connection(topic, "std_msgs/msg/Float64")
        for s, raw in zip(stamps.tolist(), fluid_pressure_cdr(stamps, p, "cylinder/port_a"),
                          strict=True):
            bag.write_raw("/cylinder/port_a/pressure", s, raw)
        for topic, values in scalars.items():
            for s, raw in zip(stamps_c.tolist(), float64_cdr(values[kc]), strict=True):
                bag.write_raw(topic, s, raw)
    return path
