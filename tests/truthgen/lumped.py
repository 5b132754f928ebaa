"""Truth form 1: the rig as ODEs with the hoses lumped into the volumes they join.

Nodes (each with free air, see :mod:`.parts`):

- P, the supply: the P hose (pump to valve), fed by the pump, drained by the relief valve,
  the pump's slip and the valve's P paths;
- A: the cap-side chamber ``V0_a + A_a x`` plus the A hose;
- B: the rod-side chamber ``V0_b + A_b (S - x)`` plus the B hose;
- T: the tank (the T hose's volume sits at tank pressure; no dynamics).

No wave dynamics, no hose losses. Pump ``Q = Q_geo(t) - G_r max(p_P - p_crack, 0) -
K_slip (p_P - p_tank)``; valve paths P->A, B->T (U > 0) and P->B, A->T (U < 0) through
:func:`parts.orifice` with ``K = Cv |U_eff|``; spool ``dU/dt = (U_in - U)/tau``.

Integrator: classical explicit Runge-Kutta 4 at a fixed step (default 2e-5 s; the model uses
semi-implicit Euler at 1e-4 s with exact TLM couplings). The step must resolve the stiffest
node (the P hose against a fully open valve near zero pressure drop, ~1.6e-5 s with the
regulariser's 5 kPa core), so do not go above 3e-5 s.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import parts as P


@njit(cache=True)
def rates(t: float, y: np.ndarray, k: np.ndarray, ct: np.ndarray, cu: np.ndarray,
          dy: np.ndarray) -> None:
    P.common_rates(t, y, k, ct, cu, dy)
    x, v, pa, pb, pp = y[P.Y_X], y[P.Y_V], y[P.Y_PA], y[P.Y_PB], y[P.Y_PP]
    pt = k[P.K_PTANK]
    ueff = P.opening(y[P.Y_SPOOL], k)
    kk = k[P.K_CV] * abs(ueff)
    dpt = k[P.K_DPT]
    xb, xc = k[P.K_XAIR_BASE], k[P.K_XAIR_CH]
    p0, be = k[P.K_PAIR0], k[P.K_BE]
    # specific volumes: an orifice passes volume at its upstream state, the nodes keep mass
    s_p = P.spec_volume(pp, xb, p0, be)
    s_a = P.spec_volume(pa, xc, p0, be)
    s_b = P.spec_volume(pb, xc, p0, be)
    s_t = P.spec_volume(pt, xb, p0, be)
    q_pa = q_bt = q_pb = q_at = 0.0
    if ueff > 0.0:
        q_pa = P.mass_flow(P.orifice(kk, pp - pa, dpt), s_p, s_a)
        q_bt = P.mass_flow(P.orifice(kk, pb - pt, dpt), s_b, s_t)
    elif ueff < 0.0:
        q_pb = P.mass_flow(P.orifice(kk, pp - pb, dpt), s_p, s_b)
        q_at = P.mass_flow(P.orifice(kk, pa - pt, dpt), s_a, s_t)
    # the displacement gives the volume flow at the outlet (Q = D n, the textbook pump; the
    # oil's compression from tank to outlet pressure is not taken off the delivery)
    q_geo = P.pump_geometric(t, k) / s_p
    q_relief = k[P.K_GRELIEF] * max(pp - k[P.K_PRELIEF], 0.0) / s_p
    q_slip = k[P.K_KSLIP] * (pp - pt) / s_p
    q_int, q_ea, q_eb = P.chamber_leaks(pa, pb, k)
    q_int = P.mass_flow(q_int, s_a, s_b)
    q_ea, q_eb = q_ea / s_a, q_eb / s_b
    xs = x
    vol_a = k[P.K_V0A] + k[P.K_AA] * xs
    vol_b = k[P.K_V0B] + k[P.K_AB] * (k[P.K_S] - xs)
    dy[P.Y_PP] = P.node_rate(pp, q_geo - q_relief - q_slip - q_pa - q_pb,
                             k[P.K_VH_P], 0.0, xb, 0.0, 0.0, xb, k)
    dy[P.Y_PA] = P.node_rate(pa, q_pa - q_at - q_int - q_ea, vol_a, k[P.K_AA] * v, xc,
                             k[P.K_VH_A], 0.0, xb, k)
    dy[P.Y_PB] = P.node_rate(pb, q_pb - q_bt + q_int - q_eb, vol_b, -k[P.K_AB] * v, xc,
                             k[P.K_VH_B], 0.0, xb, k)
    # integrated flows for the mass balance (reference m^3)
    dy[P.Y_MPUMP] = q_geo
    dy[P.Y_MRELIEF] = q_relief
    dy[P.Y_MSLIP] = q_slip
    dy[P.Y_MTANK] = q_bt + q_at
    dy[P.Y_MEXT] = q_ea + q_eb


@njit(cache=True)
def content(y: np.ndarray, k: np.ndarray) -> float:
    """Reference volume of oil held in the nodes P, A, B."""
    xb, xc = k[P.K_XAIR_BASE], k[P.K_XAIR_CH]
    xs = y[P.Y_X]
    vol_a = k[P.K_V0A] + k[P.K_AA] * xs
    vol_b = k[P.K_V0B] + k[P.K_AB] * (k[P.K_S] - xs)
    return (P.node_content(y[P.Y_PP], k[P.K_VH_P], xb, 0.0, xb, k)
            + P.node_content(y[P.Y_PA], vol_a, xc, k[P.K_VH_A], xb, k)
            + P.node_content(y[P.Y_PB], vol_b, xc, k[P.K_VH_B], xb, k))


@njit(cache=True)
def integrate(y0: np.ndarray, k: np.ndarray, ct: np.ndarray, cu: np.ndarray, dt: float,
              n_steps: int, out: np.ndarray) -> None:
    """RK4 from t = 0; ``out[i]`` = state after step i (``out[0]`` the initial state)."""
    n = y0.size
    y = y0.copy()
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    tmp = np.empty(n)
    out[0, :] = y
    for i in range(n_steps):
        t = i * dt
        rates(t, y, k, ct, cu, k1)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * dt * k1[j]
        rates(t + 0.5 * dt, tmp, k, ct, cu, k2)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * dt * k2[j]
        rates(t + 0.5 * dt, tmp, k, ct, cu, k3)
        for j in range(n):
            tmp[j] = y[j] + dt * k3[j]
        rates(t + dt, tmp, k, ct, cu, k4)
        for j in range(n):
            y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        P.after_step(y, k)
        out[i + 1, :] = y
