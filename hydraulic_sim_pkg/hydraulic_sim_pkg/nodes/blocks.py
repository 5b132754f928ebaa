"""The lockstep exchange in blocks: a component's port variables and outputs for ``B``
exchange steps in one ``std_msgs/Float64MultiArray`` on ``<component>/ports_block``.

A line of ``n`` whole delay steps lets each of its ends run ``n`` steps before it needs the
far end's waves (``plan.lookahead``); a node then publishes its steps ``n`` at a time, one
message per block instead of one per step, with the same numbers (the receiver stores each
row under its step and reads it as it would have read the step's JointState).

Layout on the wire (the topic contract, ``hydraulic_msgs_py/README.md``):
``layout.dim[0]`` = (label ``steps``, size ``B``, stride ``B * m``), ``layout.dim[1]`` =
(label = the ``m`` column names, comma separated, size = stride = ``m``),
``layout.data_offset`` = 2; ``data[0]`` = the first step of the block ``j0`` (steps count
from 1: step ``j`` ends at sim time ``j h``), ``data[1]`` = the exchange step ``h`` [s];
then ``B`` rows of ``m`` values, row ``i`` = step ``j0 + i``. Columns: ``<port>.e``,
``<port>.f`` for each connected port (effort [Pa or N], flow into the component [m^3/s or
m/s]), then each scalar output by name (its SI unit): the entries of the component's
``<component>/ports`` JointState, in its order.

Plain XCDR1 little-endian bytes (padding zero), what ``rclpy.serialization`` reads and
writes (``tests/test_nodes_blocks.py`` holds the two side by side).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np
from hydraulic_msgs_py.cdr import ENCAPSULATION, CdrError

from hydraulic_msgs_py import topics


def block_topic(component: str) -> str:
    """The block exchange topic of ``component`` (the topic contract's)."""
    return topics.ports_block_topic(component)


def block_columns(port_names: Sequence[str], output_names: Sequence[str]) -> list[str]:
    """Column names of a component's rows: ``p.e``, ``p.f`` per port, then the outputs."""
    return [f"{p}.{x}" for p in port_names for x in ("e", "f")] + list(output_names)


def _string(buf: bytearray, text: str) -> None:
    raw = text.encode("utf-8") + b"\x00"
    buf += b"\x00" * ((-(len(buf) - 4)) % 4)
    buf += struct.pack("<I", len(raw)) + raw


class BlockCodec:
    """Encode and decode the blocks of one component (fixed columns)."""

    HEADER = 2  # j0, h

    def __init__(self, columns: Sequence[str]) -> None:
        if not columns:
            raise CdrError("a block needs at least one column")
        self.columns = tuple(columns)
        self.width = len(self.columns)
        self._label = ",".join(self.columns)
        self._templates: dict[int, tuple[bytes, int]] = {}
        # where dim[0].size (the block's steps) sits: after the encapsulation, the dims'
        # count and the label "steps" (4 + 4 + 4 + 6, padded to 4)
        self._steps_at = 4 + 4 + 4 + 8
        self._prefix: dict[int, tuple[int, int, bytes]] = {}  # steps: (size, at, header)

    def _template(self, steps: int) -> tuple[bytes, int]:
        tpl = self._templates.get(steps)
        if tpl is None:
            m = self.width
            buf = bytearray(ENCAPSULATION)
            buf += struct.pack("<I", 2)
            _string(buf, "steps")
            buf += b"\x00" * ((-(len(buf) - 4)) % 4)
            buf += struct.pack("<II", steps, steps * m)
            _string(buf, self._label)
            buf += b"\x00" * ((-(len(buf) - 4)) % 4)
            buf += struct.pack("<III", m, m, self.HEADER)
            buf += struct.pack("<I", steps * m + self.HEADER)
            buf += b"\x00" * ((-(len(buf) - 4)) % 8)
            at = len(buf)
            buf += bytes(8 * (steps * m + self.HEADER))
            tpl = self._templates[steps] = (bytes(buf), at)
        return tpl

    def encode(self, first_step: int, exchange_step: float, rows: Sequence[float]) -> bytes:
        """``rows``: the block's values, row after row (``B * width`` floats)."""
        n = len(rows)
        steps, rest = divmod(n, self.width)
        if rest or not steps:
            raise CdrError(f"block of {n} values is not whole rows of {self.width} "
                           f"({self._label})")
        tpl, at = self._template(steps)
        buf = bytearray(tpl)
        struct.pack_into(f"<{n + 2}d", buf, at, float(first_step), exchange_step, *rows)
        return bytes(buf)

    def encode_array(self, first_step: int, exchange_step: float, rows: np.ndarray) -> bytes:
        """:meth:`encode` of a ``B x width`` float64 array (the same bytes, no per-value
        packing)."""
        steps, width = rows.shape
        if width != self.width or not steps:
            raise CdrError(f"block of shape {rows.shape} is not rows of {self.width} "
                           f"({self._label})")
        tpl, at = self._template(steps)
        head = struct.pack("<2d", float(first_step), exchange_step)
        return tpl[:at] + head + np.ascontiguousarray(rows, dtype="<f8").tobytes()

    def decode_array(self, data: bytes | memoryview) -> tuple[int, np.ndarray]:
        """(first step, the ``B x width`` rows) of a block: :meth:`decode`'s numbers as an
        array (a view of ``data``). The header is checked against the expected bytes; any
        other layout goes through :meth:`decode` and its error."""
        try:
            (steps,) = struct.unpack_from("<I", data, self._steps_at)
        except struct.error:
            steps = 0
        known = self._prefix.get(steps)
        if known is None and 0 < steps <= 1 << 16:
            tpl, at = self._template(steps)
            known = self._prefix[steps] = (len(tpl), at, tpl[:at])
        if known is None or len(data) != known[0] or data[:known[1]] != known[2]:
            j0, steps, values = self.decode(data)
            return j0, np.array(values).reshape(steps, self.width)
        at = known[1]
        j0 = int(struct.unpack_from("<d", data, at)[0])
        rows = np.frombuffer(data, dtype="<f8", offset=at + 16).reshape(steps, self.width)
        return j0, rows

    def decode(self, data: bytes | memoryview) -> tuple[int, int, tuple[float, ...]]:
        """(first step, number of steps, the values row after row)."""
        data = bytes(data)
        try:
            off = 4
            (ndim,) = struct.unpack_from("<I", data, off)
            off += 4
            dims = []
            for _ in range(ndim):
                (ln,) = struct.unpack_from("<I", data, off)
                label = data[off + 4:off + 4 + ln - 1].decode("utf-8")
                off += 4 + ln
                off += (-(off - 4)) % 4
                size, stride = struct.unpack_from("<II", data, off)
                off += 8
                dims.append((label, size, stride))
            (offset,) = struct.unpack_from("<I", data, off)
            (count,) = struct.unpack_from("<I", data, off + 4)
            off += 8
            off += (-(off - 4)) % 8
            values = struct.unpack_from(f"<{count}d", data, off)
        except (struct.error, UnicodeDecodeError) as exc:
            raise CdrError(f"std_msgs/msg/Float64MultiArray: not a port block: {exc}") from None
        if (ndim != 2 or dims[0][0] != "steps" or dims[1][0] != self._label
                or offset != self.HEADER or count != dims[0][1] * self.width + self.HEADER):
            raise CdrError(f"port block: layout {dims} (data_offset {offset}, {count} values) "
                           f"is not steps x [{self._label}] with data_offset 2")
        return round(values[0]), dims[0][1], values[2:]
