"""The truth generator's component laws, shared by its two model forms (lumped and MOC).

Written from the physics, not from the model's code; the forms are deliberately other
than the model's where the physics leaves a choice (regularisations, end stops, the
telescopic chamber's compliance, continuous-time sensor and spool lags). SI, absolute
pressures, +x = extending. Every law reads its coefficients from one parameter vector ``k``
(slots ``K_*`` below, filled by :func:`tests.truthgen.hidden.parameter_vector`).

Oil with entrained air (every volume; Merritt ch. 2, isothermal free air): the mixture's
specific volume per unit volume at ``p0``

    v(p) = (1 - x0) exp(-(p - p0)/Be) + x0 p0 / p           c(p) = -dv/dp

A node of geometric volumes V_j (air fractions x_j) holds the reference volume (mass / rho0)
``M = sum_j V_j / v_j(p)``; its pressure follows from the mass balance

    dp/dt = (sum Q_in - sum_j (dV_j/dt) / v_j) / sum_j (V_j c_j / v_j^2)

so the integrated flows and the stored content agree to the integrator's error (a test).

Orifice (valve paths, restrictions), turbulent with a smooth laminar core (own
regularisation; the model uses a piecewise laminar/turbulent law):

    Q = K dp / (dp^2 + dp_t^2)^(1/4)                   -> K sign(dp) sqrt(|dp|) for |dp| >> dp_t

Friction: regularised with ``tanh(v/v_eps)`` and a breakaway hump decaying exponentially
with speed (the model sticks by Karnopp's rule instead):

    F_coulomb = -(F_c + (F_s - F_c) exp(-|v|/v_br)) tanh(v/v_eps)

End stops: stiff unilateral spring-dampers (the model clamps inelastically).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

P_ATM = 101325.0
G = 9.80665

# -- parameter vector slots ----------------------------------------------------------------
(K_AA, K_AB, K_S, K_V0A, K_V0B, K_M, K_FCONST, K_BE, K_PTANK, K_PVAP,
 K_CV, K_UMAX, K_TAU_SPOOL, K_TDEAD, K_OVERLAP, K_DPT,
 K_QP, K_PRELIEF, K_GRELIEF, K_TSTART, K_TRAMP, K_KSLIP,
 K_XAIR_BASE, K_XAIR_CH, K_PAIR0,
 K_FC, K_FS, K_VBR, K_VEPS, K_B,
 K_STR_FC, K_STR_FS, K_STR_VS,
 K_LG_ON, K_LG_FC, K_LG_FS, K_LG_VS, K_LG_S0, K_LG_S1, K_LG_S2,
 K_SEAL_F0, K_SEAL_KP,
 K_LEAK_I, K_LEAK_A, K_LEAK_B,
 K_TC_ON, K_TC_X0, K_TC_KR, K_TC_PB, K_TC_SEAL, K_TC_VR, K_TC_V0,
 K_TC_A1, K_TC_A2, K_TC_A3, K_TC_E1, K_TC_E2, K_TC_E3,
 K_CU_L, K_CU_B, K_STOP_K, K_STOP_C,
 K_TAU_SENS, K_TAU_LAG,
 K_BAND_F, K_BAND_X0, K_BAND_X1, K_TLEAK_K, K_TLEAK_P, K_PLOAD_K, K_PLOAD_X0,
 K_VH_P, K_VH_A, K_VH_B) = range(74)
N_K = 74

# -- state slots shared by both forms (the lumped form adds the supply node P) ----------
(Y_X, Y_V, Y_PA, Y_PB, Y_SPOOL, Y_Z, Y_PT, Y_XT, Y_S1, Y_S2, Y_S3, Y_PP,
 Y_MPUMP, Y_MRELIEF, Y_MSLIP, Y_MTANK, Y_MEXT) = range(17)
N_Y = 17


@njit(cache=True)
def spec_volume(p: float, x0: float, p0: float, be: float) -> float:
    """Specific volume of oil with free air, per unit volume at p0."""
    p = max(p, 100.0)
    return (1.0 - x0) * math.exp(-(p - p0) / be) + x0 * p0 / p


@njit(cache=True)
def spec_compliance(p: float, x0: float, p0: float, be: float) -> float:
    """c(p) = -dv/dp of :func:`spec_volume` [1/Pa]."""
    p = max(p, 100.0)
    return (1.0 - x0) * math.exp(-(p - p0) / be) / be + x0 * p0 / (p * p)


@njit(cache=True)
def node_rate(p: float, q_net: float, v1: float, dv1: float, x1: float, v2: float, dv2: float,
              x2: float, k: np.ndarray) -> float:
    """dp/dt of a node of two sub-volumes (v1 with air x1, v2 with x2) and net inflow
    ``q_net`` [reference m^3/s]; dv1, dv2 their rates of change."""
    p0, be = k[K_PAIR0], k[K_BE]
    s1, s2 = spec_volume(p, x1, p0, be), spec_volume(p, x2, p0, be)
    cap = v1 * spec_compliance(p, x1, p0, be) / (s1 * s1) + \
        v2 * spec_compliance(p, x2, p0, be) / (s2 * s2)
    return (q_net - dv1 / s1 - dv2 / s2) / cap


@njit(cache=True)
def node_content(p: float, v1: float, x1: float, v2: float, x2: float, k: np.ndarray) -> float:
    """Reference volume held by a node (for the mass balance)."""
    p0, be = k[K_PAIR0], k[K_BE]
    return v1 / spec_volume(p, x1, p0, be) + v2 / spec_volume(p, x2, p0, be)


@njit(cache=True)
def mass_flow(q: float, s_from: float, s_to: float) -> float:
    """A volume flow ``q`` (positive from -> to) as reference volume (mass / rho0) per s,
    at the specific volume of the side it comes from."""
    return q / s_from if q >= 0.0 else q / s_to


@njit(cache=True)
def orifice(kk: float, dp: float, dpt: float) -> float:
    """Q = K dp / (dp^2 + dp_t^2)^(1/4)."""
    if kk <= 0.0:
        return 0.0
    return kk * dp / math.sqrt(math.sqrt(dp * dp + dpt * dpt))


@njit(cache=True)
def orifice_between(kk: float, dc: float, zs: float, dpt: float) -> float:
    """Flow through an orifice between two line ends: solve ``Q = orifice(K, dc - zs Q)``
    (monotone; safeguarded Newton inside the bracket [0, dc/zs])."""
    if kk <= 0.0 or dc == 0.0:
        return 0.0
    sgn = 1.0 if dc > 0.0 else -1.0
    adc = abs(dc)
    lo, hi = 0.0, adc / zs
    q = min(kk * math.sqrt(adc), hi) * 0.5
    for _ in range(60):
        dp = adc - zs * q
        r = dp * dp + dpt * dpt
        f = q - kk * dp / math.sqrt(math.sqrt(r))
        if f > 0.0:
            hi = q
        else:
            lo = q
        # d/dq of kk*g(dp): g'(dp) = (dp^2/2 + dpt^2) / r^(5/4)
        dg = (0.5 * dp * dp + dpt * dpt) / (r * math.sqrt(math.sqrt(r)))
        df = 1.0 + kk * zs * dg
        q_new = q - f / df
        if not (lo < q_new < hi):
            q_new = 0.5 * (lo + hi)
        if abs(q_new - q) <= 1e-13 * (abs(q) + 1e-12):
            q = q_new
            break
        q = q_new
    return sgn * q


@njit(cache=True)
def command_at(t: float, ct: np.ndarray, cu: np.ndarray) -> float:
    """Piecewise-constant command: the value of the last change at or before t."""
    u = 0.0
    for i in range(ct.size):
        if ct[i] <= t:
            u = cu[i]
        else:
            break
    return u


@njit(cache=True)
def spool_target(t: float, k: np.ndarray, ct: np.ndarray, cu: np.ndarray) -> float:
    """What the spool is driven to: the command, delayed and saturated."""
    u = command_at(t - k[K_TDEAD], ct, cu)
    umax = k[K_UMAX]
    return max(-umax, min(umax, u))


@njit(cache=True)
def opening(spool: float, k: np.ndarray) -> float:
    """Effective opening [V] after the overlap dead band (signed)."""
    a = abs(spool) - k[K_OVERLAP]
    if a <= 0.0:
        return 0.0
    return a if spool > 0.0 else -a


@njit(cache=True)
def pump_geometric(t: float, k: np.ndarray) -> float:
    """Pump flow before relief and slip: linear run-up from the motor's start."""
    tau = t - k[K_TSTART]
    if tau <= 0.0:
        return 0.0
    ramp = k[K_TRAMP]
    frac = 1.0 if ramp <= 0.0 else min(tau / ramp, 1.0)
    return k[K_QP] * frac


@njit(cache=True)
def tele_area(xt: float, k: np.ndarray) -> float:
    """Area of the telescopic stage being pushed in after xt of travel (0: all in)."""
    if xt < k[K_TC_E1]:
        return k[K_TC_A1]
    if xt < k[K_TC_E2]:
        return k[K_TC_A2]
    if xt < k[K_TC_E3]:
        return k[K_TC_A3]
    return 0.0


@njit(cache=True)
def tele_volume(xt: float, k: np.ndarray) -> float:
    """Oil volume in the telescopic cylinder (dead volume + stages not yet pushed in)."""
    vol = k[K_TC_V0]
    ends = (k[K_TC_E1], k[K_TC_E2], k[K_TC_E3])
    areas = (k[K_TC_A1], k[K_TC_A2], k[K_TC_A3])
    start = 0.0
    for i in range(3):
        left = ends[i] - max(xt, start)
        if left > 0.0:
            vol += areas[i] * min(left, ends[i] - start)
        start = ends[i]
    return vol


@njit(cache=True)
def tele_contact(x: float, v: float, xt: float, k: np.ndarray) -> bool:
    return k[K_TC_ON] > 0.0 and v > 0.0 and (x - k[K_TC_X0]) >= xt - 1e-7


@njit(cache=True)
def smooth_box(x: float, x0: float, x1: float, w: float) -> float:
    return 0.25 * (1.0 + math.tanh((x - x0) / w)) * (1.0 + math.tanh((x1 - x) / w))


@njit(cache=True)
def piston_force(x: float, v: float, pa: float, pb: float, z: float, pt: float, xt: float,
                 k: np.ndarray) -> tuple[float, float]:
    """Net force on the piston [N] and the LuGre bristle rate dz/dt."""
    pag, pbg = pa - P_ATM, pb - P_ATM
    f = pag * k[K_AA] - pbg * k[K_AB] + k[K_FCONST]
    th = math.tanh(v / k[K_VEPS])
    av = abs(v)
    # base Coulomb friction with a breakaway hump
    f -= (k[K_FC] + (k[K_FS] - k[K_FC]) * math.exp(-av / k[K_VBR])) * th
    # Stribeck (hidden)
    if k[K_STR_VS] > 0.0:
        r = v / k[K_STR_VS]
        f -= (k[K_STR_FC] + (k[K_STR_FS] - k[K_STR_FC]) * math.exp(-r * r)) * th
    f -= k[K_B] * v
    # seal friction rising with the sealed pressures
    f -= (k[K_SEAL_F0] + k[K_SEAL_KP] * (max(pag, 0.0) + max(pbg, 0.0))) * th
    dz = 0.0
    if k[K_LG_ON] > 0.0:
        r = v / k[K_LG_VS]
        g = k[K_LG_FC] + (k[K_LG_FS] - k[K_LG_FC]) * math.exp(-r * r)
        dz = v - k[K_LG_S0] * av * z / max(g, 1e-9)
        f -= k[K_LG_S0] * z + k[K_LG_S1] * dz + k[K_LG_S2] * v
    # end cushions: damping growing with the depth into the cushion, moving towards the end
    if k[K_CU_B] > 0.0:
        length = k[K_CU_L]
        depth = x - (k[K_S] - length) if v > 0.0 else length - x
        if depth > 0.0:
            f -= k[K_CU_B] * min(depth / length, 1.0) * v
    # not in the library: a friction band over part of the stroke, a position-dependent load
    if k[K_BAND_F] > 0.0:
        f -= k[K_BAND_F] * smooth_box(x, k[K_BAND_X0], k[K_BAND_X1], 2e-3) * th
    if k[K_PLOAD_K] > 0.0:
        f -= k[K_PLOAD_K] * max(x - k[K_PLOAD_X0], 0.0)
    # telescopic cylinder pushed in by the rod
    if tele_contact(x, v, xt, k):
        area = tele_area(xt, k)
        if area > 0.0:
            amax = max(k[K_TC_A1], max(k[K_TC_A2], k[K_TC_A3]))
            f_t = area * max(pt - P_ATM, 0.0) + k[K_TC_SEAL] * area / amax
            f -= f_t * math.tanh(v / k[K_TC_VR])
    # end stops: stiff unilateral spring-dampers
    if x > k[K_S]:
        f -= max(k[K_STOP_K] * (x - k[K_S]) + k[K_STOP_C] * v, 0.0)
    elif x < 0.0:
        f += max(-k[K_STOP_K] * x - k[K_STOP_C] * v, 0.0)
    return f, dz


@njit(cache=True)
def chamber_leaks(pa: float, pb: float, k: np.ndarray) -> tuple[float, float, float]:
    """(internal A->B, external out of A, external out of B) [m^3/s]."""
    q_int = k[K_LEAK_I] * (pa - pb)
    q_a = k[K_LEAK_A] * max(pa - P_ATM, 0.0)
    q_a += k[K_TLEAK_K] * max(pa - P_ATM - k[K_TLEAK_P], 0.0)
    q_b = k[K_LEAK_B] * max(pb - P_ATM, 0.0)
    return q_int, q_a, q_b


@njit(cache=True)
def common_rates(t: float, y: np.ndarray, k: np.ndarray, ct: np.ndarray, cu: np.ndarray,
                 dy: np.ndarray) -> None:
    """Rates of the states both forms share: piston, spool, bristles, telescopic chamber,
    sensors. The chamber pressures' rates are left to the form (they depend on the hoses)."""
    x, v, pa, pb = y[Y_X], y[Y_V], y[Y_PA], y[Y_PB]
    z, pt, xt = y[Y_Z], y[Y_PT], y[Y_XT]
    f, dz = piston_force(x, v, pa, pb, z, pt, xt, k)
    dy[Y_X] = v
    dy[Y_V] = f / k[K_M]
    dy[Y_SPOOL] = (spool_target(t, k, ct, cu) - y[Y_SPOOL]) / k[K_TAU_SPOOL]
    dy[Y_Z] = dz
    if k[K_TC_ON] > 0.0:
        q_in = 0.0
        dxt = 0.0
        if tele_contact(x, v, xt, k):
            dxt = v
            q_in = tele_area(xt, k) * v
        # the restriction passes a volume flow at the upstream side's specific volume: as
        # reference volume (mass / rho0) like every other orifice of the generator (taken as
        # it was, the chamber lost 2 % too much oil at 180 bar: p/Be, 4 % in the pressure)
        p_back = P_ATM + k[K_TC_PB]
        q_out = mass_flow(orifice(k[K_TC_KR], pt - p_back, k[K_DPT]),
                          spec_volume(pt, k[K_XAIR_BASE], k[K_PAIR0], k[K_BE]),
                          spec_volume(p_back, k[K_XAIR_BASE], k[K_PAIR0], k[K_BE]))
        vol = tele_volume(xt, k)
        # the volume shrinks by the displaced oil (dV/dt = -q_in); the oil leaves by q_out
        dy[Y_PT] = node_rate(pt, -q_out, vol, -q_in, k[K_XAIR_BASE], 0.0, 0.0, 0.0, k) \
            if vol > 0.0 else 0.0
        dy[Y_XT] = dxt
    else:
        dy[Y_PT] = 0.0
        dy[Y_XT] = 0.0
    dy[Y_S1] = (pa - P_ATM - y[Y_S1]) / k[K_TAU_SENS]
    dy[Y_S2] = (pb - P_ATM - y[Y_S2]) / k[K_TAU_SENS]
    dy[Y_S3] = (y[Y_S1] - y[Y_S3]) / k[K_TAU_LAG] if k[K_TAU_LAG] > 0.0 else 0.0


@njit(cache=True)
def after_step(y: np.ndarray, k: np.ndarray) -> None:
    """Projections after a step: the telescopic stays pushed in; pressures above zero."""
    if k[K_TC_ON] > 0.0:
        travel = y[Y_X] - k[K_TC_X0]
        if travel > y[Y_XT]:
            y[Y_XT] = travel
    for i in (Y_PA, Y_PB, Y_PT, Y_PP):
        if y[i] < k[K_PVAP]:
            y[i] = k[K_PVAP]
