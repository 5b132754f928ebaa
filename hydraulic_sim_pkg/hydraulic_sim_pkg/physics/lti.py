"""Linear filters in exact zero-order-hold form, for the seed 004 pump and controllers.

A transfer function ``G(s) = num(s) / den(s)`` (proper) is turned once into the discrete
state space of its zero-order-hold equivalent at the step h (``scipy.signal.cont2discrete``,
``method="zoh"``):

    x[k+1] = Ad x[k] + Bd u[k],    y[k] = Cd x[k] + Dd u[k]

so a piecewise-constant input gives the continuous system's output exactly at the step
instants. ``advance(u)`` holds ``u`` over one step and returns the output at its end.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import signal


@lru_cache(maxsize=256)
def _discretize(num: tuple[float, ...], den: tuple[float, ...], h: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(Ad, Bd, Cd, Dd) of G = num/den held over h (cached: a diagnosis builds the same
    filters for every run, and the matrix exponential is a tenth of a short run's time)."""
    a, b, c, d = signal.tf2ss(list(num), list(den))
    if a.size == 0:  # a static gain
        return np.zeros((0, 0)), np.zeros(0), np.zeros(0), float(np.atleast_2d(d)[0, 0])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), h, method="zoh")
    return ad, bd[:, 0], cd[0], float(dd[0, 0])


class ZohFilter:
    def __init__(self, num: list[float], den: list[float], h: float) -> None:
        self.ad, self.bd, self.cd, self.dd = _discretize(
            tuple(float(x) for x in num), tuple(float(x) for x in den), float(h))
        self.h = h
        self.x = np.zeros(self.ad.shape[0])
        self._dc = float(np.polyval(num, 0.0) / np.polyval(den, 0.0))

    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state of a constant input ``u0``."""
        n = self.x.size
        if n:
            self.x = np.linalg.solve(np.eye(n) - self.ad, self.bd * u0)

    def advance(self, u: float) -> float:
        """Hold ``u`` over one step; the output at the end of it."""
        if self.x.size:
            self.x = self.ad @ self.x + self.bd * u
            return float(self.cd @ self.x + self.dd * u)
        return self.dd * u

    def output(self, u: float) -> float:
        """The output now, for input ``u`` (without advancing)."""
        return float(self.cd @ self.x + self.dd * u) if self.x.size else self.dd * u
