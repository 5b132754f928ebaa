"""Shared builders for the HYDAC tests: a small synthetic recording with known SI values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hydraulic_sim_pkg.io.hydac_model import Dialect
from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac


def rig_channels(n: int, seed: int = 0) -> list[ChannelSpec]:
    """P1 (bar), temperature (°C), flow (l/min), stroke (mm), force (N, > 1000: grouping)."""
    rng = np.random.default_rng(seed)
    return [
        ChannelSpec("P1", "bar", rng.uniform(0.0, 600e5, n), logger_id="A"),
        ChannelSpec("Temp", "°C", rng.uniform(273.15, 373.15, n), logger_id="B"),
        ChannelSpec("Q", "l/min", rng.uniform(-1e-3, 1e-3, n)),
        ChannelSpec("s", "mm", rng.uniform(0.0, 0.5, n)),
        ChannelSpec("F", "kN", rng.uniform(-2e6, 2e6, n)),
    ]


def write_rig_file(path: Path, n: int = 200, dialect: Dialect | None = None, **kw) -> list:
    """Write a 10 kHz recording of :func:`rig_channels`; returns (time, channels)."""
    t = np.arange(n) * 1e-4
    chans = rig_channels(n)
    write_hydac(path, t, chans, dialect=dialect, **kw)
    return [t, chans]


def text_file(path: Path, text: str, encoding: str = "utf-8") -> Path:
    path.write_bytes(text.encode(encoding))
    return path


GOOD = (
    "Device;HMG 4000\n"
    "Serial number;12345678\n"
    "Measurement;run 7\n"
    "Start;24.05.2024 14:03:12\n"
    "Sampling period;0,1 ms\n"
    "Comment;hand-written test file\n"
    "\n"
    "Time [s];A: P1 [bar];Temp [°C]\n"
    "0,0000;12,5;40,0\n"
    "0,0001;13,5;40,1\n"
    "0,0002;14,5;40,2\n"
    "0,0003;15,5;40,3\n"
    "0,0004;16,5;40,4\n"
    "0,0005;17,5;40,5\n"
)
