"""Linear filters in exact zero-order-hold form, for the seed 004 pump and controllers.

A transfer function ``G(s) = num(s) / den(s)`` (proper) is turned once into the discrete
state space of its zero-order-hold equivalent at the step h (``scipy.signal.cont2discrete``,
``method="zoh"``):

    x[k+1] = Ad x[k] + Bd u[k],    y[k] = Cd x[k] + Dd u[k]

so a piecewise-constant input gives the continuous system's output exactly at the step
instants. ``advance(u)`` holds ``u`` over one step and returns the output at its end.

The step itself is one compiled kernel, :func:`zoh_advance`, over a filter of order at most
two as a row of coefficients (layout :data:`ZOH`: ``Ad`` by rows, ``Bd``, ``Cd``, ``Dd``; a
lower order padded with zeros, which adds exact zeros) and a state of two slots; the seed
004 components (``variable_pump``, ``pressure_controller``) call it from their kernels with
rows of their own parameter and state rows, and :class:`ZohFilter` calls it too.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .jit import JIT, kernel
from .layout import layout

#: a filter's coefficients (order <= 2): ``Ad`` by rows, ``Bd``, ``Cd``, ``Dd``
ZOH = layout("ZohRow", ("a00", "a01", "a10", "a11", "b0", "b1", "c0", "c1", "d"))
#: the state of a filter of order <= 2
N_ZOH_STATE = 2


def zoh_advance(c: np.ndarray, x: np.ndarray, u: float) -> float:
    """Hold ``u`` over one step: ``x <- Ad x + Bd u`` (``c`` in :data:`ZOH`, ``x`` two
    slots), and return ``y = Cd x + Dd u`` at the step's end."""
    x0, x1 = x[0], x[1]
    x[0] = c[ZOH.a00] * x0 + c[ZOH.a01] * x1 + c[ZOH.b0] * u
    x[1] = c[ZOH.a10] * x0 + c[ZOH.a11] * x1 + c[ZOH.b1] * u
    return c[ZOH.c0] * x[0] + c[ZOH.c1] * x[1] + c[ZOH.d] * u


if JIT:
    zoh_advance = kernel(zoh_advance)


@lru_cache(maxsize=256)
def _discretize(num: tuple[float, ...], den: tuple[float, ...], h: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(Ad, Bd, Cd, Dd) of G = num/den held over h (cached: a diagnosis builds the same
    filters for every run, and the matrix exponential is a tenth of a short run's time)."""
    from scipy import signal  # only where a filter is set up (a run of seed 004's rig)

    a, b, c, d = signal.tf2ss(list(num), list(den))
    if a.size == 0:  # a static gain
        return np.zeros((0, 0)), np.zeros(0), np.zeros(0), float(np.atleast_2d(d)[0, 0])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), h, method="zoh")
    return ad, bd[:, 0], cd[0], float(dd[0, 0])


class ZohFilter:
    """``G = num/den`` (order <= 2) in zero-order-hold form at the step ``h``: its
    coefficient row (``row``, :data:`ZOH`) and state (``x``), stepped by :func:`zoh_advance`."""

    def __init__(self, num: list[float], den: list[float], h: float) -> None:
        ad, bd, cd, dd = _discretize(tuple(float(x) for x in num),
                                     tuple(float(x) for x in den), float(h))
        n = ad.shape[0]
        if n > N_ZOH_STATE:
            raise ValueError(f"a filter of order {n}: zoh_advance steps order 2 at most")
        self.order = n
        self.ad, self.bd, self.cd, self.dd = ad, bd, cd, dd
        full = np.zeros((N_ZOH_STATE, N_ZOH_STATE))
        full[:n, :n] = ad
        b, cc = np.zeros(N_ZOH_STATE), np.zeros(N_ZOH_STATE)
        b[:n], cc[:n] = bd, cd
        self.row = np.array([*full.ravel(), *b, *cc, dd], dtype=float)
        self.h = h
        self.x = np.zeros(N_ZOH_STATE)

    def steady(self, u0: float = 0.0) -> np.ndarray:
        """The state (two slots) at the steady state of a constant input ``u0``."""
        x = np.zeros(N_ZOH_STATE)
        n = self.order
        if n:
            x[:n] = np.linalg.solve(np.eye(n) - self.ad, self.bd * u0)
        return x

    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state of a constant input ``u0``."""
        self.x = self.steady(u0)

    def advance(self, u: float) -> float:
        """Hold ``u`` over one step; the output at the end of it."""
        return float(zoh_advance(self.row, self.x, float(u)))
