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


def from_bag(path: str | Path, model_signals: dict[str, str] | None = None,
             map_path: str | Path | None = None) -> MeasuredRun:
    """Read a rosbag2: FluidPressure topics ``/<signal>/pressure`` and Float64 topics
    ``/<signal>`` become signals; time from the messages' stamps (the bag's log time for
    Float64, less the run's wall-clock origin ``hydrig.sim_time_origin_ns`` when the
    project's recorder wrote it: its log times are origin + sim time), relative to the
    earliest stamp in the bag.

    ``model_signals`` (rig signal -> model output ``component.output``, a config's
    ``measured_signals``) reads a bag the node graph recorded of a rig without the topic
    contract's sensor topics (the seed 004 testbed): a rig signal the bag lacks is taken
    from entry ``output`` of the component's ``/<component>/ports`` JointState (stamped in
    sim time), and the Float64 topics that are no rig signal of it (the graph's scalar
    inputs, ``/<component>/<input>``) are left out, with a note.

    A FluidPressure topic that the channel map's ``topics`` column (``map_path``, default
    the reference rig's) lists for a rig signal the bag has no topic of is that signal, with
    a note: the graph's transducer, ``/sensor/pressure``, is ``cylinder/port_a`` (as
    ``hydrig compare --model`` reads it). A rig signal of that column the bag has nothing
    of is named in a note (it is not compared)."""
    from ..io.bagfile import bag_custom_data, bag_topics, read_bag, read_fluid_pressure

    path = Path(path)
    types = bag_topics(path)
    origin_ns = int(bag_custom_data(path).get("hydrig.sim_time_origin_ns", 0) or 0)
    fp_notes: list[str] = []
    fp = read_fluid_pressure(path)
    for topic, (t, p) in list(fp.items()):
        if origin_ns and t.size and t[0] > 0.5e-9 * origin_ns:
            # a driver's wall-clock stamps (the graph's own are sim time): on the sim-time
            # base of the run, as the recorder and the monitor map them
            fp[topic] = (t - 1e-9 * origin_ns, p)
            fp_notes.append(f"{topic}: wall-clock stamps, less the run's start (sim time)")
    floats = [t for t, mt in types.items() if mt == "std_msgs/msg/Float64"]
    notes: list[str] = fp_notes
    if model_signals is not None:
        left = [t for t in floats if t.strip("/") not in model_signals]
        floats = [t for t in floats if t not in left]
        if left:
            notes.append(f"left out {len(left)} Float64 topic(s) that are no rig signal of "
                         f"the config: {', '.join(sorted(left))}")
    raw = read_bag(path, floats) if floats else {}
    have = {t.strip("/").removesuffix("/pressure") for t in fp} | {
        t.strip("/") for t in raw}
    joints: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, out in (model_signals or {}).items():
        comp, _, entry = out.partition(".")
        topic = f"/{comp}/ports"
        if name in have or not entry or types.get(topic) != "sensor_msgs/msg/JointState":
            continue
        msgs = [m for _, m in read_bag(path, [topic])[topic]]
        if not msgs or entry not in list(msgs[0].name):
            continue
        i = list(msgs[0].name).index(entry)
        t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])
        joints[name] = (t, np.array([m.position[i] for m in msgs], dtype=float))
        notes.append(f"{name}: entry {entry} of {topic} (the graph's own output)")
    starts = [float(t[0]) for t, _ in fp.values() if t.size]
    starts += [(m[0][0] - origin_ns) * 1e-9 for m in raw.values() if m]
    # a JointState's first stamp is the end of the first step: the run began a step before
    starts += [float(t[0]) - (float(t[1] - t[0]) if t.size > 1 else 0.0)
               for t, _ in joints.values() if t.size]
    if not starts:
        raise BagError(f"{path}: no FluidPressure or Float64 messages (topics: "
                       f"{', '.join(f'{k} [{v}]' for k, v in types.items()) or 'none'})")
    t0 = min(starts)
    signals: dict[str, Series] = {}
    from ..io.channel_map import load_channel_map

    listed = load_channel_map(map_path).topics
    alias = _pressure_aliases(fp, have, listed)
    for topic, (t, p) in fp.items():
        name = topic.strip("/").removesuffix("/pressure")
        if topic in alias:
            name = alias[topic]
            notes.append(f"{name}: {topic} (the channel map's topics)")
        signals[name] = Series(t - t0, p, "Pa")
    for topic, msgs in raw.items():
        t = np.array([s - origin_ns for s, _ in msgs], dtype=float) * 1e-9 - t0
        v = np.array([m.data for _, m in msgs], dtype=float)
        name = topic.strip("/")
        unit = {"valve/command": "V", "cylinder/position": "m"}.get(name, "1")
        signals[name] = Series(t, v, unit)
    for name, (t, v) in joints.items():
        unit = ("V" if name == "valve/command" else "m" if name.endswith("position") else
                "Pa" if name.endswith("pressure") or "/port_" in name else "1")
        signals[name] = Series(t - t0, v, unit)
    for name, topics in listed.items():  # (a driver that never published, a topic renamed)
        if name not in signals:
            notes.append(f"{name}: not in the bag (no topic "
                         f"{', '.join('/' + t.partition(':')[0] for t in topics)}): not "
                         "compared")
    return MeasuredRun(str(path), signals, notes=notes)


def _pressure_aliases(fp: dict, have: set[str], listed: dict[str, tuple[str, ...]]
                      ) -> dict[str, str]:
    """FluidPressure topic -> the rig signal the channel map's ``topics`` column
    (``listed``) gives it (its first listed topic in the bag), for the signals the bag has
    no topic of."""
    out: dict[str, str] = {}
    for signal, topics in listed.items():
        if signal in have:
            continue
        found = next((f"/{t}" for t in topics if f"/{t}" in fp and f"/{t}" not in out), None)
        if found is not None and found.strip("/").removesuffix("/pressure") != signal:
            out[found] = signal
    return out


def load_measured(path: str | Path, map_path: str | Path | None = None,
                  model_signals: dict[str, str] | None = None) -> MeasuredRun:
    """A HYDAC export (a file) or a rosbag2 (a directory with metadata.yaml, or .mcap;
    ``model_signals``: :func:`from_bag`)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError("no such measurement file or bag", source=str(path))
    if path.is_dir() or path.suffix in (".mcap", ".db3"):
        return from_bag(path, model_signals, map_path)
    return from_hydac(path, map_path)
