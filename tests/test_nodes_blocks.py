"""The port-block codec against rclpy's own serialisation (nodes.blocks)."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros  # rclpy's serialisation


def test_block_round_trips_through_rclpy() -> None:
    from hydraulic_msgs_py.cdr import CdrError
    from hydraulic_sim_pkg.nodes.blocks import BlockCodec, block_columns
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray

    cols = block_columns(["P", "A"], ["spool"])
    assert cols == ["P.e", "P.f", "A.e", "A.f", "spool"]
    codec = BlockCodec(cols)
    rows = [float(i) * 0.5 - 3.0 for i in range(3 * 5)]
    data = codec.encode(42, 1e-4, rows)
    msg = deserialize_message(data, Float64MultiArray)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [
        ("steps", 3, 15), ("P.e,P.f,A.e,A.f,spool", 5, 5)]
    assert msg.layout.data_offset == 2
    assert list(msg.data) == [42.0, 1e-4, *rows]
    assert len(serialize_message(msg)) == len(data)  # (rclpy leaves its padding unset)
    assert codec.decode(serialize_message(msg)) == (42, 3, tuple(rows))
    one = codec.encode(7, 1e-3, rows[:5])  # a block of one step
    assert codec.decode(one) == (7, 1, tuple(rows[:5]))
    with pytest.raises(CdrError, match="whole rows"):
        codec.encode(1, 1e-3, rows[:4])
    with pytest.raises(CdrError, match="not steps x"):
        BlockCodec(["x"]).decode(data)


def test_array_codec_gives_the_same_bytes_and_numbers() -> None:
    import numpy as np
    from hydraulic_msgs_py.cdr import CdrError
    from hydraulic_sim_pkg.nodes.blocks import BlockCodec
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray

    codec = BlockCodec(["P.e", "P.f", "q"])
    rows = np.arange(4 * 3, dtype=float).reshape(4, 3) * 1e5 - 7.25
    data = codec.encode_array(100_001, 1e-3, rows)
    assert data == codec.encode(100_001, 1e-3, rows.ravel().tolist())
    j0, back = codec.decode_array(data)
    assert j0 == 100_001 and np.array_equal(back, rows)
    # rclpy's own bytes (padding unset) take the checked path's fallback, same numbers
    j0, back = codec.decode_array(serialize_message(deserialize_message(data,
                                                                        Float64MultiArray)))
    assert j0 == 100_001 and np.array_equal(back, rows)
    with pytest.raises(CdrError, match="not steps x"):
        BlockCodec(["x"]).decode_array(data)
    with pytest.raises(CdrError, match="not rows of 3"):
        codec.encode_array(1, 1e-3, rows[:, :2])
