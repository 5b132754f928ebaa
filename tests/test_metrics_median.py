"""``sim.metrics.median`` is ``np.median`` to the bit (without its ``numpy.ma`` import)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hydraulic_sim_pkg.sim.metrics import median


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 10, 11, 1000, 1001])
def test_median_is_numpys(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        x = rng.standard_normal(n) * rng.uniform(0.0, 10.0)
        assert median(x) == float(np.median(x))
    assert median(np.full(n, 0.1)) == float(np.median(np.full(n, 0.1)))


def test_median_of_nan_and_empty():
    assert math.isnan(median(np.array([1.0, np.nan, 2.0])))
    assert math.isnan(median(np.zeros(0)))
