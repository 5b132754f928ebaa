"""Linear filters in exact zero-order-hold form, for the seed 004 pump and controllers.

A transfer function ``G(s) = num(s) / den(s)`` (proper) is turned once into the discrete
state space of its zero-order-hold equivalent at the step h (as ``scipy.signal.tf2ss`` and
``scipy.signal.cont2discrete(..., method="zoh")`` give it, here in numpy alone: importing
``scipy.signal`` took 1.2 s, most of a warm run of the seed 004 testbed):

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


def tf2ss(num: tuple[float, ...], den: tuple[float, ...]
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The controllable canonical state space (A, B, C, D) of the proper ``num/den``, as
    ``scipy.signal.tf2ss`` builds it (the same operations, so the same numbers): both
    polynomials divided by the leading coefficient of ``den`` (its leading zeros stripped),
    leading (near-)zeros of ``num`` stripped, ``num`` padded to the length K of ``den``, then
    ``A = [-den[1:]; I]`` (K-1 x K-1), ``B = e_1``, ``C = num[1:] - num[0] den[1:]``,
    ``D = num[0]``. A static gain (K = 1) is a zero 1 x 1 system with ``D = num``."""
    d = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if d.size == 0:
        raise ValueError("the denominator must have a nonzero coefficient")
    n = np.atleast_1d(np.asarray(num, dtype=float)) / d[0]
    d = d / d[0]
    lead = 0
    while lead < n.size - 1 and abs(n[lead]) <= 1e-14:
        lead += 1
    n = n[lead:]
    k = d.size
    if n.size > k:
        raise ValueError("an improper transfer function: num is longer than den")
    n = np.concatenate((np.zeros(k - n.size), n))
    if k == 1:
        return np.zeros((1, 1)), np.zeros(1), np.zeros(1), float(n[0])
    a = np.vstack((-d[1:][None, :], np.eye(k - 2, k - 1)))
    b = np.eye(k - 1, 1)[:, 0]
    c = n[1:] - n[0] * d[1:]
    return a, b, c, float(n[0])


#: Pade degrees and the 1-norm up to which each is exact to double precision (Higham 2005,
#: Table 2.3), and the numerator coefficients b_0 .. b_m of each approximant
_PADE_THETA = ((3, 1.495585217958292e-2), (5, 2.539398330063230e-1),
               (7, 9.504178996162932e-1), (9, 2.097847961257068e0))
_THETA_13 = 5.371920351148152e0
_PADE_B = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
        110880.0, 3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
         129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
         40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}


def expm(m: np.ndarray) -> np.ndarray:
    """``exp(m)`` of a small square matrix by scaling and squaring with a diagonal Pade
    approximant (Higham, "The scaling and squaring method for the matrix exponential
    revisited", SIAM J. Matrix Anal. Appl. 26 (2005) 1179-1193, Algorithm 2.3):
    ``r_m(A) = (V - U)^-1 (V + U)`` with ``U`` the odd and ``V`` the even part of the
    degree-m numerator ``sum b_j A^j``; the smallest m in 3, 5, 7, 9 whose bound covers
    ``||A||_1``, else m = 13 on ``A / 2^s`` (``||A / 2^s||_1 <= theta_13``) and the result
    squared s times."""
    a = np.asarray(m, dtype=float)
    n = a.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    eye = np.eye(n)
    norm = float(np.abs(a).sum(axis=0).max())
    for deg, theta in _PADE_THETA:
        if norm <= theta:
            b = _PADE_B[deg]
            powers = [eye, a @ a]
            while len(powers) <= deg // 2:
                powers.append(powers[-1] @ powers[1])
            u = a @ sum(b[2 * j + 1] * powers[j] for j in range(deg // 2 + 1))
            v = sum(b[2 * j] * powers[j] for j in range(deg // 2 + 1))
            return np.linalg.solve(v - u, v + u)
    s = max(0, int(np.ceil(np.log2(norm / _THETA_13))))
    a = a / 2.0 ** s
    b = _PADE_B[13]
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a2 @ a4
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2)
             + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = (a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2)
         + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye)
    r = np.linalg.solve(v - u, v + u)
    for _ in range(s):
        r = r @ r
    return r


@lru_cache(maxsize=256)
def _discretize(num: tuple[float, ...], den: tuple[float, ...], h: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(Ad, Bd, Cd, Dd) of G = num/den held over h: ``[[Ad, Bd], [0, 1]] = exp([[A, B],
    [0, 0]] h)`` (the zero-order-hold equivalent, as ``scipy.signal.cont2discrete`` forms
    it); ``Cd = C``, ``Dd = D``. Cached: a diagnosis builds the same filters for every run."""
    a, b, c, d = tf2ss(num, den)
    n = a.shape[0]
    em = np.zeros((n + 1, n + 1))
    em[:n, :n], em[:n, n] = a, b
    ms = expm(h * em)
    return ms[:n, :n], ms[:n, n], c, d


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
