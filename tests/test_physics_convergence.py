"""Numerical convergence of the lockstep/TLM scheme and stability of one-step line delays."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.metrics import summarize
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM

RIG = CONFIG_DIR / "thesis_rig.yaml"


def _figures(res) -> tuple[float, float]:
    m = summarize(res)
    x, pa = res.signals["cylinder.x"], res.signals["cylinder.p_a"]
    mid = (x > 0.15) & (x < 0.25)
    return m["extension_time_s"], float(np.median(pa[mid]) - P_ATM)


@pytest.fixture(scope="module")
def reference():
    return _figures(run(load_config(RIG)))


@pytest.mark.parametrize("overrides", [
    ["exchange_step=5.0e-4"],
    ["cylinder.substeps=2"],
    ["exchange_step=5.0e-4", "cylinder.substeps=2"],
], ids=["half_exchange_step", "half_cylinder_step", "both_halved"])
def test_halving_the_steps_moves_the_results_by_less_than_1_percent(reference, overrides):
    t_ref, p_ref = reference
    t_ext, p_mid = _figures(run(load_config(RIG, overrides)))
    d_t = abs(t_ext - t_ref) / t_ref
    d_p = abs(p_mid - p_ref) / p_ref
    print(f"\n{overrides}: extension {t_ext:.4f} s (ref {t_ref:.4f}, {100 * d_t:.3f} %), "
          f"mid-stroke p_a {p_mid / 1e5:.4f} bar g (ref {p_ref / 1e5:.4f}, {100 * d_p:.3f} %)")
    assert d_t < 0.01
    assert d_p < 0.01


def _dead_head_cfg():
    """Short hoses (transit time < one exchange step, so every delay is one step), the
    piston starting 1 cm before the end: it reaches the stop and the rig holds at the relief
    setting for the rest of the run."""
    cfg = load_config(RIG, ["cylinder.initial_position=0.39", "command.start=0.0",
                            "pump.start_time=0.0", "coulomb_friction.enabled=false"])
    for line in cfg.raw["lines"]:
        line["length"] = 0.3
    return cfg


@pytest.fixture(scope="module")
def dead_head():
    cfg = _dead_head_cfg()
    rig = build_rig(cfg)
    assert all(c.line.delay_steps == 1 for c in rig.connections)
    assert all(c.line.physical_delay < rig.exchange_step for c in rig.connections)
    return run(rig, duration=20.0)


def test_one_step_tlm_lines_stay_stable_over_a_long_hold(dead_head):
    res = dead_head
    t = res.t
    assert res.signals["cylinder.x"][t > 1.0].min() == pytest.approx(0.4)
    for key in ("pump.p", "cylinder.p_a", "valve.A.e", "valve.P.e"):
        p = res.signals[key]
        assert np.all(np.isfinite(p))
        early = p[(t > 1.0) & (t < 3.0)]
        late = p[t > 18.0]
        amp_early = early.max() - early.min()
        amp_late = late.max() - late.min()
        assert amp_late <= amp_early + 1.0, f"{key}: ripple grew {amp_early} -> {amp_late} Pa"
        assert amp_late < 100.0, f"{key}: {amp_late} Pa ripple after 18 s"


def test_dead_head_steady_state_equals_the_analytic_one(dead_head):
    res = dead_head
    pump = res.rig.components["pump"].p
    q = pump.displacement * pump.speed / (2 * math.pi)
    p_expected = pump.relief_pressure + q / pump.relief_gradient
    late = res.t > 18.0
    for key in ("pump.p", "valve.P.e", "valve.A.e", "cylinder.p_a"):
        assert np.median(res.signals[key][late]) == pytest.approx(p_expected, rel=1e-6), key
    # no flow anywhere but over the relief; the rod side sits at tank pressure
    assert np.max(np.abs(res.signals["cylinder.q_a"][late])) < 1e-9
    assert np.median(res.signals["cylinder.p_b"][late]) == pytest.approx(P_ATM, abs=1.0)
    assert np.median(res.signals["pump.q_relief"][late]) == pytest.approx(q, rel=1e-6)


def test_single_line_delay_is_the_exchange_step():
    cfg = _dead_head_cfg()
    for h in (1e-3, 5e-4):
        cfg.raw["exchange_step"] = h
        rig = build_rig(cfg)
        for con in rig.connections:
            assert con.line.delay_steps == max(1, round(con.line.physical_delay / h))
    cfg.raw["exchange_step"] = 1e-5  # now the 0.3 m hoses are resolved: 29 steps
    with pytest.raises(ConfigError, match="whole number of samples"):
        build_rig(cfg)  # the 10 kHz chamber samples do not fit a 10 us step
    for name in ("cylinder", "sensor"):  # sampled at 100 kHz, they do
        cfg.raw["components"][name]["sample_rate"] = 1e5
    rig = build_rig(cfg)
    assert all(c.line.delay_steps == round(0.3 / 1028.0 / 1e-5) for c in rig.connections)
