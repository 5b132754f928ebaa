"""Compare: a model against measurements made with and without a hidden effect."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import BAGS_DIR, CONFIG_DIR
from hydraulic_sim_pkg.analysis.compare import command_sequence, compare
from hydraulic_sim_pkg.analysis.identify import CHANNELS
from hydraulic_sim_pkg.analysis.measurement import Series, from_bag, load_measured
from hydraulic_sim_pkg.analysis.synthetic import measure
from hydraulic_sim_pkg.cli import main
from hydraulic_sim_pkg.errors import BagError, ConfigError
from hydraulic_sim_pkg.sim.config import load_config

EXAMPLE = BAGS_DIR / "thesis_hidden_coupling.csv"
EXAMPLE_MAP = BAGS_DIR / "thesis_hidden_coupling_map.yaml"
EXAMPLE_BAG = BAGS_DIR / "thesis_hidden_coupling_bag"


@pytest.fixture(scope="module")
def ident_cfg():
    return load_config(CONFIG_DIR / "thesis_ident.yaml")


@pytest.fixture(scope="module")
def thesis_cfg():
    return load_config(CONFIG_DIR / "thesis_rig.yaml")


@pytest.fixture(scope="module")
def example_comparison(thesis_cfg):
    return compare(load_measured(EXAMPLE, EXAMPLE_MAP), thesis_cfg)


def test_model_without_a_hidden_effect_is_within_the_noise(ident_cfg):
    syn = measure(ident_cfg, {}, offset=0.131, seed=5, channels=CHANNELS)
    c = compare(syn.measured, ident_cfg)
    assert c.metrics["error"] < 1.5, c.metrics["signals"]
    assert c.windows == []
    # the noise floor is what the transducer puts there: 0.05 bar white noise, averaged
    # over the 10 samples of one 1 kHz grid interval, plus 12-bit quantisation
    nf = c.metrics["signals"]["cylinder/port_a"]["noise_floor"]
    assert 0.05 / np.sqrt(10) * 0.8 < nf < 0.05 / np.sqrt(10) * 1.8


def test_shipped_example_shows_where_and_how_the_thesis_model_fails(example_comparison):
    m = example_comparison.metrics
    w = example_comparison.windows
    assert m["error"] > 100
    t = m["timing"]
    assert t["extension_time_s_model"] == pytest.approx(11.0, abs=0.5)
    assert t["extension_time_s_measured"] == pytest.approx(13.0, abs=0.6)
    port_a = [x for x in w if x["signal"] == "cylinder/port_a"]
    assert port_a and all(x["noise_floors"] > 4 for x in port_a)
    # the pressure rises above the model's from the first stage on, during the motion
    motion = [x for x in port_a if x["phase"] == "motion"]
    assert motion and min(x["t_start"] for x in motion) < 2.0
    assert any(x["peak"] > 50 for x in port_a)  # bar: the relief opens early in the data
    phases = m["signals"]["cylinder/port_a"]["rmse_by_phase"]
    assert phases["rest"] < 0.05 and phases["motion"] > 10  # bar


def test_windows_without_signatures_are_the_same_windows(example_comparison):
    """The diagnosis asks only which windows are still open (``signatures=False``): the
    same windows, field for field, as compare's, less the signature."""
    from hydraulic_sim_pkg.analysis.compare import failure_windows

    c = example_comparison
    bare = failure_windows(c.evaluation, c.labels, signatures=False)
    assert len(c.windows) > 3
    assert bare == [{k: v for k, v in w.items() if k != "signature"} for w in c.windows]


def test_bag_and_logger_file_of_the_same_run_compare_alike(thesis_cfg, example_comparison):
    from_b = compare(from_bag(EXAMPLE_BAG), thesis_cfg)
    a = example_comparison.metrics["signals"]["cylinder/port_a"]
    b = from_b.metrics["signals"]["cylinder/port_a"]
    assert b["rmse"] == pytest.approx(a["rmse"], rel=0.02)
    assert from_b.metrics["timing"]["extension_time_s_measured"] == pytest.approx(
        example_comparison.metrics["timing"]["extension_time_s_measured"], abs=0.01)


def test_time_axes_aligned_by_cross_correlation_without_a_command(thesis_cfg):
    syn = measure(thesis_cfg, {}, offset=0.0, seed=2, channels=("cylinder/port_a",))
    # shift the record: the logger started 0.3 s before the model's t = 0
    s = syn.measured.signals["cylinder/port_a"]
    syn.measured.signals["cylinder/port_a"] = Series(s.t + 0.3, s.values, s.unit)
    c = compare(syn.measured, thesis_cfg)
    assert c.metrics["time_offset_s"] == pytest.approx(0.3, abs=2e-3)
    assert c.metrics["signals"]["cylinder/port_a"]["r2"] > 0.999


def test_command_replay_keeps_the_switching_times():
    t = np.arange(0, 1.0, 1e-4)
    u = np.where((t >= 0.25) & (t < 0.6), 10.0, 0.0) + np.where(t >= 0.8, -4.0, 0.0)
    times, values = command_sequence(Series(t, u, "V"))
    assert values == [0.0, 10.0, 0.0, -4.0]
    assert times[1:] == pytest.approx([0.25, 0.6, 0.8], abs=1e-9)


def test_compare_command_line_prints_metrics_as_json(tmp_path, capsys):
    rc = main(["compare", "--measured", str(EXAMPLE), "--map", str(EXAMPLE_MAP), "--config",
               str(CONFIG_DIR / "thesis_rig.yaml"), "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["signals"]) == {"cylinder/port_a", "cylinder/position"}
    for key in ("rmse", "nrmse", "fit_percent", "r2", "max_error"):
        assert key in out["signals"]["cylinder/port_a"]
    assert (tmp_path / "ledger.jsonl").read_text().count("\n") == 1


def test_a_bag_without_pressure_or_scalars_is_refused_by_name(tmp_path):
    from hydraulic_sim_pkg.io.bagfile import BagWriter

    with BagWriter(tmp_path / "empty") as bag:
        bag.add_connection("/other", "std_msgs/msg/String")
    with pytest.raises(BagError, match="no FluidPressure or Float64"):
        from_bag(tmp_path / "empty")


def test_a_measurement_missing_the_compared_signal_is_refused(thesis_cfg):
    syn = measure(thesis_cfg, {}, offset=0.0, seed=2, channels=("valve/command",))
    with pytest.raises(ConfigError, match="nothing to compare"):
        compare(syn.measured, thesis_cfg)


def test_compare_reports_the_models_numerical_error_against_a_finer_step():
    # data from a 0.1 ms model with the logger off the 1 ms grid: the 1 ms model's residual
    # is mostly its own discretisation, and compare says so instead of calling it physics
    path = CONFIG_DIR / "thesis_ident.yaml"
    truth = load_config(path, ["exchange_step=1e-4"])
    syn = measure(truth, {}, offset=0.1234, seed=5, channels=CHANNELS)
    coarse = compare(syn.measured, load_config(path))
    m = coarse.metrics
    assert m["numerical_error"] > 5.0
    assert m["numerical_error"] > 0.5 * m["error"]
    assert any("discretisation" in n for n in m["notes"])
    fine = compare(syn.measured, truth)
    assert fine.metrics["error"] < 1.5


def _analogue(u: np.ndarray, rng: np.random.Generator, noise: float = 2e-3,
              gain: float = 1.0005) -> np.ndarray:
    """A command logged through an analogue input: a slight gain error (so 10 V reads
    10.005 V), white noise, and 12-bit quantisation over +-10.24 V."""
    lsb = 20.48 / 4096
    return np.round((gain * u + rng.normal(0.0, noise, u.size)) / lsb) * lsb


def test_a_noisy_logged_command_replays_as_its_clean_levels():
    t = np.arange(0, 1.0, 1e-4)
    u = np.where((t >= 0.25) & (t < 0.6), 10.0, 0.0) + np.where(t >= 0.8, -4.0, 0.0)
    noisy = _analogue(u, np.random.default_rng(3))
    assert noisy.max() > 10.0  # beyond the range: clipped, not refused
    times, values = command_sequence(Series(t, noisy, "V"))
    assert len(values) == 4
    assert values == pytest.approx([0.0, 10.0, 0.0, -4.0], abs=5e-3)
    assert values[0] == 0.0 and values[2] == 0.0  # closed centre exactly
    assert times[1:] == pytest.approx([0.25, 0.6, 0.8], abs=1.5e-4)


def test_compare_with_a_noisy_command_channel_and_no_quiet_phase(ident_cfg):
    syn = measure(ident_cfg, {}, offset=0.131, seed=5, channels=CHANNELS)
    cmd = syn.measured.signals["valve/command"]
    clean = compare(syn.measured, ident_cfg)
    syn.measured.signals["valve/command"] = Series(
        cmd.t, _analogue(cmd.values, np.random.default_rng(4)), "V")
    noisy = compare(syn.measured, ident_cfg)
    assert noisy.metrics["error"] < 1.5
    assert noisy.metrics["error"] == pytest.approx(clean.metrics["error"], rel=0.15)
    notes = " ".join(noisy.metrics["notes"])
    assert "channel valve/command" in notes and "clipped" in notes  # a fact of the file
    # the record starts after the command: no quiet phase; the noise floor still comes out
    # as the transducer's (robust estimate over the whole record)
    late = {k: Series(s.t[s.t > 1.2] - 1.2, s.values[s.t > 1.2], s.unit)
            for k, s in syn.measured.signals.items()}
    nf_clean = clean.metrics["signals"]["cylinder/port_a"]["noise_floor"]
    from hydraulic_sim_pkg.analysis.compare import prepare
    from hydraulic_sim_pkg.analysis.measurement import MeasuredRun
    target = prepare(MeasuredRun("late", late), ident_cfg)
    assert any("robust" in n for n in target.notes)
    assert 0.6 * nf_clean < target.noise["cylinder/port_a"] / 1e5 < 1.6 * nf_clean


def test_a_pressure_input_clipped_at_its_range_end_is_reported_and_left_out(ident_cfg):
    # a transducer whose offset pushes tank pressure below its lower range end: the logger
    # holds that one value, noiseless, through the quiet phase and every low-pressure phase;
    # its flat quiet phase must not become a zero noise floor (1e18 noise floors of error
    # were seen), and the held samples are facts of the file, not model error. The range
    # end is the config's transducer's (here raised to the record's 20th percentile)
    import copy

    from hydraulic_sim_pkg.analysis.compare import clipped_spans, input_range, prepare
    from hydraulic_sim_pkg.sim.config import RigConfig
    from hydraulic_sim_pkg.units import P_ATM

    syn = measure(ident_cfg, {}, offset=0.131, seed=5, channels=CHANNELS)
    clean = prepare(syn.measured, ident_cfg)
    s = syn.measured.signals["cylinder/port_a"]
    low = float(np.percentile(s.values, 20))
    raw = copy.deepcopy(ident_cfg.raw)
    raw["components"]["sensor"]["range_min"] = low - P_ATM  # gauge, as the config says it
    cfg = RigConfig(raw, ident_cfg.source)
    limits = input_range(cfg, "cylinder/port_a", "Pa", {"cylinder/port_a": "sensor:sensor"})
    assert limits[0] == pytest.approx(low) and limits[1] == pytest.approx(P_ATM + 600e5)
    clipped = np.maximum(s.values, low)
    spans = clipped_spans(clipped, limits)
    assert any(s.t[a] < 0.2 < s.t[b - 1] for a, b, _ in spans), "the quiet phase is held"
    assert not clipped_spans(clipped, input_range(ident_cfg, "cylinder/port_a", "Pa", {
        "cylinder/port_a": "sensor:sensor"})), "held inside the -1..600 bar range: not clipped"
    noisy = np.random.default_rng(1).normal(0.0, 1.0, 10_000)
    assert not clipped_spans(noisy, (-1.0, 1.0, 1e-3)), "a noisy signal has no held runs"
    syn.measured.signals["cylinder/port_a"] = Series(s.t, clipped, s.unit)
    target = prepare(syn.measured, cfg)
    notes = " ".join(target.notes)
    assert "channel cylinder/port_a" in notes and "clipped at its range end" in notes
    nf = target.noise["cylinder/port_a"]
    assert 0.5 * clean.noise["cylinder/port_a"] < nf < 2.0 * clean.noise["cylinder/port_a"]
    obs = target.observed["cylinder/port_a"]
    # (the emulated transducer itself reads its lower range end near 0 bar: those few
    # samples are left out of the clean record too)
    assert np.isnan(obs).sum() > np.isnan(clean.observed["cylinder/port_a"]).sum() + 500
    assert np.mean(obs[np.isfinite(obs)] <= low * 1.001) < 0.02  # what is left is above it


def test_a_graph_bag_held_at_ambient_before_the_pump_builds_up_is_not_clipped(tmp_path,
                                                                             capsys):
    # the HIL graph's bag holds the model's own port pressures: exactly 101325 Pa until the
    # pump builds up (0.57 s on the supply, 0.65 s at workport B). That is inside the
    # pressure inputs' -1..600 bar range: not clipped, nothing left out, and the build-up
    # delay is measured (was: ~600 samples left out per channel, the delay None)
    from hydraulic_sim_pkg.io.bagfile import BagWriter, typestore
    from hydraulic_sim_pkg.sim.runner import run

    cfg_path = CONFIG_DIR / "hil_testbed.yaml"
    res = run(load_config(cfg_path), 1.5)
    store = typestore()
    js, hdr, tm = (store.types[m] for m in ("sensor_msgs/msg/JointState",
                                             "std_msgs/msg/Header", "builtin_interfaces/msg/Time"))
    bag = tmp_path / "hil"
    series = {"supply_pump": ("p", res["supply_pump.p"]), "pump_b": ("p", res["pump_b.p"]),
              "valve_command": ("u", res["valve_command.u"])}
    assert res["supply_pump.p"][1] == res["pump_b.p"][1] == 101325.0
    with BagWriter(bag) as w:
        for comp in series:
            w.add_connection(f"/{comp}/ports", "sensor_msgs/msg/JointState")
        for k in range(1, res.t.size):  # the graph stamps step k's outputs at k h
            ns = round(res.t[k] * 1e9)
            for comp, (entry, y) in series.items():
                msg = js(header=hdr(stamp=tm(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
                         name=[entry], position=np.array([y[k]]), velocity=np.array([np.nan]),
                         effort=np.array([np.nan]))
                w.write(f"/{comp}/ports", ns, msg)
    out = tmp_path / "cmp"
    assert main(["compare", "--measured", str(bag), "--config", str(cfg_path), "--out",
                 str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert not [n for n in summary["notes"] if "clipped at its range end" in n]
    delay = summary["timing"]["buildup_delay_s_measured"]
    assert delay is not None and delay == pytest.approx(
        summary["timing"]["buildup_delay_s_model"], abs=2e-3)


def test_a_gap_in_the_logged_samples_is_reported_and_left_out(ident_cfg):
    # a logger that lost 0.2 s of samples (a buffer, a paused recording): the comparison
    # must not interpolate a straight line across the gap as if it had been measured
    from hydraulic_sim_pkg.analysis.compare import prepare, sample_gaps

    syn = measure(ident_cfg, {}, offset=0.131, seed=5, channels=CHANNELS)
    clean = prepare(syn.measured, ident_cfg)
    t = syn.measured.signals["cylinder/port_a"].t
    keep = (t < 1.0) | (t >= 1.2)
    for name, s in list(syn.measured.signals.items()):
        syn.measured.signals[name] = Series(s.t[keep], s.values[keep], s.unit)
    assert [(round(a, 3), round(b, 3)) for _, a, b in sample_gaps(t[keep], 2e-3)] == [
        (round(float(t[~keep][0] - (t[1] - t[0])), 3), round(float(t[keep & (t >= 1.2)][0]), 3))]
    assert not sample_gaps(np.delete(t, 500), 2e-3), "one missing sample is interpolated"
    target = prepare(syn.measured, ident_cfg)
    notes = " ".join(target.notes)
    assert "channel cylinder/port_a" in notes and "missing in 1 gap(s)" in notes
    g = target.grid
    for name in target.names:
        obs = target.observed[name]
        assert np.isnan(obs[(g > 1.0) & (g < 1.2)]).all()
        outside = (g < 0.99) | (g > 1.21)
        assert np.array_equal(np.isnan(obs[outside]), np.isnan(clean.observed[name][outside]))


def test_a_noise_free_channel_gets_a_converters_noise_floor_not_zero(ident_cfg):
    # noise-free data (a model's own output, a graph bag of the ports): the position's
    # record has no noise at all, its robust floor is ~1e-18 m, and every error read as
    # 1e10+ noise floors (seen on a graph bag: 6.86e10); no record is finer than a 24-bit
    # converter over its span
    syn = measure(ident_cfg, {"sensor_offset": {"offset": 2e5}}, noise=0.0,
                  position_noise=0.0, seed=3, channels=CHANNELS)
    c = compare(syn.measured, ident_cfg)
    pos = syn.measured.signals["cylinder/position"].values
    finest = float(np.ptp(pos)) * 2.0 ** -24 / np.sqrt(12.0)
    assert c.evaluation.target.noise["cylinder/position"] == pytest.approx(finest, rel=0.05)
    assert [n for n in c.metrics["notes"] if "below a 24-bit converter" in n]
    assert c.metrics["signals"]["cylinder/position"]["error_noise_floors"] < 1e5


def test_a_command_switch_inside_a_gap_is_reported_and_replayed_in_its_middle(ident_cfg):
    # the logger lost 0.2 s of every channel around the valve's opening at 1.0 s: the
    # switching time is known only to lie in the gap; replayed at the first sample after it
    # the model would open up to 0.2 s late without a word
    from hydraulic_sim_pkg.analysis.compare import changes_in_gaps, command_sequence, prepare

    syn = measure(ident_cfg, {}, offset=0.131, seed=5, channels=CHANNELS)
    cmd0 = syn.measured.signals["valve/command"]
    on = float(cmd0.t[np.argmax(cmd0.values > 5.0)])  # the opening, first sample at 10 V
    t = syn.measured.signals["cylinder/port_a"].t
    keep = (t < on - 0.05) | (t >= on + 0.15)
    for name, s in list(syn.measured.signals.items()):
        syn.measured.signals[name] = Series(s.t[keep], s.values[keep], s.unit)
    cmd = syn.measured.signals["valve/command"]
    (_, a, b, v0, v1), = changes_in_gaps(cmd)
    assert a < on < b and (v0, v1) == (0.0, 10.0)
    times, values = command_sequence(cmd)
    k = values.index(10.0)
    assert times[k] == pytest.approx((a + b) / 2) and abs(times[k] - on) < (b - a) / 2
    notes = " ".join(prepare(syn.measured, ident_cfg).notes)
    assert "changed from 0 to 10 V inside a gap" in notes, notes
    # without a gap nothing is said and the switch stays at its first sample
    assert changes_in_gaps(cmd0) == []
    assert command_sequence(cmd0)[0][1] == pytest.approx(on)
