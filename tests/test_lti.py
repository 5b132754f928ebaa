"""physics.lti: the numpy-only zero-order hold against scipy.signal's tf2ss + cont2discrete."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hydraulic_sim_pkg.physics import lti
from scipy import linalg, signal

W = 2 * np.pi * 50.0  # a 50 Hz second-order lag
CASES = [  # (num, den, h): lags, a lead-lag, complex poles, static gains, stiff and long steps
    ((1.0,), (0.01, 1.0), 1e-3),
    ((1.0,), (0.01, 1.0), 1e-4),
    ((0.2, 1.0), (0.05, 1.0), 0.5),
    ((2.0, 1.0), (0.5, 0.3, 1.0), 1e-3),
    ((1.0,), (1 / W**2, 2 * 0.2 / W, 1.0), 1e-3),
    ((1.0,), (1 / W**2, 2 * 0.7 / W, 1.0), 0.05),
    ((1.0,), (1e-6, 1e-3, 1.0), 10.0),
    ((0.0, 1.0, 2.0), (1.0, 3.0, 2.0), 0.1),  # a leading zero in num (stripped)
    ((0.0, 4.0), (0.0, 2.0, 8.0), 1e-3),  # a leading zero in den
    ((3.0,), (1.0,), 1e-3),
    ((3.0,), (2.0,), 1e-3),
]


def _scipy(num, den, h):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", signal.BadCoefficients)
        a, b, c, d = signal.tf2ss(list(num), list(den))
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), h, method="zoh")
    return (a, b, c, d), (ad, bd[:, 0], cd[0], float(dd[0, 0]))


@pytest.mark.parametrize(("num", "den", "h"), CASES)
def test_tf2ss_is_scipys(num, den, h):
    (a, b, c, d), _ = _scipy(num, den, h)
    a2, b2, c2, d2 = lti.tf2ss(num, den)
    assert np.array_equal(a2, a) and np.array_equal(b2, b[:, 0])
    assert np.array_equal(c2, c[0]) and d2 == d[0, 0]


@pytest.mark.parametrize(("num", "den", "h"), CASES)
def test_zoh_matches_scipy(num, den, h):
    _, (ad, bd, cd, dd) = _scipy(num, den, h)
    ad2, bd2, cd2, dd2 = lti._discretize(num, den, h)
    # normwise: the error of exp([[A h, B h], [0, 0]]) relative to its norm (>= 1, its last
    # row is [0 .. 0 1]); an entry far below that norm (a decayed mode) holds no more digits
    scale = max(1.0, float(np.abs(ad).max()), float(np.abs(bd).max()))
    assert np.abs(ad2 - ad).max(initial=0.0) <= 1e-14 * scale
    assert np.abs(bd2 - bd).max(initial=0.0) <= 1e-14 * scale
    assert np.allclose(ad2, ad, rtol=1e-12, atol=1e-14)  # and entrywise where it is not tiny
    assert np.array_equal(cd2, cd) and dd2 == dd


@pytest.mark.parametrize("norm", [1e-3, 0.1, 0.5, 1.5, 4.0, 30.0, 1e3])
def test_expm_every_pade_degree(norm):
    """Each branch (degrees 3, 5, 7, 9 and 13 with squaring) against scipy.linalg.expm."""
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 4):
        m = rng.standard_normal((n, n))
        m *= norm / np.abs(m).sum(axis=0).max()
        ref = linalg.expm(m)
        assert np.allclose(lti.expm(m), ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())


def test_zoh_filter_steps_the_exact_response():
    """A first-order lag held at u = 1 reaches 1 - exp(-t/tau) at every step instant."""
    tau, h = 0.02, 1e-3
    f = lti.ZohFilter([1.0], [tau, 1.0], h)
    y = [f.advance(1.0) for _ in range(50)]
    t = h * np.arange(1, 51)
    assert np.allclose(y, 1 - np.exp(-t / tau), rtol=1e-12, atol=1e-15)


def test_the_testbeds_filters_and_metrics_import_no_scipy_signal():
    """The seed 004 testbed's set-up (its ZOH filters) and metrics (``sim.hil``, which takes
    ``settling_time`` from ``physics.servo``) import neither scipy.signal nor integrate."""
    import subprocess
    import sys
    code = ("import sys; from hydraulic_sim_pkg.physics import lti; "
            "import hydraulic_sim_pkg.sim.hil; "
            "lti.ZohFilter([1.0], [0.01, 1.0], 1e-3); "
            "print('scipy.signal' in sys.modules or 'scipy.integrate' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
