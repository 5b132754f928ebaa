"""Encode and decode the contract's messages as CDR bytes, without rclpy message objects.

The lockstep exchange sends one message per node per step; building and converting rclpy
message objects costs tens of microseconds each, so the nodes publish and take *serialised*
messages (``Publisher.publish(bytes)``, ``take_message(..., raw=True)``) built here with
``struct`` on a precomputed layout. The bytes are plain XCDR1 little-endian with the 4-byte
encapsulation header, what ``rclpy.serialization.serialize_message`` produces (padding bytes
are zero here), so any ROS 2 subscriber, ``ros2 bag`` and ``rosbags`` read them; the tests
hold each codec against rclpy's own serialisation.

Alignment is counted from the end of the encapsulation header (offset 4), as CDR does.

Series (a HYDAC export or a synthetic run written to a bag: 10^5-10^6 samples) go through
the ``*_many`` functions, which fill the same layouts with numpy for a whole series at once
(numpy is imported only there); one message at a time, the ``struct`` codecs are faster.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian
NS_PER_S = 1_000_000_000

__all__ = [
    "CdrError",
    "JointStateCodec",
    "JointStateData",
    "SampleBatch",
    "SampleBatchCodec",
    "clock_cdr",
    "decode_clock",
    "decode_float64",
    "decode_fluid_pressure",
    "decode_fluid_pressure_many",
    "decode_header_stamp",
    "decode_joint_state",
    "float64_cdr",
    "float64_cdr_many",
    "fluid_pressure_cdr",
    "fluid_pressure_cdr_many",
    "stamp_ns_of_step",
    "step_of_stamp",
]


class CdrError(ValueError):
    """Bytes that are not the expected message: says which message and what was wrong."""


def stamp_ns_of_step(step: int, exchange_step_ns: int) -> int:
    """Sim time [ns] at the end of exchange step ``step`` (steps count from 1; 0 = start)."""
    return step * exchange_step_ns


def step_of_stamp(stamp_ns: int, exchange_step_ns: int) -> int:
    """The exchange step whose end is at ``stamp_ns`` (the inverse of ``stamp_ns_of_step``)."""
    return (stamp_ns + exchange_step_ns // 2) // exchange_step_ns


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    @property
    def pos(self) -> int:
        return len(self.buf) - 4

    def align(self, n: int) -> None:
        self.buf += b"\x00" * ((-self.pos) % n)

    def u32(self, v: int) -> int:
        self.align(4)
        at = len(self.buf)
        self.buf += struct.pack("<I", v)
        return at

    def i32(self, v: int) -> int:
        self.align(4)
        at = len(self.buf)
        self.buf += struct.pack("<i", v)
        return at

    def string(self, s: str) -> None:
        raw = s.encode("utf-8") + b"\x00"
        self.u32(len(raw))
        self.buf += raw

    def doubles(self, values: Sequence[float]) -> int:
        """A sequence<double>; returns the byte offset of its first element."""
        self.u32(len(values))
        if values:
            self.align(8)
        at = len(self.buf)
        self.buf += struct.pack(f"<{len(values)}d", *values)
        return at


class _Reader:
    def __init__(self, data: bytes | memoryview, what: str) -> None:
        self.data = bytes(data)
        self.what = what
        if len(self.data) < 4 or self.data[1] != 1:
            raise CdrError(f"{what}: not little-endian CDR (got {len(self.data)} bytes)")
        self.at = 4

    def _need(self, n: int) -> None:
        if self.at + n > len(self.data):
            raise CdrError(f"{self.what}: message ends at byte {len(self.data)}, "
                           f"needed {self.at + n}")

    def align(self, n: int) -> None:
        self.at += (-(self.at - 4)) % n

    def u32(self) -> int:
        self.align(4)
        self._need(4)
        (v,) = struct.unpack_from("<I", self.data, self.at)
        self.at += 4
        return v

    def i32(self) -> int:
        self.align(4)
        self._need(4)
        (v,) = struct.unpack_from("<i", self.data, self.at)
        self.at += 4
        return v

    def string(self) -> str:
        n = self.u32()
        self._need(n)
        raw = self.data[self.at:self.at + n]
        self.at += n
        return raw.rstrip(b"\x00").decode("utf-8")

    def doubles(self) -> tuple[float, ...]:
        n = self.u32()
        if n:
            self.align(8)
        self._need(8 * n)
        vals = struct.unpack_from(f"<{n}d", self.data, self.at)
        self.at += 8 * n
        return vals

    def double(self) -> float:
        self.align(8)
        self._need(8)
        (v,) = struct.unpack_from("<d", self.data, self.at)
        self.at += 8
        return v


# -- sensor_msgs/msg/JointState: the per-component exchange message -----------------------

@dataclass(frozen=True)
class JointStateData:
    """A decoded JointState: stamp [ns], frame, and name -> (position, velocity, effort)."""

    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]

    def effort_of(self, name: str) -> float:
        return self.effort[self.name.index(name)]

    def velocity_of(self, name: str) -> float:
        return self.velocity[self.name.index(name)]

    def position_of(self, name: str) -> float:
        return self.position[self.name.index(name)]


def decode_joint_state(data: bytes | memoryview) -> JointStateData:
    """Decode any JointState CDR message (general, slower path)."""
    r = _Reader(data, "sensor_msgs/msg/JointState")
    sec = r.i32()
    nsec = r.u32()
    frame = r.string()
    names = tuple(r.string() for _ in range(r.u32()))
    pos, vel, eff = r.doubles(), r.doubles(), r.doubles()
    return JointStateData(sec * NS_PER_S + nsec, frame, names, pos, vel, eff)


class JointStateCodec:
    """Fast codec for JointStates with a fixed ``names`` list (one component's message).

    All three arrays have ``len(names)`` entries; entries that do not apply are NaN (see the
    README: a port has effort and velocity, a scalar output has a position).
    """

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = tuple(names)
        self.frame_id = frame_id
        n = len(self.names)
        if n == 0:
            raise CdrError("a JointState codec needs at least one name")
        w = _Writer()
        w.i32(0)
        w.u32(0)
        w.string(frame_id)
        w.u32(n)
        for name in self.names:
            w.string(name)
        zeros = [0.0] * n
        self._pos_at = w.doubles(zeros)
        self._vel_at = w.doubles(zeros)
        self._eff_at = w.doubles(zeros)
        self._template = bytes(w.buf)
        self._size = len(self._template)
        self._fixed = self._template[16:self._pos_at]  # frame, names, counts
        self._arr = struct.Struct(f"<{n}d")
        self._n = n

    @property
    def size(self) -> int:
        return self._size

    def encode(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float],
               effort: Sequence[float]) -> bytes:
        buf = bytearray(self._template)
        sec, nsec = divmod(int(stamp_ns), NS_PER_S)
        struct.pack_into("<iI", buf, 4, sec, nsec)
        arr = self._arr
        arr.pack_into(buf, self._pos_at, *position)
        arr.pack_into(buf, self._vel_at, *velocity)
        arr.pack_into(buf, self._eff_at, *effort)
        return bytes(buf)

    def decode(self, data: bytes | memoryview) -> tuple[int, tuple[float, ...], tuple[float, ...],
                                                        tuple[float, ...]]:
        """(stamp_ns, position, velocity, effort) in this codec's name order.

        A message with another layout (names in another order, another frame) is decoded the
        general way and reordered; a name this codec expects but the message lacks is a
        :class:`CdrError`.
        """
        if len(data) == self._size and data[16:self._pos_at] == self._fixed:
            sec, nsec = struct.unpack_from("<iI", data, 4)
            arr = self._arr
            return (sec * NS_PER_S + nsec, arr.unpack_from(data, self._pos_at),
                    arr.unpack_from(data, self._vel_at), arr.unpack_from(data, self._eff_at))
        msg = decode_joint_state(data)
        try:
            idx = [msg.name.index(n) for n in self.names]
        except ValueError:
            missing = sorted(set(self.names) - set(msg.name))
            raise CdrError(f"sensor_msgs/msg/JointState: names {', '.join(missing)} missing "
                           f"(message has {', '.join(msg.name)})") from None

        def pick(vals: tuple[float, ...]) -> tuple[float, ...]:
            if len(vals) != len(msg.name):
                return tuple(math.nan for _ in idx)
            return tuple(vals[i] for i in idx)

        return msg.stamp_ns, pick(msg.position), pick(msg.velocity), pick(msg.effort)


# -- std_msgs/msg/Float64MultiArray: high-rate sample batches -------------------------------

@dataclass(frozen=True)
class SampleBatch:
    """One batch of high-rate samples of one signal.

    Layout on the wire (``std_msgs/Float64MultiArray``): ``layout.dim`` = one dimension with
    ``label`` = the signal name, ``size`` = ``stride`` = number of samples; ``layout.data_offset``
    = 2; ``data[0]`` = sim time [s] at the start of the batch (the start of its exchange step),
    ``data[1]`` = sample rate [Hz]; ``data[2 + i]`` = sample ``i``, taken at
    ``data[0] + (i + 1) / data[1]`` (each sample at the end of its sample interval).
    """

    label: str
    t_start: float
    rate: float
    values: tuple[float, ...]

    def times(self) -> list[float]:
        return [self.t_start + (i + 1) / self.rate for i in range(len(self.values))]


class SampleBatchCodec:
    """Codec of :class:`SampleBatch` messages for one signal ``label``."""

    HEADER = 2  # t_start, rate

    def __init__(self, label: str) -> None:
        self.label = label
        self._templates: dict[int, tuple[bytes, int, int]] = {}
        self._prefix: dict[int, tuple[int, int, bytes, int]] = {}  # bytes: the layout

    def _template(self, n: int) -> tuple[bytes, int, int]:
        tpl = self._templates.get(n)
        if tpl is None:
            w = _Writer()
            w.u32(1)
            w.string(self.label)
            size_at = w.u32(n)
            w.u32(n)
            w.u32(self.HEADER)
            data_at = w.doubles([0.0] * (n + self.HEADER))
            tpl = (bytes(w.buf), size_at, data_at)
            self._templates[n] = tpl
        return tpl

    def encode(self, t_start: float, rate: float, values: Sequence[float]) -> bytes:
        n = len(values)
        tpl, _, data_at = self._template(n)
        buf = bytearray(tpl)
        struct.pack_into(f"<{n + 2}d", buf, data_at, t_start, rate, *values)
        return bytes(buf)

    def encode_array(self, t_start: float, rate: float, values: Any) -> bytes:
        """:meth:`encode` of a float64 array (the same bytes, no per-value packing)."""
        import numpy as np

        tpl, _, data_at = self._template(len(values))
        return (tpl[:data_at] + struct.pack("<2d", t_start, rate)
                + np.ascontiguousarray(values, dtype="<f8").tobytes())

    def decode_array(self, data: bytes | memoryview) -> tuple[float, float, Any]:
        """(t_start, rate, the values as an array, a view of ``data``) of a batch of this
        codec's label: :meth:`decode`'s numbers, the header checked against the expected
        bytes; any other layout goes through :meth:`decode` and its error."""
        import numpy as np

        known = self._prefix.get(len(data))
        if known is None:
            n = (len(data) - len(self._template(0)[0])) // 8
            tpl, _, data_at = self._template(max(n, 0))
            known = self._prefix[len(data)] = (len(tpl), data_at, tpl[:data_at], n)
        size, at, head, n = known
        if len(data) != size or data[:at] != head:
            b = self.decode(data)
            return b.t_start, b.rate, np.asarray(b.values, dtype=float)
        t_start, rate = struct.unpack_from("<2d", data, at)
        return t_start, rate, np.frombuffer(data, dtype="<f8", offset=at + 16, count=n)

    @staticmethod
    def decode(data: bytes | memoryview) -> SampleBatch:
        r = _Reader(data, "std_msgs/msg/Float64MultiArray")
        ndim = r.u32()
        if ndim != 1:
            raise CdrError(f"sample batch: expected 1 dimension, got {ndim}")
        label = r.string()
        size = r.u32()
        r.u32()  # stride
        offset = r.u32()
        vals = r.doubles()
        if offset != SampleBatchCodec.HEADER or len(vals) != size + offset:
            raise CdrError(f"sample batch {label!r}: data_offset {offset} and {len(vals)} "
                           f"values do not match size {size} (expected data_offset 2)")
        return SampleBatch(label, vals[0], vals[1], tuple(vals[2:]))


# -- small fixed messages -------------------------------------------------------------------

def clock_cdr(stamp_ns: int) -> bytes:
    """``rosgraph_msgs/msg/Clock``."""
    sec, nsec = divmod(int(stamp_ns), NS_PER_S)
    return ENCAPSULATION + struct.pack("<iI", sec, nsec)


def decode_clock(data: bytes | memoryview) -> int:
    if len(data) < 12:
        raise CdrError(f"rosgraph_msgs/msg/Clock: {len(data)} bytes, expected 12")
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * NS_PER_S + nsec


def float64_cdr(value: float) -> bytes:
    """``std_msgs/msg/Float64``."""
    return ENCAPSULATION + struct.pack("<d", value)


def float64_cdr_many(values: Sequence[float] | np.ndarray) -> list[bytes]:
    """``std_msgs/msg/Float64`` messages, one per value: ``float64_cdr`` of each, vectorised."""
    import numpy as np

    arr = np.zeros(len(values), dtype=[("enc", "V4"), ("data", "<f8")])
    arr["enc"] = np.void(ENCAPSULATION)
    arr["data"] = np.asarray(values, dtype=np.float64)
    return _split(arr.tobytes(), arr.dtype.itemsize)


def _split(raw: bytes, size: int) -> list[bytes]:
    return [raw[i:i + size] for i in range(0, len(raw), size)]


def decode_float64(data: bytes | memoryview) -> float:
    if len(data) < 12:
        raise CdrError(f"std_msgs/msg/Float64: {len(data)} bytes, expected 12")
    return struct.unpack_from("<d", data, 4)[0]


def decode_header_stamp(data: bytes | memoryview) -> int:
    """Stamp [ns] of any message that begins with a ``std_msgs/Header``."""
    if len(data) < 12:
        raise CdrError(f"header stamp: {len(data)} bytes, expected at least 12")
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * NS_PER_S + nsec


class _FluidPressureLayout:
    """The bytes of a FluidPressure with one ``frame_id``: stamp at 4, the two doubles at
    ``at``; the scalar and the vectorised encoders both fill this template."""

    def __init__(self, frame_id: str) -> None:
        w = _Writer()
        w.i32(0)
        w.u32(0)
        w.string(frame_id)
        w.align(8)
        self.at = len(w.buf)
        w.buf += b"\x00" * 16
        self.template = bytes(w.buf)


_FP_LAYOUTS: dict[str, _FluidPressureLayout] = {}


def _fp_layout(frame_id: str) -> _FluidPressureLayout:
    lay = _FP_LAYOUTS.get(frame_id)
    if lay is None:
        lay = _FP_LAYOUTS[frame_id] = _FluidPressureLayout(frame_id)
    return lay


def fluid_pressure_cdr(stamp_ns: int, pressure_pa: float, frame_id: str,
                       variance: float = 0.0) -> bytes:
    """``sensor_msgs/msg/FluidPressure`` (pressure absolute [Pa], variance [Pa^2])."""
    lay = _fp_layout(frame_id)
    buf = bytearray(lay.template)
    sec, nsec = divmod(int(stamp_ns), NS_PER_S)
    struct.pack_into("<iI", buf, 4, sec, nsec)
    struct.pack_into("<dd", buf, lay.at, pressure_pa, variance)
    return bytes(buf)


def fluid_pressure_cdr_many(stamps_ns: Sequence[int] | np.ndarray,
                            pressures_pa: Sequence[float] | np.ndarray, frame_id: str,
                            variance: float = 0.0) -> list[bytes]:
    """``fluid_pressure_cdr`` of each (stamp [ns], pressure [Pa]) pair, vectorised: the
    same bytes, built with numpy for a whole series at once."""
    import numpy as np

    stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    values = np.asarray(pressures_pa, dtype=np.float64).reshape(-1)
    if len(stamps) != len(values):
        raise CdrError(f"sensor_msgs/msg/FluidPressure: {len(stamps)} stamps but "
                       f"{len(values)} pressures")
    lay = _fp_layout(frame_id)
    rec = np.dtype([("head", "V4"), ("sec", "<i4"), ("nsec", "<u4"),
                    ("frame", f"V{lay.at - 12}"), ("p", "<f8"), ("var", "<f8")])
    arr = np.zeros(len(stamps), dtype=rec)
    arr["head"] = np.void(lay.template[:4])
    arr["frame"] = np.void(lay.template[12:lay.at])
    arr["sec"], arr["nsec"] = np.divmod(stamps, NS_PER_S)
    arr["p"] = values
    arr["var"] = variance
    return _split(arr.tobytes(), rec.itemsize)


def decode_fluid_pressure(data: bytes | memoryview) -> tuple[int, str, float, float]:
    """(stamp_ns, frame_id, fluid_pressure [Pa], variance [Pa^2])."""
    r = _Reader(data, "sensor_msgs/msg/FluidPressure")
    sec = r.i32()
    nsec = r.u32()
    frame = r.string()
    p = r.double()
    var = r.double()
    return sec * NS_PER_S + nsec, frame, p, var


def decode_fluid_pressure_many(raws: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns] int64, fluid_pressure [Pa] float64) of a series of FluidPressure CDR
    messages: in one numpy pass when they share one little-endian layout (one frame_id, as
    a recorded topic has), else message by message with ``decode_fluid_pressure``
    (:class:`CdrError` for bytes that are not little-endian FluidPressure)."""
    import numpy as np

    n = len(raws)
    size = len(raws[0]) if n else 0
    if n and size >= 32 and all(len(r) == size for r in raws):
        buf = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(n, size)
        slen = buf[:, 12:16].copy().view("<u4")[:, 0]
        used = 8 + 4 + int(slen[0])
        off = 4 + used + (-used) % 8
        if (off + 16 == size and bool(np.all(slen == slen[0]))
                and bool(np.all(buf[:, 1] == 1))):
            sec = buf[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
            nsec = buf[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
            p = buf[:, off:off + 8].copy().view("<f8")[:, 0]
            return sec * NS_PER_S + nsec, p
    decoded: list[Any] = [decode_fluid_pressure(r) for r in raws]
    return (np.array([d[0] for d in decoded], dtype=np.int64),
            np.array([d[2] for d in decoded], dtype=np.float64))
