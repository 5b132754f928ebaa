"""A measured run in rig-signal terms, from a HYDAC export, a rosbag2, or a model run.

Signals are named as the rig names them (``cylinder/port_a``, ``valve/command``,
``cylinder/position``), in SI, pressures *absolute* (a gauge logger reading gets the standard
atmosphere added). Each signal keeps its own time base, because a bag's topics need not share
one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import BagError, ConfigError
from ..units import P_ATM

#: rig signal -> model signal it is compared with (``sensor:<component>`` = the transducer
#: reading the chamber, raw or decimated according to the measured rate)
DEFAULT_MODEL_SIGNALS = {
    "cylinder/port_a": "sensor:sensor",
    "cylinder/port_b": "cylinder.p_b",
    "cylinder/position": "cylinder.x",
    "valve/command": "command.u",
}


@dataclass
class Series:
    """One measured signal: time [s] and values [SI]."""

    t: np.ndarray
    values: np.ndarray
    unit: str

    @property
    def rate(self) -> float:
        """Median sample rate [Hz]."""
        if self.t.size < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))


@dataclass
class MeasuredRun:
    source: str
    signals: dict[str, Series]
    meta: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return max(float(s.t[-1]) for s in self.signals.values())

    def pressure_signals(self) -> list[str]:
        return [k for k, s in self.signals.items() if s.unit == "Pa"]

    def require(self, name: str) -> Series:
        if name not in self.signals:
            raise ConfigError(f"the measurement has no signal {name!r} (it has: "
                              f"{', '.join(sorted(self.signals))})", source=self.source)
        return self.signals[name]


def from_hydac(path: str | Path, map_path: str | Path | None = None) -> MeasuredRun:
    """Read a HYDAC logger export through a channel map (default: the reference rig's)."""
    from ..io.hydac import read_hydac

    return hydac_run(path, read_hydac(path), map_path)


def hydac_run(path: str | Path, meas, map_path: str | Path | None = None) -> MeasuredRun:
    """A read logger export (``io.hydac.read_hydac``) as rig signals, through a channel map:
    SI, gauge pressures made absolute."""
    from ..io.channel_map import load_channel_map, map_channels

    cmap = load_channel_map(map_path)
    signals: dict[str, Series] = {}
    for m in map_channels(cmap, meas):
        info = m.channel.info
        values = m.channel.values.astype(float)
        if info.is_pressure and info.is_gauge:
            values = values + P_ATM
        signals[m.signal] = Series(meas.time, values, info.si_unit)
    meta = {k: str(v) for k, v in meas.metadata.items()}
    return MeasuredRun(str(path), signals, meta, list(meas.repairs) + list(meas.notes))


def from_bag(path: str | Path) -> MeasuredRun:
    """Read a rosbag2: FluidPressure topics ``/<signal>/pressure`` and Float64 topics
    ``/<signal>`` become signals; time from the messages' stamps (the bag's log time for
    Float64, less the run's wall-clock origin ``hydrig.sim_time_origin_ns`` when the
    project's recorder wrote it: its log times are origin + sim time), relative to the
    earliest stamp in the bag."""
    from ..io.bagfile import bag_custom_data, bag_topics, read_bag, read_fluid_pressure

    path = Path(path)
    types = bag_topics(path)
    origin_ns = int(bag_custom_data(path).get("hydrig.sim_time_origin_ns", 0) or 0)
    fp = read_fluid_pressure(path)
    floats = [t for t, mt in types.items() if mt == "std_msgs/msg/Float64"]
    raw = read_bag(path, floats) if floats else {}
    starts = [float(t[0]) for t, _ in fp.values() if t.size]
    starts += [(m[0][0] - origin_ns) * 1e-9 for m in raw.values() if m]
    if not starts:
        raise BagError(f"{path}: no FluidPressure or Float64 messages (topics: "
                       f"{', '.join(f'{k} [{v}]' for k, v in types.items()) or 'none'})")
    t0 = min(starts)
    signals: dict[str, Series] = {}
    for topic, (t, p) in fp.items():
        name = topic.strip("/").removesuffix("/pressure")
        signals[name] = Series(t - t0, p, "Pa")
    for topic, msgs in raw.items():
        t = np.array([s - origin_ns for s, _ in msgs], dtype=float) * 1e-9 - t0
        v = np.array([m.data for _, m in msgs], dtype=float)
        name = topic.strip("/")
        unit = {"valve/command": "V", "cylinder/position": "m"}.get(name, "1")
        signals[name] = Series(t, v, unit)
    return MeasuredRun(str(path), signals)


def load_measured(path: str | Path, map_path: str | Path | None = None) -> MeasuredRun:
    """A HYDAC export (a file) or a rosbag2 (a directory with metadata.yaml, or .mcap)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError("no such measurement file or bag", source=str(path))
    if path.is_dir() or path.suffix in (".mcap", ".db3"):
        return from_bag(path)
    return from_hydac(path, map_path)
