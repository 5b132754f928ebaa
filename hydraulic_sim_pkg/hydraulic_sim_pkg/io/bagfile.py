"""rosbag2 files through ``rosbags``: a small typed writer and reader.

The bags are rosbag2 version 9 with MCAP storage, the layout that ``ros2 bag play`` on
Jazzy reads. Messages are ``rosbags`` message objects (``typestore().types[msgtype](...)``)
serialised as CDR with the ROS 2 Jazzy type store. Every failure is a :class:`BagError`
that names the bag and, where there is one, the topic.

Typical use::

    with BagWriter(path) as bag:
        bag.add_connection("/cylinder/port_a/pressure", FLUID_PRESSURE)
        bag.write("/cylinder/port_a/pressure", stamp_ns, msg)

    data = read_bag(path, topics=["/cylinder/port_a/pressure"])
    t_s, p_pa = read_fluid_pressure(path)["/cylinder/port_a/pressure"]
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Self

import numpy as np
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

from hydraulic_msgs_py import cdr

from ..errors import BagError

if TYPE_CHECKING:
    from types import TracebackType

    from rosbags.interfaces import Connection, Qos
    from rosbags.typesys.store import Typestore

FLUID_PRESSURE: Final = "sensor_msgs/msg/FluidPressure"
FLOAT64: Final = "std_msgs/msg/Float64"

# Series of CDR messages for ``write_many_raw``: the topic contract's vectorised encoders
# (one implementation of the wire layout, in ``hydraulic_msgs_py.cdr``), under the names
# this module has always exported:
#   fluid_pressure_cdr(stamps_ns, pressures_pa, frame_id, variance=0.0) -> list[bytes]
#   float64_cdr(values) -> list[bytes]
fluid_pressure_cdr = cdr.fluid_pressure_cdr_many
float64_cdr = cdr.float64_cdr_many

__all__ = [
    "FLOAT64",
    "FLUID_PRESSURE",
    "BagWriter",
    "bag_topics",
    "float64_cdr",
    "fluid_pressure_cdr",
    "read_bag",
    "read_fluid_pressure",
    "typestore",
]


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The ROS 2 Jazzy type store (built once, then shared; it is immutable in use)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _stamp_parts(stamp_ns: int) -> tuple[int, int]:
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return sec, nanosec


class BagWriter:
    """Write a new rosbag2 (version 9, MCAP storage) as a context manager.

    ``path`` is the bag directory; it must not exist yet (a bag is never overwritten).
    Register each topic once with :meth:`add_connection`, then :meth:`write` message
    objects or :meth:`write_raw` CDR bytes. ``stamp_ns`` is the bag's receive time stamp in
    nanoseconds (int, >= 0); for a replayed measurement use the measurement time.
    """

    def __init__(self, path: str | Path, *, storage: str = "mcap") -> None:
        self.path = Path(path)
        plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
        if storage not in plugins:
            raise BagError(f"{self.path}: unknown storage {storage!r} (expected mcap or sqlite3)")
        self._storage = plugins[storage]
        self._writer: Writer | None = None
        self._connections: dict[str, Connection] = {}

    def __enter__(self) -> Self:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def open(self) -> None:
        """Create the bag directory and open its storage."""
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=self._storage)
            self._writer.open()
        except (WriterError, OSError) as exc:
            self._writer = None
            raise BagError(f"{self.path}: cannot create bag: {exc}") from exc

    def close(self) -> None:
        """Write the metadata and close the bag (safe to call twice)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                writer.close()
            except (WriterError, OSError) as exc:
                raise BagError(f"{self.path}: cannot close bag: {exc}") from exc

    @property
    def topics(self) -> dict[str, str]:
        """Registered topics: topic -> message type."""
        return {topic: conn.msgtype for topic, conn in self._connections.items()}

    def add_connection(self, topic: str, msgtype: str, *,
                       offered_qos_profiles: Sequence[Qos] = ()) -> None:
        """Register ``topic`` carrying ``msgtype`` (e.g. ``'sensor_msgs/msg/FluidPressure'``);
        ``offered_qos_profiles`` (``rosbags.interfaces.Qos``) go into the bag's metadata, as
        ``ros2 bag record`` writes the publishers' profiles."""
        writer = self._require_open(topic)
        if topic in self._connections:
            raise BagError(f"{self.path}: topic {topic} registered twice")
        if msgtype not in typestore().types:
            raise BagError(f"{self.path}: topic {topic}: unknown message type {msgtype!r}")
        try:
            self._connections[topic] = writer.add_connection(
                topic, msgtype, typestore=typestore(),
                offered_qos_profiles=list(offered_qos_profiles))
        except WriterError as exc:
            raise BagError(f"{self.path}: topic {topic}: {exc}") from exc

    def set_custom_data(self, key: str, value: str) -> None:
        """A ``custom_data`` entry of the bag's metadata (string key and value)."""
        try:
            self._require_open(key).set_custom_data(key, value)
        except WriterError as exc:
            raise BagError(f"{self.path}: custom_data {key}: {exc}") from exc

    def write(self, topic: str, stamp_ns: int, msg: object) -> None:
        """Serialise the message object ``msg`` (of the topic's type) and write it."""
        conn = self._connection(topic)
        try:
            data = typestore().serialize_cdr(msg, conn.msgtype)
        except Exception as exc:  # rosbags raises plain errors for a wrong object
            raise BagError(
                f"{self.path}: topic {topic}: cannot serialise {type(msg).__name__} "
                f"as {conn.msgtype}: {exc}"
            ) from exc
        self._write(conn, stamp_ns, data)

    def write_raw(self, topic: str, stamp_ns: int, cdr: bytes | memoryview) -> None:
        """Write already serialised CDR bytes (with the 4-byte encapsulation header)."""
        self._write(self._connection(topic), stamp_ns, cdr)

    def write_many_raw(self, topic: str, stamps_ns: Iterable[int], cdrs: Iterable[bytes]) -> None:
        """Write pairs of stamps and CDR messages to one topic (the fast path for series)."""
        conn = self._connection(topic)
        for stamp, data in zip(stamps_ns, cdrs, strict=True):
            self._write(conn, stamp, data)

    def _require_open(self, topic: str) -> Writer:
        if self._writer is None:
            raise BagError(f"{self.path}: topic {topic}: bag is not open")
        return self._writer

    def _connection(self, topic: str) -> Connection:
        self._require_open(topic)
        try:
            return self._connections[topic]
        except KeyError:
            raise BagError(
                f"{self.path}: topic {topic} not registered (call add_connection first)"
            ) from None

    def _write(self, conn: Connection, stamp_ns: int, data: bytes | memoryview) -> None:
        stamp = int(stamp_ns)
        if stamp < 0:
            raise BagError(f"{self.path}: topic {conn.topic}: negative stamp {stamp} ns")
        assert self._writer is not None
        try:
            self._writer.write(conn, stamp, data)
        except (WriterError, OSError) as exc:
            raise BagError(f"{self.path}: topic {conn.topic}: {exc}") from exc


def _open_reader(path: Path) -> Reader:
    try:
        reader = Reader(path)
        reader.open()
    except FileNotFoundError as exc:
        raise BagError(f"{path}: no such bag") from exc
    except (ReaderError, OSError, ValueError, KeyError) as exc:
        raise BagError(f"{path}: unreadable bag: {exc}") from exc
    return reader


def bag_topics(path: str | Path) -> dict[str, str]:
    """Topics in the bag at ``path``: topic -> message type."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        return {conn.topic: conn.msgtype for conn in reader.connections}
    finally:
        reader.close()


def bag_custom_data(path: str | Path) -> dict[str, str]:
    """The ``custom_data`` of the bag's metadata (empty when it has none).

    Read from the bag's ``metadata.yaml`` (rosbag2 format: the mapping
    ``rosbag2_bagfile_information.custom_data``, string keys and values; rosbag2 writes it
    from metadata version 7 on). The installed ``rosbags`` Reader does not expose it (no
    ``Reader.metadata``). ``path`` is the bag directory or a storage file in it; a storage
    file without a ``metadata.yaml`` beside it has no custom data."""
    import yaml

    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    meta = (path if path.is_dir() else path.parent) / "metadata.yaml"
    if not meta.is_file():
        if path.is_dir():
            raise BagError(f"{path}: unreadable bag: no metadata.yaml")
        return {}
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except (yaml.YAMLError, OSError, UnicodeDecodeError) as exc:
        raise BagError(f"{meta}: unreadable bag metadata: {exc}") from exc
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta}: not rosbag2 metadata (no rosbag2_bagfile_information)")
    custom = info.get("custom_data") or {}
    if not isinstance(custom, dict):
        raise BagError(f"{meta}: custom_data is a {type(custom).__name__}, not a mapping")
    return {str(k): str(v) for k, v in custom.items()}


def _select(path: Path, reader: Reader, topics: Iterable[str] | None) -> list[Connection]:
    conns = list(reader.connections)
    if topics is None:
        return conns
    wanted = list(topics)
    present = {c.topic for c in conns}
    missing = [t for t in wanted if t not in present]
    if missing:
        raise BagError(
            f"{path}: topic {', '.join(missing)} not in bag (present: {', '.join(sorted(present))})"
        )
    return [c for c in conns if c.topic in set(wanted)]


def read_bag(
    path: str | Path, topics: Iterable[str] | None = None
) -> dict[str, list[tuple[int, Any]]]:
    """All messages of ``topics`` (default: every topic) as topic -> [(stamp_ns, msg)].

    ``stamp_ns`` is the bag's time stamp; messages are deserialised ``rosbags`` objects in
    bag order. A requested topic that the bag lacks is a :class:`BagError`.
    """
    path = Path(path)
    reader = _open_reader(path)
    store = typestore()
    try:
        conns = _select(path, reader, topics)
        out: dict[str, list[tuple[int, Any]]] = {c.topic: [] for c in conns}
        topic = ""
        try:
            # (rosbags reads every connection for an empty list: none asked, none read)
            for conn, stamp, raw in reader.messages(connections=conns) if conns else ():
                topic = conn.topic
                out[topic].append((stamp, store.deserialize_cdr(raw, conn.msgtype)))
        except BagError:
            raise
        except Exception as exc:  # corrupt chunk, unknown type, short message
            raise BagError(f"{path}: topic {topic or '?'}: unreadable message: {exc}") from exc
        return out
    finally:
        reader.close()


def read_fluid_pressure(
    path: str | Path, topics: Iterable[str] | None = None, *, relative: bool = False
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``sensor_msgs/msg/FluidPressure`` topics as topic -> (t [s], p [Pa absolute]).

    ``t`` is taken from each message's ``header.stamp`` (float64 seconds), ``p`` from
    ``fluid_pressure``. With ``topics=None`` every FluidPressure topic is returned; a named
    topic that is missing or of another type is a :class:`BagError`. Epoch seconds in
    float64 resolve only ~0.2 us; ``relative=True`` gives ``t`` from the topic's first
    stamp instead (subtracted in integer nanoseconds, so exact to 1 ns).
    """
    path = Path(path)
    if topics is None:
        names = [t for t, mt in bag_topics(path).items() if mt == FLUID_PRESSURE]
    else:
        names = list(topics)
        types = bag_topics(path)
        for name in names:
            if name in types and types[name] != FLUID_PRESSURE:
                raise BagError(f"{path}: topic {name} is {types[name]}, expected {FLUID_PRESSURE}")
    reader = _open_reader(path)
    try:
        conns = _select(path, reader, names)
        raws: dict[str, list[bytes]] = {c.topic: [] for c in conns}
        # (rosbags reads every connection for an empty list: a bag without FluidPressure)
        for conn, _, raw in reader.messages(connections=conns) if conns else ():
            raws[conn.topic].append(bytes(raw))
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"{path}: unreadable messages: {exc}") from exc
    finally:
        reader.close()
    out = {}
    for topic, msgs in raws.items():
        ns, p = _decode_fluid_pressure(path, topic, msgs)
        if relative and ns.size:
            ns = ns - ns[0]
        out[topic] = (ns * 1e-9, p)
    return out


def _decode_fluid_pressure(
    path: Path, topic: str, raws: list[bytes]
) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns], p [Pa]) of FluidPressure CDR messages: the contract's decoder
    (``hydraulic_msgs_py.cdr``, vectorised), ``rosbags`` for what it does not read
    (big-endian CDR)."""
    try:
        return cdr.decode_fluid_pressure_many(raws)
    except cdr.CdrError:
        pass
    store = typestore()
    try:
        msgs = [store.deserialize_cdr(r, FLUID_PRESSURE) for r in raws]
    except Exception as exc:
        raise BagError(f"{path}: topic {topic}: unreadable FluidPressure message: {exc}") from exc
    t = np.array(
        [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs], dtype=np.int64
    )
    p = np.array([m.fluid_pressure for m in msgs], dtype=np.float64)
    return t, p
