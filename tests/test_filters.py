"""The measuring chain's filters (``physics.filters``) against scipy.signal, which the
package no longer imports at run time (it cost over a second of every start-up)."""

from __future__ import annotations

import numpy as np
import pytest
from hydraulic_sim_pkg.physics.filters import fir_decimated, first_order_lag, hamming_lowpass
from scipy import signal


@pytest.mark.parametrize(("n_taps", "cutoff", "fs"), [(41, 400.0, 1e4), (81, 400.0, 2e4),
                                                      (9, 1e3, 1e4), (1, 100.0, 1e3)])
def test_hamming_lowpass_is_firwin(n_taps, cutoff, fs):
    np.testing.assert_allclose(hamming_lowpass(n_taps, cutoff, fs),
                               signal.firwin(n_taps, cutoff, fs=fs), rtol=1e-13, atol=1e-16)


def test_first_order_lag_is_lfilter_with_carried_state():
    x = np.random.default_rng(1).normal(size=5000).cumsum()
    a = np.exp(-1e-4 / 5e-4)
    ref, _ = signal.lfilter([1.0 - a], [1.0, -a], x, zi=[x[0] * a])
    z = np.array([x[0] * a])
    got = np.concatenate([first_order_lag(part, a, z) for part in np.split(x, [7, 700, 3001])])
    np.testing.assert_array_equal(got, ref)  # the same operations in the same order


def test_decimating_fir_is_lfilter_started_settled_and_exact_in_chunks():
    x = 1e7 + np.random.default_rng(2).normal(0, 1e5, 20000)
    taps = hamming_lowpass(41, 400.0, 1e4)
    ref, _ = signal.lfilter(taps, 1.0, x, zi=signal.lfilter_zi(taps, 1.0) * x[0])
    history = np.full(taps.size - 1, x[0])
    one = fir_decimated(np.concatenate((history, x)), taps, 9, 10)
    np.testing.assert_allclose(one, ref[9::10], rtol=1e-14)
    parts, phase = [], 0
    for chunk in np.split(x, [3, 10, 17, 1234, 5555, 19999]):
        buf = np.concatenate((history, chunk))
        parts.append(fir_decimated(buf, taps, (9 - phase) % 10, 10))
        history = buf[buf.size - (taps.size - 1):]
        phase = (phase + chunk.size) % 10
    np.testing.assert_array_equal(np.concatenate(parts), one)
