"""A logger as a real rig has one: sampling, transducer noise, ADC quantisation, an export.

Channels (a HYDAC HMG 4000-like recorder, 10 kHz):

- ``A: P1 [bar]``: cylinder inlet (A side), HDA 4748-H-0600-like transducer: the truth's
  continuous sensor state (0.5 ms first-order response, plus any hidden ``sensor_lag``),
  then the hidden ``sensor_gain``/``sensor_offset``, white noise, and a 12-bit ADC over
  -1 ... 600 bar gauge (LSB 0.147 bar);
- ``B: P2 [bar]``: B side, the same transducer type (own noise; sensor effects act on P1,
  as the library's do);
- ``C: s [mm]``: rod position, 0.02 mm noise, 0.01 mm resolution;
- ``D: U [V]``: the valve command. Clean: the command itself. ``analog_command=True``: the
  command read back through an analogue input: gain +0.05 % (10 V reads 10.005 V), 2 mV
  noise, 12 bit over +-10.24 V.

The logger starts ``offset`` s after the truth's t = 0, off any 1 ms grid; its samples are
the truth's states interpolated linearly (the truth's step is 2e-5 s, five per sample).

The export is this module's own tab-separated layout (decimal comma, German-style header
block as HMGWIN writes it), which ``hydraulic_sim_pkg.io.hydac`` detects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from . import parts as P
from .hidden import reading_transform

SYNTHETIC = "SYNTHETIC DATA made by tests/truthgen (an independent truth generator), " \
    "not a measurement"

_ADC_P = (-1.0e5, 600.0e5, 12)  # Pa gauge range and bits of the pressure inputs
_ADC_U = (-10.24, 10.24, 12)  # V range and bits of the analogue command input


@dataclass
class Recording:
    """What the logger wrote: time from its start [s], and channels in file units."""

    t: np.ndarray
    channels: dict[str, tuple[str, str, np.ndarray]]  # label -> (letter, unit, values)
    offset: float
    meta: dict[str, Any] = field(default_factory=dict)


def quantise(y: np.ndarray, lo: float, hi: float, bits: int) -> np.ndarray:
    lsb = (hi - lo) / (2**bits - 1)
    return lo + lsb * np.round((np.clip(y, lo, hi) - lo) / lsb)


def record(trace, *, seed: int, offset: float, rate: float = 1.0e4,
           pressure_noise: float | None = None, position_noise: float = 2.0e-5,
           analog_command: bool = False) -> Recording:
    """Sample ``trace`` (a :class:`tests.truthgen.Trace`) like the logger described above."""
    rng = np.random.default_rng([seed, 7919])
    t_end = trace.t[-1]
    n = int(np.floor((t_end - offset) * rate + 1e-9)) + 1
    t_log = np.arange(n) / rate
    t_abs = offset + t_log
    sigma = trace.spec.sensor_noise if pressure_noise is None else pressure_noise
    y = trace.y
    lag = trace.k[P.K_TAU_LAG] > 0.0
    p1 = np.interp(t_abs, trace.t, y[:, P.Y_S3] if lag else y[:, P.Y_S1])
    gain, off = reading_transform(trace.hidden)
    p1 = (1.0 + gain) * p1 + off
    p2 = np.interp(t_abs, trace.t, y[:, P.Y_S2])
    lo, hi, bits = _ADC_P
    p1 = quantise(p1 + rng.normal(0.0, sigma, n), lo, hi, bits)
    p2 = quantise(p2 + rng.normal(0.0, sigma, n), lo, hi, bits)
    x = np.interp(t_abs, trace.t, y[:, P.Y_X])
    x = np.round((x + rng.normal(0.0, position_noise, n)) / 1e-5) * 1e-5
    idx = np.searchsorted(trace.command_times, t_abs, side="right") - 1
    u = np.where(idx >= 0, trace.command_values[np.maximum(idx, 0)], 0.0)
    if analog_command:
        lo_u, hi_u, bits_u = _ADC_U
        u = quantise(u * 1.0005 + rng.normal(0.0, 2e-3, n), lo_u, hi_u, bits_u)
    channels = {
        "P1": ("A", "bar", p1 / 1e5),
        "P2": ("B", "bar", p2 / 1e5),
        "s": ("C", "mm", x * 1e3),
        "U": ("D", "V", u),
    }
    meta = {"truth": trace.truth, "hidden": trace.hidden, "seed": seed, "offset_s": offset,
            "rate_hz": rate, "analog_command": analog_command, "step_s": trace.dt}
    return Recording(t_log, channels, offset, meta)


def _num(values: np.ndarray, decimals: int) -> list[str]:
    return [s.replace(".", ",") for s in np.char.mod(f"%.{decimals}f", values)]


def write_export(rec: Recording, path: str | Path, name: str = "truthgen") -> Path:
    """Write ``rec`` as a tab-separated logger export with a header block."""
    path = Path(path)
    start = datetime(2026, 12, 14, 9, 30, 0) + timedelta(seconds=rec.offset)
    period_ms = 1e3 * float(np.median(np.diff(rec.t))) if rec.t.size > 1 else 0.1
    hidden = ", ".join(f"{k} {v}" for k, v in rec.meta.get("hidden", {}).items()) or "nothing"
    header = [
        "Device\tHMG 4000 (emulated by tests/truthgen)",
        f"Measurement\t{name}",
        f"Start\t{start.strftime('%d.%m.%Y %H:%M:%S')},{start.microsecond // 1000:03d}",
        "Date format\tDD.MM.YYYY",
        f"Sampling period\t{period_ms:g} ms".replace(".", ","),
        f"Comment\t{SYNTHETIC}; truth {rec.meta.get('truth')}; hidden {hidden}",
        "",
    ]
    cols = ["Time [s]"] + [f"{letter}: {label} [{unit}]"
                           for label, (letter, unit, _) in rec.channels.items()]
    decimals = {"bar": 3, "mm": 3, "V": 4}
    columns = [_num(rec.t, 4)] + [_num(vals, decimals.get(unit, 5))
                                  for _, (_, unit, vals) in rec.channels.items()]
    with open(path, "w", encoding="utf-8", newline="\r\n") as fh:
        fh.write("\n".join(header) + "\n")
        fh.write("\t".join(cols) + "\n")
        fh.write("\n".join("\t".join(row) for row in zip(*columns, strict=True)) + "\n")
    return path


CHANNEL_MAP = """# channel map for a tests/truthgen export (logger channel -> rig signal)
channels:
  P1: cylinder/port_a
  P2: cylinder/port_b
  s: cylinder/position
  U: valve/command
"""


def write_map(path: str | Path, channels: tuple[str, ...] = ("P1", "P2", "s", "U")) -> Path:
    """The channel map the project's compare needs (``channels``: which to map)."""
    lines = [ln for ln in CHANNEL_MAP.splitlines()
             if not ln.startswith("  ") or ln.split(":")[0].strip() in channels]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)
