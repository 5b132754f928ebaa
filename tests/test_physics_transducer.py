"""Pressure transducer and acquisition chain (seed 000: 0-600 bar, 10 kHz logger)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics.transducer import PressureTransducer, TransducerParams
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM

BAR = 1e5


def _sensor(**kw) -> PressureTransducer:
    s = PressureTransducer("sensor", TransducerParams(**kw))
    s.initialize(0.0)
    return s


def _gauge(arr: np.ndarray) -> np.ndarray:
    return arr - P_ATM


def test_stream_equals_block_on_the_rig():
    cfg = load_config(CONFIG_DIR / "thesis_rig.yaml")
    block = run(cfg, duration=1.5)
    stream = run(cfg, duration=1.5, stream=True)
    for key in ("sensor.raw", "sensor.out"):
        assert block.samples[key].size == stream.samples[key].size > 0
    # the quantised 10 kHz samples are bit-identical; the FIR output of the decimator agrees
    # to round-off (lfilter with carried state sums in another order: 1 ulp)
    np.testing.assert_array_equal(block.samples["sensor.raw"], stream.samples["sensor.raw"])
    np.testing.assert_allclose(block.samples["sensor.out"], stream.samples["sensor.out"],
                               rtol=1e-12, atol=0.0)
    assert block.samples["sensor.raw"].size == 15000
    assert block.samples["sensor.out"].size == 1500


def test_chunks_equal_one_block():
    rng = np.random.default_rng(5)
    p = P_ATM + 50 * BAR + 20 * BAR * np.sin(np.arange(20000) * 2e-3) + \
        rng.normal(0, 1e5, 20000)
    one = _sensor(seed=7)
    raw1, out1 = one.process(p)
    many = _sensor(seed=7)
    cuts = np.cumsum(rng.integers(1, 700, 60))
    parts = [many.process(c) for c in np.split(p, cuts[cuts < p.size])]
    np.testing.assert_array_equal(raw1, np.concatenate([r for r, _ in parts]))
    np.testing.assert_allclose(out1, np.concatenate([o for _, o in parts]), rtol=1e-12, atol=0)


def test_compiled_chunk_equals_the_python_chain(monkeypatch):
    """``transducer_chunk`` (one compiled call, no effects) gives the Python chain's numbers
    to the bit, chunk by chunk, saturation and noise included."""
    from hydraulic_sim_pkg.physics import transducer as T

    if not T.JIT:
        pytest.skip("numba is off")
    rng = np.random.default_rng(3)
    p = P_ATM + 300 * BAR + 400 * BAR * np.sin(np.arange(5000) * 3e-3)  # clips at 600 bar
    p[100:140] = P_ATM - 2 * BAR  # below range_min
    cuts = np.cumsum(rng.integers(1, 40, 400))
    chunks = np.split(p, cuts[cuts < p.size])
    for kw in ({"seed": 2}, {"seed": 2, "noise_std": 0.0},
               {"sample_rate": 1e3, "output_rate": 1e3}):
        fast, slow = _sensor(**kw), _sensor(**kw)
        got = [fast.process(c) for c in chunks]
        with monkeypatch.context() as mp:
            mp.setattr(T, "JIT", False)
            want = [slow.process(c) for c in chunks]
        for (r1, o1), (r2, o2) in zip(got, want, strict=True):
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(o1, o2)
        assert sum(o.size for _, o in got) == p.size // fast.decimation


def test_quantisation_step_is_full_scale_over_2_to_bits():
    s = _sensor(noise_std=0.0, bits=10, time_constant=1e-4)
    assert s.lsb == pytest.approx(600e5 / 2 ** 10)
    ramp = P_ATM + np.linspace(0, 100 * BAR, 30000)
    raw, _ = s.process(ramp)
    codes = (_gauge(raw) - s.p.range_min) / s.lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)
    steps = np.diff(np.unique(np.round(_gauge(raw), 3)))
    assert steps.min() == pytest.approx(s.lsb, rel=1e-6)
    # the reading is within half a step (plus at most the lag tau*dp/dt) of the input
    settled = slice(1000, None)
    lag = 1e-4 * (100 * BAR / 3.0)
    assert np.max(np.abs(_gauge(raw[settled]) - _gauge(ramp[settled]))) <= 0.5 * s.lsb + lag


def test_saturation_at_range_max_and_range_min():
    s = _sensor(noise_std=0.0)
    raw, out = s.process(np.full(5000, P_ATM + 900 * BAR))
    # clipped at full scale; quantisation may move it by at most half a step
    assert np.all(np.abs(_gauge(raw) - s.p.range_max) <= 0.5 * s.lsb)
    assert np.all(np.abs(_gauge(out) - s.p.range_max) <= 0.5 * s.lsb + 1e-6)
    s = _sensor(noise_std=0.0)
    raw, _ = s.process(np.full(5000, 1e3))  # near vacuum, below range_min
    assert np.all(np.abs(_gauge(raw) - s.p.range_min) <= 0.5 * s.lsb)


def test_saturated_reading_never_exceeds_full_scale():
    s = _sensor(noise_std=0.0)
    raw, out = s.process(np.full(5000, P_ATM + 900 * BAR))
    assert _gauge(raw).max() <= s.p.range_max
    assert _gauge(out).max() <= s.p.range_max + 1e-6


def test_decimation_gives_output_rate_samples_per_second():
    for rate in (1000.0, 500.0, 2000.0):
        s = _sensor(output_rate=rate)
        raw, out = s.process(np.full(30000, P_ATM + 10 * BAR))  # 3 s at 10 kHz
        assert raw.size == 30000
        assert out.size == round(3 * rate)
    with pytest.raises(Exception, match="integer"):
        _sensor(output_rate=3000.0)


@pytest.mark.parametrize(("offset", "gain"), [(0.5 * BAR, 0.0), (0.0, 0.02),
                                              (-0.3 * BAR, -0.01)])
def test_offset_and_gain_errors_act_as_declared(offset, gain):
    s = _sensor(noise_std=0.0, offset_error=offset, gain_error=gain, bits=20)
    p_g = 120 * BAR
    raw, out = s.process(np.full(10000, P_ATM + p_g))
    expected = (1 + gain) * p_g + offset
    assert _gauge(raw[-1]) == pytest.approx(expected, abs=s.lsb)
    assert _gauge(out[-1]) == pytest.approx(expected, abs=s.lsb)


def test_noise_std_measured_within_10_percent():
    s = _sensor(noise_std=0.2 * BAR, bits=20, seed=11)
    raw, _ = s.process(np.full(50000, P_ATM + 80 * BAR))
    std = float(np.std(raw))
    assert std == pytest.approx(0.2 * BAR, rel=0.1)
    assert float(np.mean(_gauge(raw))) == pytest.approx(80 * BAR, abs=0.01 * BAR)
    # the same seed repeats the same noise; another seed does not
    again, _ = _sensor(noise_std=0.2 * BAR, bits=20, seed=11).process(
        np.full(50000, P_ATM + 80 * BAR))
    np.testing.assert_array_equal(raw, again)
    other, _ = _sensor(noise_std=0.2 * BAR, bits=20, seed=12).process(
        np.full(50000, P_ATM + 80 * BAR))
    assert not np.array_equal(raw, other)


def test_first_order_response_time_constant():
    s = _sensor(noise_std=0.0, bits=24, time_constant=5e-3)
    p = np.concatenate([np.full(100, P_ATM), np.full(2000, P_ATM + 100 * BAR)])
    raw, _ = s.process(p)
    # one time constant (50 samples) after the step: 1 - exp(-1) of the way
    assert _gauge(raw[100 + 49]) == pytest.approx(100 * BAR * (1 - np.exp(-1)), rel=0.01)
