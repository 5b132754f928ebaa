"""The contract's CDR codecs against rclpy's own (de)serialisation."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hydraulic_msgs_py import cdr, topics

rclpy_ser = pytest.importorskip("rclpy.serialization")
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import FluidPressure, JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402

pytestmark = pytest.mark.ros

NAN = math.nan


@pytest.mark.parametrize("frame", ["", "cylinder", "abc"])
@pytest.mark.parametrize("names", [["u"], ["A", "B", "rod", "x", "p_a"], ["P", "T"]])
def test_joint_state_round_trip(frame: str, names: list[str]) -> None:
    codec = cdr.JointStateCodec(names, frame)
    n = len(names)
    pos = [float(i) + 0.5 for i in range(n)]
    vel = [1e-5 * i for i in range(n)]
    eff = [1e5 + i for i in range(n)]
    data = codec.encode(1_234_000_000, pos, vel, eff)
    msg = rclpy_ser.deserialize_message(data, JointState)
    assert msg.header.stamp.sec == 1 and msg.header.stamp.nanosec == 234_000_000
    assert msg.header.frame_id == frame
    assert list(msg.name) == names
    assert list(msg.position) == pos and list(msg.velocity) == vel and list(msg.effort) == eff
    # and rclpy's bytes decode with the codec (its padding bytes are not zero)
    back = codec.decode(rclpy_ser.serialize_message(msg))
    assert back == (1_234_000_000, tuple(pos), tuple(vel), tuple(eff))
    assert codec.decode(data) == back


def test_joint_state_other_order_and_missing() -> None:
    msg = JointState(name=["B", "A"], position=[NAN, NAN], velocity=[2.0, 1.0], effort=[20.0, 10.0])
    codec = cdr.JointStateCodec(["A", "B"])
    _, _, vel, eff = codec.decode(rclpy_ser.serialize_message(msg))
    assert vel == (1.0, 2.0) and eff == (10.0, 20.0)
    with pytest.raises(cdr.CdrError, match="C"):
        cdr.JointStateCodec(["A", "C"]).decode(rclpy_ser.serialize_message(msg))
    with pytest.raises(cdr.CdrError):
        cdr.decode_joint_state(b"\x00\x01\x00\x00\x01")


def test_sample_batch_round_trip() -> None:
    codec = cdr.SampleBatchCodec("p_a")
    vals = [1e5 + i for i in range(10)]
    data = codec.encode(0.25, 1e4, vals)
    msg = rclpy_ser.deserialize_message(data, Float64MultiArray)
    assert msg.layout.dim[0].label == "p_a" and msg.layout.dim[0].size == 10
    assert msg.layout.data_offset == 2 and list(msg.data) == [0.25, 1e4, *vals]
    batch = codec.decode(rclpy_ser.serialize_message(msg))
    assert batch.values == tuple(vals) and batch.t_start == 0.25 and batch.rate == 1e4
    assert batch.times()[0] == pytest.approx(0.2501) and batch.times()[-1] == pytest.approx(0.251)


def test_small_messages() -> None:
    c = rclpy_ser.deserialize_message(cdr.clock_cdr(5_000_000_123), Clock)
    assert (c.clock.sec, c.clock.nanosec) == (5, 123)
    assert cdr.decode_clock(rclpy_ser.serialize_message(c)) == 5_000_000_123
    f = rclpy_ser.deserialize_message(cdr.float64_cdr(7.5), Float64)
    assert f.data == 7.5 and cdr.decode_float64(cdr.float64_cdr(-1.0)) == -1.0
    for frame in ["", "cylinder.p_a", "abcdefg"]:
        data = cdr.fluid_pressure_cdr(2_500_000, 1.5e6, frame, 4.0)
        m = rclpy_ser.deserialize_message(data, FluidPressure)
        assert (m.fluid_pressure, m.variance, m.header.frame_id) == (1.5e6, 4.0, frame)
        assert cdr.decode_fluid_pressure(rclpy_ser.serialize_message(m)) == (
            2_500_000,
            frame,
            1.5e6,
            4.0,
        )
        assert cdr.decode_header_stamp(data) == 2_500_000


@pytest.mark.parametrize("frame", ["", "a", "cylinder.p_a", "abcdefgh", "é/ü"])
def test_series_codecs_equal_the_single_message_codecs(frame: str) -> None:
    np = pytest.importorskip("numpy")
    stamps = np.array([0, 1, 1_500_000_123, 7_000_000_001, -1], dtype=np.int64)
    values = np.array([101325.0, -1.0, 6.0e7, 1e-300, NAN])
    many = cdr.fluid_pressure_cdr_many(stamps, values, frame, 2.5)
    single = [cdr.fluid_pressure_cdr(int(s), float(v), frame, 2.5)
              for s, v in zip(stamps.tolist(), values.tolist(), strict=True)]
    assert many == single
    m = rclpy_ser.deserialize_message(many[2], FluidPressure)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (1, 500_000_123,
                                                                                frame)
    ns, p = cdr.decode_fluid_pressure_many(many)
    assert ns.tolist() == stamps.tolist() and np.array_equal(p, values, equal_nan=True)
    # mixed layouts (two frames) are decoded message by message, to the same numbers
    ns2, p2 = cdr.decode_fluid_pressure_many(many + single[:1] + [
        cdr.fluid_pressure_cdr(9, 3.0, frame + "x")])
    assert ns2.tolist() == [*stamps.tolist(), 0, 9] and p2[-1] == 3.0
    assert cdr.float64_cdr_many(values) == [cdr.float64_cdr(float(v)) for v in values]
    assert cdr.fluid_pressure_cdr_many([], [], frame) == [] == cdr.float64_cdr_many([])
    with pytest.raises(cdr.CdrError):
        cdr.fluid_pressure_cdr_many([1, 2], [1.0], frame)
    with pytest.raises(cdr.CdrError):
        cdr.decode_fluid_pressure_many([b"\x00\x00\x00\x00" + many[0][4:]])  # big endian


def test_step_stamps() -> None:
    h = 1_000_000
    for k in (0, 1, 7, 123_456):
        assert cdr.step_of_stamp(cdr.stamp_ns_of_step(k, h), h) == k
    assert cdr.step_of_stamp(2_999_999, h) == 3


def test_readme_has_the_table() -> None:
    readme = (Path(topics.__file__).resolve().parents[1] / "README.md").read_text()
    assert topics.markdown_table() in readme
    for spec in topics.TOPICS:
        assert f"`{spec.name}`" in readme
