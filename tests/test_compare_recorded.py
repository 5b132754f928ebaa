"""compare --model BAG: the model's recorded run against a HYDAC logger file of the same run,
with clocks of their own (offset, drift), and the bad inputs that must be refused by name."""

from __future__ import annotations

import calendar
import json
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIG_DIR
from graph_helpers import launch_to_end
from hydraulic_sim_pkg.cli import main
from hydraulic_sim_pkg.errors import BagError, ConfigError
from hydraulic_sim_pkg.io.bagfile import BagWriter, float64_cdr, fluid_pressure_cdr
from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac
from hydraulic_sim_pkg.units import P_ATM

CONFIG = CONFIG_DIR / "thesis_rig.yaml"
GRAPH_DURATION = 2.5  # s: the valve opens at 0.5 s, the pressure builds up, the rod moves
LOGGER_START = datetime(2026, 12, 14, 9, 26, 53, 120000)  # the logger's own clock
EPOCH = datetime(2026, 12, 14, 10, 0, 0)  # the wall clock of a bag stamped in wall time


def write_logger_file(path: Path, res, first_sample: float, drift_ppm: float = 0.0,
                      start: datetime = LOGGER_START, command: bool = False) -> float:
    """The in-process run's 10 kHz transducer samples as a HYDAC export whose first sample is
    at model time ``first_sample``, on a clock running ``drift_ppm`` fast; returns the model
    time of its first sample."""
    t_raw = res.sample_time("sensor.raw")
    p_raw = res.samples["sensor.raw"]
    n = int((t_raw[-1] - first_sample) * 1e4 * (1 + drift_ppm * 1e-6)) - 1
    t_log = np.arange(n) * 1e-4  # the logger's clock
    t_model = first_sample + t_log / (1.0 + drift_ppm * 1e-6)
    p = np.interp(t_model, t_raw, p_raw)
    chans = [ChannelSpec("P1", "bar", p - P_ATM, logger_id="A", decimals=4)]
    if command:  # the valve's input during [t_k, t_k+1) is u[k]
        u = res.signals["command.u"]
        idx = np.clip(np.floor(t_model / 1e-3 + 1e-6).astype(int), 0, u.size - 1)
        chans.append(ChannelSpec("U", "V", u[idx], logger_id="D", decimals=3))
    write_hydac(path, t_log, chans, start_time=start, time_decimals=4, sample_period=1e-4)
    return first_sample


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("recorded")
    bag = tmp / "run"
    launch_to_end(CONFIG, tmp / "logs", "--duration", str(GRAPH_DURATION), "--record", str(bag),
                  timeout=120)
    return bag


@pytest.fixture(scope="module")
def full_run():
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    return run(load_config(CONFIG))


@pytest.mark.ros
def test_recorded_graph_against_a_logger_with_its_own_clock(graph_bag, tmp_path,
                                                             capsys) -> None:
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    res = run(load_config(CONFIG), GRAPH_DURATION, stream=True)
    log = tmp_path / "logger.csv"
    t_first = write_logger_file(log, res, res.sample_time("sensor.raw")[2347])  # 0.2348 s
    out = tmp_path / "cmp"
    rc = main(["compare", "--model", str(graph_bag), "--measured", str(log), "--out",
               str(out), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert (out / f"compare-{summary['config_hash']}.npz").is_file()  # for the report
    al = summary["alignment"]
    assert al["model_clock"] == "sim time" and "cross-correlation" in al["method"]
    assert al["topics"]["cylinder/port_a"] == "/sensor/pressure"
    assert abs(summary["time_offset_s"] - t_first) < 1e-4  # within one logger sample
    # the same run on both sides: what is left is the noise, nothing above it
    assert summary["error"] < 1.0
    assert summary["failure_windows"] == []
    assert set(summary["signals"]["cylinder/port_a"]["rmse_by_phase"]) >= {"rest", "build-up"}
    entry = json.loads((out / "ledger.jsonl").read_text().splitlines()[-1])
    assert entry["model_bag"] == str(graph_bag) and "alignment" in entry


def test_recorded_bag_reads_its_time_origin_from_the_metadata(graph_bag) -> None:
    """The recorder's log times are the run's wall-clock origin + sim time: the origin is
    read from the bag's custom_data, so the valve command (Float64, log time only) lands on
    the same sim-time base as the transducer's stamps (before, the origin read as 0 and the
    command sat 1.7e9 s after the pressure)."""
    import yaml
    from hydraulic_sim_pkg.analysis.measurement import from_bag
    from hydraulic_sim_pkg.io.bagfile import bag_custom_data

    meta = yaml.safe_load((graph_bag / "metadata.yaml").read_text())
    custom = bag_custom_data(graph_bag)
    assert custom == {k: str(v) for k, v in
                      meta["rosbag2_bagfile_information"]["custom_data"].items()}
    assert int(custom["hydrig.sim_time_origin_ns"]) > 1.7e18
    run = from_bag(graph_bag)
    cmd, p = run.signals["valve/command"], run.signals["cylinder/port_a"]
    n = round(GRAPH_DURATION / 1e-3)
    assert cmd.t.size == n
    np.testing.assert_allclose(cmd.t, np.arange(n) * 1e-3, atol=1e-9)  # steps 1 .. n
    assert abs(p.t[0]) < 1e-9 and abs(p.t[-1] - cmd.t[-1]) < 1e-3
    assert cmd.values[int(0.6 / 1e-3)] == 10.0  # the step at 0.5 s, at its sim time


def write_wall_clock_bag(path: Path, res) -> None:
    """The in-process run as a bag stamped in wall-clock time (EPOCH + sim time)."""
    base = calendar.timegm(EPOCH.timetuple()) * 10**9
    t_out = res.sample_time("sensor.out")
    stamps = base + np.round(t_out * 1e9).astype(np.int64)
    with BagWriter(path) as bag:
        bag.add_connection("/sensor/pressure", "sensor_msgs/msg/FluidPressure")
        bag.add_connection("/valve/command", "std_msgs/msg/Float64")
        for s, raw in zip(stamps.tolist(), fluid_pressure_cdr(stamps, res.samples["sensor.out"],
                                                              "cylinder.p_a"), strict=True):
            bag.write_raw("/sensor/pressure", s, raw)
        cmd = base + np.round(res.t[1:] * 1e9).astype(np.int64)
        for s, raw in zip(cmd.tolist(), float64_cdr(res.signals["command.u"][1:]), strict=True):
            bag.write_raw("/valve/command", s, raw)


def test_clock_drift_of_100_ppm_is_found_and_corrected(full_run, tmp_path) -> None:
    from hydraulic_sim_pkg.analysis.recorded import compare_recorded, load_logger

    bag = tmp_path / "wall"
    write_wall_clock_bag(bag, full_run)
    log = tmp_path / "drifting.csv"
    # the logger's clock reads 0.35 s late against the bag's and runs 100 ppm fast
    t_first = 0.3001
    write_logger_file(log, full_run, t_first, drift_ppm=100.0,
                      start=EPOCH + timedelta(seconds=t_first - 0.35))
    comp = compare_recorded(bag, load_logger(log))
    m = comp.metrics
    assert m["alignment"]["model_clock"] == "wall clock"
    assert m["alignment"]["method"].startswith("wall clocks")
    assert m["clock_drift_ppm"] == pytest.approx(100.0, abs=10.0)
    assert m["alignment"]["drift_resolution_ppm"] < 10.0  # 0.1 ms over 13.7 s
    assert not any("not significant" in n for n in m["notes"])
    # wall-clock model time counts from the bag's first stamp (sim time 1 ms)
    assert abs(m["time_offset_s"] - (t_first - 1e-3)) < 1e-4
    assert m["error"] < 1.5  # corrected: at the noise floor
    fixed = compare_recorded(bag, load_logger(log), drift=False)
    assert fixed.metrics["error"] > 2.0 * m["error"]  # uncorrected, the drift shows


def test_a_bag_without_the_mapped_topics_is_refused_by_topic(tmp_path, full_run) -> None:
    from hydraulic_sim_pkg.analysis.recorded import compare_recorded, load_logger

    bag = tmp_path / "other"
    with BagWriter(bag) as w:
        w.add_connection("/rig2/temperature", "std_msgs/msg/Float64")
        w.write_raw("/rig2/temperature", 1, float64_cdr(np.array([1.0]))[0])
    log = tmp_path / "log.csv"
    write_logger_file(log, full_run, 0.2)
    with pytest.raises(BagError) as info:
        compare_recorded(bag, load_logger(log))
    text = str(info.value)
    assert "/sensor/pressure" in text and "/rig2/temperature" in text and "cylinder/port_a" in text


def test_no_overlap_in_time_names_both_ranges(tmp_path, full_run) -> None:
    from hydraulic_sim_pkg.analysis.recorded import compare_recorded, load_logger

    bag = tmp_path / "wall"
    write_wall_clock_bag(bag, full_run)
    log = tmp_path / "later.csv"
    write_logger_file(log, full_run, 0.2, start=EPOCH + timedelta(hours=1))
    with pytest.raises(ConfigError, match="no overlap in time") as info:
        compare_recorded(bag, load_logger(log))
    text = str(info.value)
    assert "2026-12-14 10:00:00.001 UTC" in text and "2026-12-14 11:00:00.000 UTC" in text


def test_topic_column_of_the_channel_map(tmp_path) -> None:
    from hydraulic_sim_pkg.io.channel_map import load_channel_map

    default = load_channel_map(None)
    assert default.topics["cylinder/port_a"][:2] == ("sensor/samples/raw", "sensor/pressure")
    assert default.topics["cylinder/position"][0] == "cylinder/ports:x"
    bad = tmp_path / "map.yaml"
    bad.write_text("channels: {P1: cylinder/port_a}\ntopics: {cylinder/port_a: 'not a topic'}\n")
    with pytest.raises(ConfigError, match=r"topics\.cylinder/port_a"):
        load_channel_map(bad)


def test_the_valve_command_is_the_common_event_when_both_hold_it(tmp_path, full_run) -> None:
    from hydraulic_sim_pkg.analysis.recorded import compare_recorded, load_logger

    bag = tmp_path / "wall"
    write_wall_clock_bag(bag, full_run)
    log = tmp_path / "with_command.csv"
    write_logger_file(log, full_run, 0.2, command=True, start=EPOCH + timedelta(hours=-3))
    map_file = tmp_path / "map.yaml"
    map_file.write_text("channels: {P1: cylinder/port_a, U: valve/command}\n")
    comp = compare_recorded(bag, load_logger(log, map_file), map_path=map_file)
    m = comp.metrics
    # the logger's clock is 3 h off, so the clocks are not used: the command's change is
    assert "valve command" in m["alignment"]["method"]
    assert m["alignment"]["topics"]["valve/command"] == "/valve/command"
    assert abs(m["time_offset_s"] - (0.2 - 1e-3)) < 1e-4
    assert m["error"] < 1.5


def test_a_second_bag_as_the_measurement(tmp_path, full_run) -> None:
    from hydraulic_sim_pkg.analysis.recorded import compare_recorded, load_logger

    bag = tmp_path / "wall"
    write_wall_clock_bag(bag, full_run)
    measured = load_logger(bag)  # through the topic column, its wall clock kept
    assert set(measured.run.signals) == {"cylinder/port_a", "valve/command"}
    assert measured.start_ns == calendar.timegm(EPOCH.timetuple()) * 10**9 + 1_000_000
    m = compare_recorded(bag, measured).metrics
    assert abs(m["time_offset_s"]) < 1e-6 and m["error"] < 1e-3


def test_a_bag_mixing_wall_clock_and_sim_time_is_refused_by_topic(tmp_path, full_run) -> None:
    from hydraulic_sim_pkg.analysis.recorded import read_recorded

    bag = tmp_path / "mixed"
    t_out = full_run.sample_time("sensor.out")[:100]
    wall = calendar.timegm(EPOCH.timetuple()) * 10**9 + np.round(t_out * 1e9).astype(np.int64)
    sim = np.round(t_out * 1e9).astype(np.int64)
    with BagWriter(bag) as w:  # a driver stamping wall time, the model's command in sim time
        w.add_connection("/sensor/pressure", "sensor_msgs/msg/FluidPressure")
        w.add_connection("/valve/command", "std_msgs/msg/Float64")
        for s, raw in zip(wall.tolist(), fluid_pressure_cdr(wall, np.full(100, 2e5), "p_a"),
                          strict=True):
            w.write_raw("/sensor/pressure", s, raw)
        for s, raw in zip(sim.tolist(), float64_cdr(np.zeros(100)), strict=True):
            w.write_raw("/valve/command", s, raw)
    with pytest.raises(BagError, match="/sensor/pressure stamped in wall-clock time but "
                       "/valve/command in sim time"):
        read_recorded(bag, None, ["cylinder/port_a", "valve/command"])
