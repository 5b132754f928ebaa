"""The residual monitor's comparison (nodes.residual.ResidualCore, the code the node runs)
and the stamp clocks (nodes.timebase): fed with an in-process run, no DDS."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydraulic_sim_pkg.nodes.residual import residual_core
from hydraulic_sim_pkg.nodes.timebase import NEITHER, PENDING, SIM, WALL, StampClock

REPO = Path(__file__).resolve().parents[1]
IMPACT = REPO / "hydraulic_sim_pkg" / "config" / "thesis_impact.yaml"
RIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"


def feed(core, result, step: float, measured: np.ndarray, times: np.ndarray,
         offset: float = 0.0) -> np.ndarray:
    """Model batches per exchange step (as cylinder/samples/p_a carries them) interleaved
    with the measured samples, as the node takes them."""
    n_per = round(result.sample_rate["cylinder.p_a"] * step)
    n_steps = len(result.t) - 1
    p_a = result.samples["cylinder.p_a"]
    assert len(p_a) == n_steps * n_per
    errs: list[float] = []
    j = 0
    for k in range(n_steps):
        core.add_model(k * step, result.sample_rate["cylinder.p_a"],
                       p_a[k * n_per:(k + 1) * n_per])
        while j < len(times) and times[j] <= (k + 1) * step:
            core.add_measured(float(times[j]), float(measured[j]) + offset)
            j += 1
        errs += core.compare()
    return np.asarray(errs)


@pytest.fixture(scope="module")
def impact_run():
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    return run(load_config(IMPACT), 1.8, stream=True)  # the sphere lands at ~1.45 s


def test_monitor_stays_below_warning_against_the_emulator_through_the_impact(impact_run):
    r = impact_run
    assert np.max(r["sensor.out"]) > 1.5e7  # the impact: above 150 bar
    core, sensor, topic = residual_core(str(IMPACT))
    assert (sensor, topic) == ("sensor", "cylinder/samples/p_a")
    errs = feed(core, r, 1e-4, r["sensor.out"], r.sample_time("sensor.out"))
    assert core.n == len(r["sensor.out"]) == len(errs) and core.model_gaps == 0
    # what is left is the emulator's noise and quantisation: about one noise floor
    assert 0.5 * core.floor < core.rms < 1.5 * core.floor
    assert core.worst == 0 and core.worst_rms < core.warn
    # against the raw port pressure (what the monitor compared before) it was an alarm
    raw = r.samples["cylinder.p_a"][9::10]  # the port pressure at the output samples' times
    window = np.sqrt(np.convolve((r["sensor.out"] - raw) ** 2, np.ones(1000) / 1000, "valid"))
    assert window.max() > 10 * core.error


def test_monitor_levels_come_from_the_noise_floor_and_an_offset_is_reported():
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    r = run(load_config(RIG), 1.0, stream=True)
    core, _, _ = residual_core(str(RIG))
    # 0.05 bar of white noise through the FIR and a 12-bit converter: ~0.016 bar
    assert 800.0 < core.floor < 3000.0
    assert core.warn == pytest.approx(4 * core.floor) and core.error == pytest.approx(
        10 * core.floor)
    errs = feed(core, r, 1e-3, r["sensor.out"], r.sample_time("sensor.out"), offset=3e5)
    assert core.rms == pytest.approx(3e5, rel=0.02) and np.all(np.abs(errs - 3e5) < 2e4)
    assert core.worst == 2  # an alarm


def test_stamp_clock_tells_wall_from_sim_and_warns_on_neither():
    logs: list[str] = []
    warns: list[str] = []
    clock = StampClock("/sensor/pressure", logs.append, warns.append)
    now = 1.8e9
    # sim time: within the run
    assert clock.classify(2_000_000_000, now, 1.5) == (SIM, 2_000_000_000)
    # wall time before lockstep/start: held; then mapped
    wall = round((now - 0.25) * 1e9)
    assert clock.classify(wall, now, 1.5)[0] == PENDING
    clock.set_start(now - 1.0)
    kind, sim = clock.classify(wall, now, 1.5)
    assert kind == WALL and abs(sim - 750_000_000) < 1000
    # a monotonic-clock stamp (uptime ~ a day), and a clock an hour off: neither
    assert clock.classify(86_400 * 10**9, now, 1.5)[0] == NEITHER
    assert clock.classify(round((now - 3600) * 1e9), now, 1.5)[0] == NEITHER
    assert len(warns) == 1 and "neither clock" in warns[0]  # throttled: one warning
    assert any("wall-clock" in m and "lockstep/start" in m for m in logs)
    assert clock.counts == {SIM: 1, WALL: 1, NEITHER: 2}
