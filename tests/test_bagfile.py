"""io.bagfile: write real MCAP bags in tmp_path and read them back with rosbags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydraulic_sim_pkg.errors import BagError
from hydraulic_sim_pkg.io.bagfile import (
    FLOAT64,
    FLUID_PRESSURE,
    BagWriter,
    bag_topics,
    float64_cdr,
    fluid_pressure_cdr,
    read_bag,
    read_fluid_pressure,
    typestore,
)
from rosbags.rosbag2 import Reader


def _fluid_pressure(stamp_ns: int, p_pa: float, frame_id: str):
    ts = typestore()
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return ts.types[FLUID_PRESSURE](
        header=ts.types["std_msgs/msg/Header"](
            stamp=ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            frame_id=frame_id,
        ),
        fluid_pressure=p_pa,
        variance=0.0,
    )


@pytest.mark.parametrize("frame_id", ["", "a", "abc", "cylinder/port_a", "abcdefgh", "é/ü"])
def test_fast_cdr_equals_typestore(frame_id: str) -> None:
    ts = typestore()
    stamps = [0, 1, 1_500_000_123, 7_000_000_001]
    values = [101325.0, -1.0, 6.0e7, 1e-300]
    fast = fluid_pressure_cdr(stamps, values, frame_id)
    for stamp, value, raw in zip(stamps, values, fast, strict=True):
        ref = bytes(ts.serialize_cdr(_fluid_pressure(stamp, value, frame_id), FLUID_PRESSURE))
        assert raw == ref
    for value, raw in zip(values, float64_cdr(values), strict=True):
        assert raw == bytes(ts.serialize_cdr(ts.types[FLOAT64](data=value), FLOAT64))


def test_write_read_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "run"
    stamps = np.arange(1000, dtype=np.int64) * 100_000 + 5  # 10 kHz
    p = 1.0e5 + np.sin(np.arange(1000) / 10.0) * 1e6
    with BagWriter(path) as bag:
        bag.add_connection("/cylinder/port_a/pressure", FLUID_PRESSURE)
        bag.add_connection("/valve/command", FLOAT64)
        bag.write_many_raw(
            "/cylinder/port_a/pressure",
            stamps.tolist(),
            fluid_pressure_cdr(stamps, p, "cylinder/port_a"),
        )
        bag.write("/valve/command", 5, typestore().types[FLOAT64](data=0.5))
        bag.write("/cylinder/port_a/pressure", 200_000_000, _fluid_pressure(200_000_000, 3.0, "x"))
        assert bag.topics == {
            "/cylinder/port_a/pressure": FLUID_PRESSURE,
            "/valve/command": FLOAT64,
        }
    # metadata says MCAP, version 9: what ros2 bag play on Jazzy expects
    meta = (path / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta and "version: 9" in meta
    with Reader(path) as reader:
        assert reader.message_count == 1002
    assert bag_topics(path) == {
        "/cylinder/port_a/pressure": FLUID_PRESSURE,
        "/valve/command": FLOAT64,
    }
    data = read_bag(path, ["/valve/command"])
    assert [(s, m.data) for s, m in data["/valve/command"]] == [(5, 0.5)]
    # mixed frame ids -> the slow decoding path; same values
    t, pa = read_fluid_pressure(path)["/cylinder/port_a/pressure"]
    assert np.array_equal(pa, np.append(p, 3.0))
    np.testing.assert_allclose(t, np.append(stamps, 200_000_000) * 1e-9, rtol=0, atol=1e-12)
    msgs = read_bag(path)["/cylinder/port_a/pressure"]
    assert [s for s, _ in msgs][:3] == stamps[:3].tolist()
    assert msgs[0][1].header.frame_id == "cylinder/port_a"


def test_fast_pressure_decoding(tmp_path: Path) -> None:
    path = tmp_path / "fast"
    stamps = np.arange(500, dtype=np.int64) * 1_000_000 + 3_000_000_000
    p = np.linspace(1e5, 2e7, 500)
    with BagWriter(path) as bag:
        bag.add_connection("/a/pressure", FLUID_PRESSURE)
        bag.write_many_raw("/a/pressure", stamps.tolist(), fluid_pressure_cdr(stamps, p, "a"))
    t, pa = read_fluid_pressure(path, ["/a/pressure"])["/a/pressure"]
    assert np.array_equal(pa, p)
    np.testing.assert_allclose(t, stamps * 1e-9, rtol=0, atol=1e-12)


def test_errors_name_bag_and_topic(tmp_path: Path) -> None:
    path = tmp_path / "b"
    with BagWriter(path) as bag:
        bag.add_connection("/x", FLOAT64)
        with pytest.raises(BagError, match="topic /y not registered"):
            bag.write("/y", 0, typestore().types[FLOAT64](data=1.0))
        with pytest.raises(BagError, match="registered twice"):
            bag.add_connection("/x", FLOAT64)
        with pytest.raises(BagError, match="unknown message type"):
            bag.add_connection("/z", "nope_msgs/msg/Nope")
        with pytest.raises(BagError, match="negative stamp"):
            bag.write_raw("/x", -1, float64_cdr([1.0])[0])
        bag.write_raw("/x", 1, float64_cdr([1.0])[0])
    with pytest.raises(BagError, match=r"exists already"):
        BagWriter(path).open()
    with pytest.raises(BagError, match=r"topic /missing not in bag"):
        read_bag(path, ["/missing"])
    with pytest.raises(BagError, match=r"expected sensor_msgs/msg/FluidPressure"):
        read_fluid_pressure(path, ["/x"])
    with pytest.raises(BagError, match="no such bag"):
        read_bag(tmp_path / "nothing")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "metadata.yaml").write_text("this: [is not a bag\n")
    with pytest.raises(BagError, match=str(junk)):
        read_bag(junk)


def test_custom_data_read_from_the_bag_metadata(tmp_path: Path) -> None:
    from hydraulic_sim_pkg.analysis.measurement import from_bag
    from hydraulic_sim_pkg.io.bagfile import bag_custom_data

    path = tmp_path / "run"
    origin = 1_765_000_000_123_456_789  # a wall-clock origin: log time = origin + sim time
    with BagWriter(path) as bag:
        bag.add_connection("/valve/command", FLOAT64)
        bag.add_connection("/sensor/pressure", FLUID_PRESSURE)
        bag.set_custom_data("hydrig.sim_time_origin_ns", str(origin))
        bag.set_custom_data("hydrig.note", "a: b, 'quoted'")
        stamps = [1_000_000 * j for j in range(1, 6)]
        bag.write_many_raw("/valve/command", [origin + s for s in stamps],
                           float64_cdr([0.0, 1.0, 2.0, 3.0, 4.0]))
        bag.write_many_raw("/sensor/pressure", [origin + s for s in stamps],
                           fluid_pressure_cdr(stamps, [1e5] * 5, "sensor"))
    custom = bag_custom_data(path)
    assert custom == {"hydrig.sim_time_origin_ns": str(origin), "hydrig.note": "a: b, 'quoted'"}
    mcap = next(path.glob("*.mcap"))
    assert bag_custom_data(mcap) == custom  # a storage file: the metadata beside it
    run = from_bag(path)  # the Float64 log times less the origin: on the stamps' time base
    np.testing.assert_allclose(run.signals["valve/command"].t, np.arange(5) * 1e-3,
                               atol=1e-12)
    np.testing.assert_allclose(run.signals["cylinder/port_a"].t, np.arange(5) * 1e-3,
                               atol=1e-12)  # /sensor/pressure: the signal it measures
    with BagWriter(tmp_path / "plain") as bag:
        bag.add_connection("/x", FLOAT64)
    assert bag_custom_data(tmp_path / "plain") == {}
    with pytest.raises(BagError, match="no such bag"):
        bag_custom_data(tmp_path / "nothing")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  custom_data: [1, 2]\n")
    with pytest.raises(BagError, match="custom_data is a list"):
        bag_custom_data(bad)


def test_a_bag_without_the_topics_asked_for_reads_none(tmp_path: Path) -> None:
    """rosbags reads every connection when given none: a graph's bag of JointState and
    Float64 topics only (the HIL testbed's) gave ``unreadable messages`` in
    ``hydrig compare --measured BAG`` instead of no FluidPressure."""
    path = tmp_path / "b"
    with BagWriter(path) as bag:
        bag.add_connection("/x", FLOAT64)
        bag.write_raw("/x", 1, float64_cdr([1.0])[0])
    assert read_fluid_pressure(path) == {}
    assert read_bag(path, []) == {}
    assert [m.data for _, m in read_bag(path)["/x"]] == [1.0]


def test_a_graph_bag_read_as_a_measurement_through_the_configs_signals(tmp_path: Path) -> None:
    """``hydrig compare --measured BAG --config hil_testbed.yaml``: the HIL graph's bag has
    no sensor topics, only its components' JointStates and Float64 scalar inputs; with the
    config's ``measured_signals`` a rig signal comes from its component's JointState entry
    and the scalar-input topics that are no rig signal are left out, with notes."""
    from hydraulic_sim_pkg.analysis.measurement import from_bag

    store = typestore()
    js, hdr, tm = (store.types[f"{m}"] for m in ("sensor_msgs/msg/JointState",
                                                   "std_msgs/msg/Header",
                                                   "builtin_interfaces/msg/Time"))
    path = tmp_path / "graph"
    with BagWriter(path) as bag:
        bag.add_connection("/supply_pump/ports", "sensor_msgs/msg/JointState")
        bag.add_connection("/flow_b/q_ref", FLOAT64)
        for j in range(1, 4):
            msg = js(header=hdr(stamp=tm(sec=0, nanosec=j * 1_000_000), frame_id=""),
                     name=["P", "p"], position=np.array([np.nan, 1e5 * j]),
                     velocity=np.array([0.0, np.nan]), effort=np.array([2e5, np.nan]))
            bag.write("/supply_pump/ports", j * 1_000_000, msg)
            bag.write_raw("/flow_b/q_ref", j * 1_000_000, float64_cdr([1e-4])[0])
    plain = from_bag(path)
    assert set(plain.signals) == {"flow_b/q_ref"}
    run = from_bag(path, {"supply/pressure": "supply_pump.p", "valve/command": "command.u"})
    assert set(run.signals) == {"supply/pressure"}
    s = run.signals["supply/pressure"]
    assert s.unit == "Pa"
    np.testing.assert_allclose(s.values, [1e5, 2e5, 3e5])
    np.testing.assert_allclose(s.t, [1e-3, 2e-3, 3e-3], atol=1e-12)  # sim time, from 0
    assert any("/flow_b/q_ref" in n for n in run.notes)
    assert any("entry p of /supply_pump/ports" in n for n in run.notes)


def test_the_graphs_transducer_topic_is_read_as_the_rig_signal_it_measures(tmp_path: Path
                                                                             ) -> None:
    # a bag of the thesis rig's graph: /sensor/pressure (the emulator) is cylinder/port_a by
    # the channel map's topics column (it was a signal 'sensor', which compare refused:
    # "no model signal for measured sensor"); a rig signal's own topic is kept as it is
    from hydraulic_sim_pkg.analysis.measurement import from_bag

    stamps = (np.arange(5) * 1_000_000).tolist()
    path = tmp_path / "graph"
    with BagWriter(path) as bag:
        bag.add_connection("/sensor/pressure", FLUID_PRESSURE)
        bag.write_many_raw("/sensor/pressure", stamps,
                           fluid_pressure_cdr(stamps, [2e5] * 5, "cylinder.p_a"))
    run = from_bag(path)
    assert list(run.signals) == ["cylinder/port_a"]
    assert np.allclose(run.signals["cylinder/port_a"].values, 2e5)
    assert any("/sensor/pressure" in n for n in run.notes)
    both = tmp_path / "both"
    with BagWriter(both) as bag:
        for topic in ("/sensor/pressure", "/cylinder/port_a/pressure"):
            bag.add_connection(topic, FLUID_PRESSURE)
            bag.write_many_raw(topic, stamps, fluid_pressure_cdr(stamps, [3e5] * 5, "x"))
    assert sorted(from_bag(both).signals) == ["cylinder/port_a", "sensor"]


def test_a_rig_signal_the_bag_lacks_is_named(tmp_path: Path) -> None:
    # a graph run with --absent sensor and no driver: no topic of cylinder/port_a; compare
    # went on with the other signals and said nothing of it
    from hydraulic_sim_pkg.analysis.measurement import from_bag

    path = tmp_path / "nodriver"
    with BagWriter(path) as bag:
        bag.add_connection("/valve/command", FLOAT64)
        bag.write_many_raw("/valve/command", [0, 1_000_000], float64_cdr([0.0, 1.0]))
    run = from_bag(path)
    assert list(run.signals) == ["valve/command"]
    missing = [n for n in run.notes if n.startswith("cylinder/port_a: not in the bag")]
    assert len(missing) == 1 and "/sensor/pressure" in missing[0], run.notes


def test_a_drivers_wall_clock_stamps_are_put_on_the_runs_sim_time(tmp_path: Path) -> None:
    # run_rig.sh --absent sensor --record with example_driver.py: the driver stamps with the
    # wall clock, the graph in sim time; read as one, the record was 1.8e9 s long and
    # compare ended in numpy's MemoryError (13 TiB for its grid)
    from hydraulic_sim_pkg.analysis.measurement import from_bag

    origin = 1_798_141_074_293_610_496
    stamps = [1_000_000 * j for j in range(1, 6)]
    path = tmp_path / "driver"
    with BagWriter(path) as bag:
        bag.add_connection("/valve/command", FLOAT64)
        bag.add_connection("/sensor/pressure", FLUID_PRESSURE)
        bag.set_custom_data("hydrig.sim_time_origin_ns", str(origin))
        bag.write_many_raw("/valve/command", [origin + s for s in stamps],
                           float64_cdr([0.0] * 5))
        bag.write_many_raw("/sensor/pressure", [origin + s for s in stamps],
                           fluid_pressure_cdr([origin + s for s in stamps], [1e5] * 5, "drv"))
    run = from_bag(path)
    p = run.signals["cylinder/port_a"]
    np.testing.assert_allclose(p.t, run.signals["valve/command"].t, atol=1e-6)
    assert run.duration < 1.0
    assert any("wall-clock stamps" in n for n in run.notes)
