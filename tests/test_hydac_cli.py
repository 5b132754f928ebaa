"""hydrig hydac inspect / to-bag, the channel map, and the bag read back with rosbags."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydac_helpers import GOOD, text_file, write_rig_file
from hydraulic_sim_pkg.cli import main
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.io.bagfile import read_bag, read_fluid_pressure, typestore
from hydraulic_sim_pkg.io.channel_map import load_channel_map, map_channels
from hydraulic_sim_pkg.io.hydac import read_hydac
from hydraulic_sim_pkg.io.hydac_bag import stamps_ns
from rosbags.rosbag2 import Reader

from hydraulic_sim_pkg import units


def test_inspect_json_via_main(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = text_file(tmp_path / "a.csv", GOOD + "0,0006;18,")
    assert main(["hydac", "inspect", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] == 6 and out["sample_rate_hz"] == pytest.approx(1e4)
    assert out["duration_s"] == pytest.approx(5e-4)
    assert out["dialect"]["separator"] == ";" and out["dialect"]["decimal"] == ","
    p1 = out["channels"][0]
    assert (p1["label"], p1["unit"], p1["si_unit"], p1["gauge"]) == ("A: P1", "bar", "Pa", True)
    assert p1["min"] == pytest.approx(12.5) and p1["max_si"] == pytest.approx(17.5e5)
    assert out["serial_number"] == "12345678"
    assert len(out["repairs"]) == 1 and "dropped the last line" in out["repairs"][0]


def test_inspect_text_and_error_exit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = text_file(tmp_path / "a.csv", GOOD)
    assert main(["hydac", "inspect", str(path)]) == 0
    text = capsys.readouterr().out
    assert "A: P1" in text and "10000 Hz" in text
    bad = text_file(tmp_path / "b.csv", GOOD.replace("13,5", "x"))
    assert main(["hydac", "inspect", str(bad)]) == 1
    assert f"{bad}:10" in capsys.readouterr().err


def test_inspect_json_via_installed_hydrig(tmp_path: Path) -> None:
    exe = shutil.which("hydrig") or str(Path(sys.executable).with_name("hydrig"))
    path = text_file(tmp_path / "a.csv", GOOD)
    done = subprocess.run(
        [exe, "hydac", "inspect", str(path), "--json"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert [c["name"] for c in out["channels"]] == ["P1", "Temp"]


def test_to_bag_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.csv"
    write_rig_file(path, n=400)
    cmap = tmp_path / "map.yaml"
    cmap.write_text(
        "channels:\n  P1: cylinder/port_a\n  Temp: tank/temperature\n  s: cylinder/stroke\n"
    )
    bag = tmp_path / "bag"
    assert main(["hydac", "to-bag", str(path), str(bag), "--map", str(cmap)]) == 0
    assert "/cylinder/port_a/pressure" in capsys.readouterr().out
    m = read_hydac(path)
    stamps = stamps_ns(m)
    with Reader(bag) as reader:
        assert reader.message_count == 3 * 400
        assert {c.topic: c.msgtype for c in reader.connections} == {
            "/cylinder/port_a/pressure": "sensor_msgs/msg/FluidPressure",
            "/tank/temperature": "std_msgs/msg/Float64",
            "/cylinder/stroke": "std_msgs/msg/Float64",
        }
        # deserialise with rosbags itself, independent of bagfile's fast decoding
        conn = next(c for c in reader.connections if c.topic == "/cylinder/port_a/pressure")
        msgs = [
            (t, typestore().deserialize_cdr(raw, conn.msgtype))
            for _, t, raw in reader.messages(connections=[conn])
        ]
    assert [t for t, _ in msgs] == stamps.tolist()
    head = msgs[0][1].header
    assert head.frame_id == "cylinder/port_a"
    assert head.stamp.sec * 10**9 + head.stamp.nanosec == stamps[0]
    p_abs = np.array([msg.fluid_pressure for _, msg in msgs])
    np.testing.assert_array_equal(p_abs, m.channel("P1").values + units.P_ATM)
    t, p = read_fluid_pressure(bag, relative=True)["/cylinder/port_a/pressure"]
    np.testing.assert_array_equal(p, p_abs)
    np.testing.assert_allclose(t, m.time, rtol=0, atol=1e-9)
    temp = read_bag(bag, ["/tank/temperature"])["/tank/temperature"]
    np.testing.assert_array_equal([msg.data for _, msg in temp], m.channel("Temp").values)
    assert [s for s, _ in temp] == stamps.tolist()


def test_default_map_first_pressure(tmp_path: Path) -> None:
    m = read_hydac(text_file(tmp_path / "a.csv", GOOD.replace("A: P1", "B: p_rod")))
    mapped = map_channels(load_channel_map(), m)
    assert [(x.channel.info.label, x.signal) for x in mapped] == [("B: p_rod", "cylinder/port_a")]
    bag = tmp_path / "bag"
    assert main(["hydac", "to-bag", str(tmp_path / "a.csv"), str(bag)]) == 0
    assert list(read_fluid_pressure(bag)) == ["/cylinder/port_a/pressure"]


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("channels: [P1]\n", "channels"),
        ("channels:\n  P1: Cylinder A\n", "channels.P1"),
        ("channels:\n  P1: a/b\n  P2: a/b\n", "channels.P2"),
        ("chanels:\n  P1: a\n", "chanels"),
        ("first_pressure: 3\n", "first_pressure"),
        ("channels:\n  P9: cylinder/port_b\n", "channels.P9"),
    ],
)
def test_bad_map_names_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "map.yaml"
    path.write_text(text)
    m = read_hydac(text_file(tmp_path / "a.csv", GOOD))
    with pytest.raises(ConfigError) as info:
        map_channels(load_channel_map(path), m)
    assert info.value.source == str(path) and info.value.key == key
    assert str(path) in str(info.value) and key in str(info.value)


def test_unparsable_map(tmp_path: Path) -> None:
    path = tmp_path / "map.yaml"
    path.write_text("channels: {P1: [\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_channel_map(path)
