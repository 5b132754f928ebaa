"""TLM lines with fractional delays (``physics.line``): a pulse arrives after the transit
time, not after the transit time rounded to whole steps; the line's ringing has its
physical frequency and the response converges under a halved step; the configs' hoses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics import line as tlm
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from line_helpers import closed, pressure_source, simulate

RHO, BE, BORE = 851.8, 900e6, 0.012
A_SOUND = math.sqrt(BE / RHO)


def _matched(k: int, c: float, zc: float) -> tuple[float, float]:
    """A termination that reflects nothing: f = e / zc."""
    return c / 2.0, c / (2.0 * zc)


@pytest.mark.parametrize("length", [0.7, 2.47, 3.0])
def test_a_pulse_arrives_after_the_transit_time(length):
    h = 1e-3
    t_line = length / A_SOUND  # 0.68, 2.40, 2.92 steps
    for fractional, expected in ((True, max(1.0, t_line / h)),
                                 (False, max(1, round(t_line / h)))):
        line = tlm.hose("p", length, BORE, RHO, BE, h, fractional=fractional)
        out = simulate(line, 20, pressure_source(lambda k: 1.0 if k == 0 else 0.0), _matched)
        k = np.arange(20)
        arrival = float(np.sum(k * out["cb"]) / np.sum(out["cb"]))  # centroid [steps]
        assert arrival == pytest.approx(expected, abs=1e-9), (fractional, length)
        assert np.sum(out["cb"]) == pytest.approx(2.0, rel=1e-12)  # nothing lost on the way


def _ringing(h: float, fractional: bool, periods: int = 20) -> tuple[float, float]:
    """A 1.5 m hose from a stiff volume stepped by 1 Pa to a closed end: (frequency of the
    closed-end ringing [Hz], mean absolute error against the exact square wave over the first
    five periods [Pa])."""
    t_line = 1.5 / A_SOUND
    line = tlm.hose("r", 1.5, BORE, RHO, BE, h, fractional=fractional)
    n = round(periods * 4 * t_line / h)
    y = simulate(line, n, pressure_source(lambda k: 1.0), closed())["eb"] - 1.0
    t = (np.arange(n) + 1) * h
    half = np.floor((t - t_line) / (2 * t_line))
    exact = np.where(t < t_line, -1.0, np.where(half % 2 == 0, 1.0, -1.0))
    err = float(np.mean(np.abs(y - exact)[t < 20 * t_line]))
    spec = np.abs(np.fft.rfft(y * np.hanning(n), 16 * n))
    freq = np.fft.rfftfreq(16 * n, h)
    return float(freq[1 + np.argmax(spec[1:])]), err


def test_the_ringing_has_the_physical_frequency_and_converges():
    """At h = 1 ms (1.46 steps) the rounded hose rings at 250 Hz, the fractional one at the
    physical a / 4L = 171 Hz within 2 % (the interpolator's dispersion at w h ~ 1); halving
    the step halves the fractional line's error (first order), while the rounded one's
    frequency stays wrong."""
    f_exact = A_SOUND / (4 * 1.5)
    f_frac, _ = _ringing(1e-3, True)
    f_round, _ = _ringing(1e-3, False)
    assert f_frac == pytest.approx(f_exact, rel=0.02)
    assert abs(f_round - f_exact) > 0.3 * f_exact
    errors = [_ringing(h, True)[1] for h in (5e-4, 2.5e-4, 1.25e-4)]
    assert errors[1] < 0.7 * errors[0] and errors[2] < 0.7 * errors[1], errors
    f_fine, _ = _ringing(1.25e-4, True)
    f_fine_round, err_fine_round = _ringing(1.25e-4, False)
    assert f_fine == pytest.approx(f_exact, rel=1e-3)
    assert abs(f_fine_round - f_exact) > 0.02 * f_exact
    assert errors[2] < 0.5 * err_fine_round


def test_config_hoses_keep_their_transit_time_and_say_when_lengthened():
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml")
    rig = build_rig(cfg)
    for con in rig.connections:
        line = con.line
        t = line.physical_delay / rig.exchange_step
        if t >= 1.0:
            assert line.delay == pytest.approx(t, rel=1e-12)
            assert line.delay_steps == math.floor(t) and 0.0 <= line.frac < 1.0
            assert "lengthened" not in line.summary()
        else:  # the 1 m tank hose, 0.97 ms
            assert (line.delay_steps, line.frac) == (1, 0.0)
            assert "lengthened" in line.summary()
    rounded = build_rig(load_config(CONFIG_DIR / "thesis_ident.yaml",
                                    ["fractional_delays=false"]))
    for con in rounded.connections:
        assert con.line.frac == 0.0
        assert con.line.delay_steps == max(1, round(con.line.physical_delay / 1e-3))
