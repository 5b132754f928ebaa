"""Decimated records (``run(..., record_every=N)``): every N-th row of the whole record.

Recording is only bookkeeping: a run that records every N-th exchange step must give, to the
bit, every N-th row of the run that records every step (the scalar signals between components
still read the step before's outputs), the same whole 10 kHz sample streams, and the same end
state, in the compiled loop and in the Python loop alike.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

CASES = {
    # the thesis rig at 0.1 ms: 2500 steps, N = 10 divides them
    "thesis": (CONFIG_DIR / "thesis_rig.yaml", ["duration=0.25", "exchange_step=1e-4",
                                               "components.command.start=0.05"], 10),
    # N = 7 does not divide the 1500 steps: the last rows are steps 1498 and none after
    "impact": (CONFIG_DIR / "thesis_impact.yaml", ["duration=0.15"], 7),
    "telescopic": (CONFIG_DIR / "telescopic_rig.yaml", [
        "duration=0.5", "components.pump.start_time=0.0",
        "components.command.times=[0.0, 0.0, 0.3, 0.35]",
        "components.tele.initial_extension=0.37"], 3),
    "master_slave": (CONFIG_DIR / "master_slave.yaml", ["duration=0.15"], 4),
    # seed 004: 13 scalar signals between variable pumps, sensors and controllers
    "hil": (CONFIG_DIR / "hil_testbed.yaml", ["duration=0.5"], 10),
}


def _end_state(res) -> dict:
    out = {}
    for name, comp in res.rig.components.items():
        out[name] = (dict(comp.outputs), dict(comp.inputs),
                     np.array(comp.state_row, copy=True) if hasattr(comp, "state_row") else None,
                     [(p.c, p.zc, p.e, p.f, p.void) for p in comp.ports.values()])
    return out


def _same_end_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for name in a:
        (oa, ia, sa, pa), (ob, ib, sb, pb) = a[name], b[name]
        assert oa == ob, name
        assert ia == ib, name
        if sa is not None:
            np.testing.assert_array_equal(sb, sa, err_msg=name)
        assert pa == pb, name


# the compiled loop on every rig; the Python loop's recording is one code for every rig, so
# two rigs (one with scalar signals) hold it
RUNS = [(c, "compiled") for c in sorted(CASES)] + [("hil", "python"), ("thesis", "python")]


@pytest.mark.parametrize(("case", "engine"), RUNS)
def test_a_decimated_record_is_every_nth_row_of_the_whole_one(case, engine):
    path, overrides, every = CASES[case]
    cfg = load_config(path, overrides)
    whole = run(cfg, engine=engine)
    end_whole = _end_state(whole)
    part = run(cfg, engine=engine, record_every=every)
    assert whole.info["engine"] == part.info["engine"] == engine
    assert part.info["record_every"] == every and whole.info["record_every"] == 1
    n = whole.info["steps"]
    assert part.t.shape == (n // every + 1,)
    np.testing.assert_array_equal(part.t, whole.t[::every])
    assert set(part.signals) == set(whole.signals)
    for key, value in whole.signals.items():
        np.testing.assert_array_equal(part.signals[key], value[::every], err_msg=key)
    assert set(part.samples) == set(whole.samples)
    for key, value in whole.samples.items():  # the high-rate streams stay whole
        np.testing.assert_array_equal(part.samples[key], value, err_msg=key)
    _same_end_state(end_whole, _end_state(part))
    assert any(np.ptp(v) > 0 for v in part.signals.values())  # it ran


def test_record_every_must_be_a_whole_number_from_one():
    cfg = load_config(CONFIG_DIR / "thesis_rig.yaml", ["duration=0.01"])
    for bad in (0, -2, 2.5):
        with pytest.raises(ValueError, match="record_every"):
            run(cfg, record_every=bad)


def test_duration_and_real_time_factor_count_every_step_when_n_does_not_divide_them():
    """``hydrig simulate --record-every N`` reports the simulated time, not the last
    recorded row's: with N = 7 and 1500 steps the record ends at step 1498, the run at
    1500."""
    from hydraulic_sim_pkg.sim.simulate import simulate_config

    cfg = load_config(CONFIG_DIR / "thesis_impact.yaml", ["duration=0.15"])
    res, metrics = simulate_config(cfg, record_every=7)
    h = res.rig.exchange_step
    assert res.info["steps"] == 1500 and res.t[-1] == pytest.approx(1498 * h)
    assert res.duration == metrics["duration_s"] == pytest.approx(0.15, rel=1e-12)
    assert metrics["real_time_factor"] == round(0.15 / res.wall_time, 2)
    whole, m1 = simulate_config(cfg)  # every step recorded: the same as t[-1]
    assert m1["duration_s"] == float(whole.t[-1]) == metrics["duration_s"]
