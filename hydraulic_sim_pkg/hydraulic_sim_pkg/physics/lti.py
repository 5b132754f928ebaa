"""Linear filters in exact zero-order-hold form, for the seed 004 pump and controllers.

A transfer function ``G(s) = num(s) / den(s)`` (proper) is turned once into the discrete
state space of its zero-order-hold equivalent at the step h (``scipy.signal.cont2discrete``,
``method="zoh"``):

    x[k+1] = Ad x[k] + Bd u[k],    y[k] = Cd x[k] + Dd u[k]

so a piecewise-constant input gives the continuous system's output exactly at the step
instants. ``advance(u)`` holds ``u`` over one step and returns the output at its end.
"""

from __future__ import annotations

import numpy as np
from scipy import signal


class ZohFilter:
    def __init__(self, num: list[float], den: list[float], h: float) -> None:
        a, b, c, d = signal.tf2ss(num, den)
        if a.size == 0:  # a static gain
            self.ad = np.zeros((0, 0))
            self.bd = np.zeros((0, 1))
            self.cd = np.zeros((1, 0))
            self.dd = float(np.atleast_2d(d)[0, 0])
        else:
            ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), h, method="zoh")
            self.ad, self.bd, self.cd, self.dd = ad, bd[:, 0], cd[0], float(dd[0, 0])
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
