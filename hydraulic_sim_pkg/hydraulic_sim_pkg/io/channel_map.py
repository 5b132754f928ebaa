"""Map HYDAC logger channels to rig signals, from a small YAML file.

The file (see ``config/hydac_default_map.yaml``, the reference rig's map)::

    channels:                       # logger channel (label, user name or letter) -> signal
      P1: cylinder/port_a
      T: tank/temperature
    first_pressure: cylinder/port_a # optional: used when no listed channel is in the file
    topics:                         # optional: rig signal -> bag topic(s) of the model's run
      cylinder/port_a: [sensor/samples/raw, sensor/pressure]
      valve/command: [command/ports:u, valve/command]

``topics`` is the topic column: where ``hydrig compare --model BAG`` finds each rig signal in
a bag the node graph recorded. A topic is written relative (as in the topic contract,
``hydraulic_msgs_py``) and matches the bag's ``/<topic>`` or, for a namespaced rig, one
``/<ns>/<topic>``; ``TOPIC:NAME`` reads entry ``NAME`` of a ``JointState`` topic (a scalar
output such as ``x``, or a port's effort ``A.e``). A list gives alternatives, first found
first. A map without ``topics`` takes the default map's.

A listed channel that the file lacks is a :class:`ConfigError` naming the map and the key,
unless no listed channel is present and ``first_pressure`` is set: then the file's first
pressure channel is mapped to it. Every other mistake in the map (not a mapping, an unknown
key, a signal that is not a topic-safe name, two channels on one signal) is a
:class:`ConfigError` naming the file and the key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import yaml

from ..errors import ConfigError
from .hydac_model import Channel, Measurement

__all__ = ["ChannelMap", "MappedChannel", "default_map_path", "load_channel_map", "map_channels"]

_SIGNAL: Final = re.compile(r"^[a-z][a-z0-9_]*(?:/[a-z][a-z0-9_]*)*$")
_TOP_KEYS: Final = frozenset({"channels", "first_pressure", "topics"})
_TOPIC: Final = re.compile(
    r"^/?[A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z][A-Za-z0-9_]*)*(?::[A-Za-z0-9_.]+)?$"
)


@dataclass(frozen=True)
class ChannelMap:
    """Logger channel key -> rig signal, and the signal of the first pressure channel."""

    channels: dict[str, str] = field(default_factory=dict)
    first_pressure: str | None = None
    source: str = "<built-in>"
    topics: dict[str, tuple[str, ...]] = field(default_factory=dict)  # signal -> topic[:name]


@dataclass(frozen=True)
class MappedChannel:
    """A measured channel and the rig signal it feeds."""

    channel: Channel
    signal: str


def default_map_path() -> Path:
    """The reference rig's map: in the source tree, else in the installed share directory."""
    here = Path(__file__).resolve().parents[2] / "config" / "hydac_default_map.yaml"
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory("hydraulic_sim_pkg"))
        return share / "config" / "hydac_default_map.yaml"
    except Exception:  # not installed through ament: report the source-tree path
        return here


def _signal(value: object, source: str, key: str) -> str:
    if not isinstance(value, str) or not _SIGNAL.match(value):
        raise ConfigError(
            f"signal {value!r} is not a rig signal name (expected lower-case words joined "
            "by '/', e.g. 'cylinder/port_a')",
            source=source,
            key=key,
        )
    return value


def load_channel_map(path: str | Path | None = None) -> ChannelMap:
    """Load and check a channel map (``None``: the reference rig's default map)."""
    file = Path(path) if path is not None else default_map_path()
    source = str(file)
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read channel map: {exc.strerror}", source=source) from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {exc}", source=source) from exc
    if not isinstance(data, dict):
        raise ConfigError(
            "expected a mapping with 'channels' (logger channel -> signal)", source=source
        )
    for key in data:
        if key not in _TOP_KEYS:
            raise ConfigError(
                f"unknown key (expected {', '.join(sorted(_TOP_KEYS))})",
                source=source,
                key=str(key),
            )
    raw = data.get("channels", {}) or {}
    if not isinstance(raw, dict):
        raise ConfigError(
            "expected a mapping logger channel -> signal", source=source, key="channels"
        )
    channels: dict[str, str] = {}
    targets: dict[str, str] = {}
    for key, value in raw.items():
        name = f"channels.{key}"
        if not isinstance(key, str | int) or not str(key).strip():
            raise ConfigError("empty logger channel name", source=source, key=name)
        signal = _signal(value, source, name)
        if signal in targets:
            raise ConfigError(
                f"signal {signal!r} is already fed by channel {targets[signal]!r}",
                source=source,
                key=name,
            )
        targets[signal] = str(key)
        channels[str(key)] = signal
    first = data.get("first_pressure")
    if first is not None:
        first = _signal(first, source, "first_pressure")
    if not channels and first is None:
        raise ConfigError("maps no channel (give 'channels' or 'first_pressure')", source=source)
    return ChannelMap(channels=channels, first_pressure=first, source=source,
                      topics=_topics(data.get("topics"), source))


def _topics(raw: object, source: str) -> dict[str, tuple[str, ...]]:
    """The ``topics`` column: rig signal -> bag topics (``topic`` or ``topic:entry``)."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError("expected a mapping rig signal -> bag topic(s)", source=source,
                          key="topics")
    out: dict[str, tuple[str, ...]] = {}
    for key, value in raw.items():
        name = f"topics.{key}"
        signal = _signal(key, source, name)
        items = value if isinstance(value, list) else [value]
        if not items or not all(isinstance(v, str) and _TOPIC.match(v) for v in items):
            raise ConfigError(
                f"{value!r}: expected a topic or a list of topics such as 'sensor/pressure' "
                "or 'cylinder/ports:x' (JointState entry x)",
                source=source,
                key=name,
            )
        out[signal] = tuple(v.lstrip("/") for v in items)
    return out


def map_channels(cmap: ChannelMap, measurement: Measurement) -> list[MappedChannel]:
    """The measured channels that ``cmap`` maps, each with its signal (map order)."""
    found: list[MappedChannel] = []
    missing: list[str] = []
    for key, signal in cmap.channels.items():
        try:
            found.append(MappedChannel(measurement.channel(key), signal))
        except KeyError:
            missing.append(key)
    labels = ", ".join(ch.info.label for ch in measurement.channels)
    if not found and cmap.first_pressure is not None:
        pressure = next((ch for ch in measurement.channels if ch.info.is_pressure), None)
        if pressure is None:
            raise ConfigError(
                f"{measurement.path} has no pressure channel for 'first_pressure' "
                f"(channels: {labels})",
                source=cmap.source,
                key="first_pressure",
            )
        return [MappedChannel(pressure, cmap.first_pressure)]
    if missing:
        raise ConfigError(
            f"channel not in {measurement.path} (channels: {labels})",
            source=cmap.source,
            key=f"channels.{missing[0]}",
        )
    seen: dict[int, str] = {}
    for m in found:
        if id(m.channel) in seen:
            raise ConfigError(
                f"two keys name the same channel {m.channel.info.label!r}",
                source=cmap.source,
                key=f"channels ({seen[id(m.channel)]}, {m.signal})",
            )
        seen[id(m.channel)] = m.signal
    return found
