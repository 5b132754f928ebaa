"""Turbulent orifice between two TLM line ends, solved in closed form.

Flow law (seed 000, eq. 2, per open path), regularised near dp = 0:

    Q = K * sign(dp) * sqrt(|dp|)          for |dp| >= dp_t
    Q = K * dp / sqrt(dp_t)                for |dp| <  dp_t     (laminar, same value at dp_t)

Between line ends with waves c1, c2 and impedances Z1, Z2 the pressures are
``p1 = c1 - Z1*Q`` and ``p2 = c2 + Z2*Q``, so ``dp = (c1 - c2) - (Z1 + Z2)*Q``. Both pieces
then have exact solutions (Hopsan's orifice components do the same for the turbulent law):

    laminar:    Q = Kl*dc / (1 + Kl*Zs),      Kl = K / sqrt(dp_t)
    turbulent:  Q = sign(dc) * 2 K^2 |dc| / (K^2 Zs + sqrt(K^4 Zs^2 + 4 K^2 |dc|))

(the second written without cancellation). No iteration, no step-size limit from the
square root's infinite slope at dp = 0.
"""

from __future__ import annotations

import math

from .jit import JIT, kernel


def orifice_flow(k: float, dc: float, zs: float, dp_t: float) -> float:
    """Flow [m^3/s] from end 1 to end 2 for conductance ``k`` [m^3/(s Pa^0.5)].

    ``dc = c1 - c2`` [Pa], ``zs = Z1 + Z2`` [Pa s/m^3], ``dp_t`` [Pa] the laminar transition.
    """
    if k <= 0.0:
        return 0.0
    return orifice_flow_kl(k, k / math.sqrt(dp_t), dc, zs, dp_t)


def orifice_flow_kl(k: float, kl: float, dc: float, zs: float, dp_t: float) -> float:
    """:func:`orifice_flow` with its laminar conductance ``kl = k / sqrt(dp_t)`` given (the
    same number): the open paths of a valve share one ``k`` and so one ``kl``."""
    if k <= 0.0:
        return 0.0
    den = 1.0 + kl * zs
    # laminar where its drop |dc - zs q| = |dc| / den is below dp_t: tested without the
    # division, which only the laminar flow needs (the two tests differ only within a
    # rounding of dp_t, where the two laws agree)
    adc = abs(dc)
    if adc < dp_t * den:
        return kl * dc / den
    k2 = k * k
    if k2 * adc == 0.0:  # an opening so small that k^2 underflows: the laminar value
        return kl * dc / den
    q = 2.0 * k2 * adc / (k2 * zs + math.sqrt(k2 * k2 * zs * zs + 4.0 * k2 * adc))
    return q if dc > 0.0 else -q


if JIT:  # compiled: the valve's Python step and the compiled network loop call the same
    orifice_flow_kl = kernel(orifice_flow_kl)
    orifice_flow = kernel(orifice_flow)

