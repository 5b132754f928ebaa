"""Truth form 2: each hose a distributed line, solved by the method of characteristics.

Line (Wylie & Streeter, *Fluid Transients*, ch. 3; laminar unsteady friction after Zielke
1968 with the 5-term weighting-function approximation of Schohl 1993 / Vardy-Brown): with
``B = rho a / A`` and reach ``dx = a dt``,

    C+:  p_i = Cp - B Q_i,   Cp = p_{i-1} + B Q_{i-1} - dx J_{i-1}
    C-:  p_i = Cm + B Q_i,   Cm = p_{i+1} - B Q_{i+1} + dx J_{i+1}

    J = R' Q + (R'/2) sum_k y_k,   R' = 128 mu / (pi d^4)        (steady laminar + unsteady)
    y_k <- exp(-n_k dtau) y_k + m_k exp(-n_k dtau / 2) dQ,        dtau = 4 nu dt / d^2
    W(tau) ~ sum_k m_k exp(-n_k tau),  m = (1.051, 2.358, 9.021, 29.47, 79.55),
                                        n = (26.65, 100, 669, 3925, 19620)

so a steady flow Q loses ``128 mu L Q / (pi d^4)`` over the line and water hammer decays
faster than with steady friction alone. Below the vapour pressure a node holds at it and
opens a vapour cavity (discrete vapour cavity model, Wylie 1984) that must refill before
the pressure rises again. Each hose gets a whole number of reaches at the common step; its
wave speed is adjusted to fit (by under 1 % at 2e-5 s).

Boundaries: the pump (flow source with relief and slip, piecewise linear, solved exactly)
at the P hose's start; the valve's orifices between the P hose's end and the A, B, T hoses'
starts (:func:`parts.orifice_between`, the smooth orifice law against both characteristics);
the cylinder chambers at the A and B hoses' ends (their pressures are RK4 states, fed by
``(Cp - p)/B`` over the step); the tank at the T hose's end. Everything else (piston,
friction, spool, sensors, telescopic) as in :mod:`.lumped`, by RK4 at the same step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import parts as P

M_K = np.array([1.051, 2.358, 9.021, 29.47, 79.55])
N_K = np.array([26.65, 100.0, 669.0, 3925.0, 19620.0])
LINES = ("P", "A", "B", "T")  # pump->valve, valve->cylinder A, valve->cylinder B, valve->tank


@njit(cache=True)
def interior(p, q, qu, cav, yk, g0, n, bz, rdx, unst, pvap, dt, pn, qn, qun, cavn):
    """Nodes g0+1 .. g0+n-1 of one line from the old arrays to the new ones."""
    for g in range(g0 + 1, g0 + n):
        sa = 0.0
        sb = 0.0
        if unst:
            for j in range(yk.shape[0]):
                sa += yk[j, g - 1]
                sb += yk[j, g + 1]
        cp = p[g - 1] + bz * q[g - 1] - rdx * (q[g - 1] + 0.5 * sa)
        cm = p[g + 1] - bz * qu[g + 1] + rdx * (qu[g + 1] + 0.5 * sb)
        pp = 0.5 * (cp + cm)
        if pp < pvap or cav[g] > 0.0:
            q_up = (cp - pvap) / bz
            q_dn = (pvap - cm) / bz
            c = cav[g] + (q_dn - q_up) * dt
            if c > 0.0:
                pn[g], qn[g], qun[g], cavn[g] = pvap, q_dn, q_up, c
                continue
        pn[g] = pp
        qn[g] = qun[g] = (cp - cm) / (2.0 * bz)
        cavn[g] = 0.0


@njit(cache=True)
def end_constants(p, q, qu, yk, g0, n, bz, rdx, unst):
    """(Cm at the line's start, Cp at its end) from the old arrays."""
    s1 = 0.0
    s2 = 0.0
    if unst:
        for j in range(yk.shape[0]):
            s1 += yk[j, g0 + 1]
            s2 += yk[j, g0 + n - 1]
    cm0 = p[g0 + 1] - bz * qu[g0 + 1] + rdx * (qu[g0 + 1] + 0.5 * s1)
    g = g0 + n - 1
    cpn = p[g] + bz * q[g] - rdx * (q[g] + 0.5 * s2)
    return cm0, cpn


@njit(cache=True)
def friction_history(yk, qold, qnew, decay, gain):
    for g in range(qnew.size):
        dq = qnew[g] - qold[g]
        for j in range(yk.shape[0]):
            yk[j, g] = decay[j] * yk[j, g] + gain[j] * dq


@njit(cache=True)
def _set_end(pn, qn, qun, g, c, bz, qq, is_end, pvap) -> int:
    """A line end at the valve: ``p = Cp - B Q`` (line's end) or ``Cm + B Q`` (start), Q
    the flow in +x; held at the vapour pressure (flow from the characteristic) if below."""
    pe = c - bz * qq if is_end else c + bz * qq
    hit = 0
    if pe < pvap:
        pe = pvap
        qq = (c - pe) / bz if is_end else (pe - c) / bz
        hit = 1
    pn[g], qn[g], qun[g] = pe, qq, qq
    return hit


@njit(cache=True)
def chamber_rates(t, y, k, ct, cu, cpa, za, cpb, zb, dy):
    P.common_rates(t, y, k, ct, cu, dy)
    x, v, pa, pb = y[P.Y_X], y[P.Y_V], y[P.Y_PA], y[P.Y_PB]
    xb, xc = k[P.K_XAIR_BASE], k[P.K_XAIR_CH]
    p0, be = k[P.K_PAIR0], k[P.K_BE]
    s_a = P.spec_volume(pa, xc, p0, be)
    s_b = P.spec_volume(pb, xc, p0, be)
    q_int, q_ea, q_eb = P.chamber_leaks(pa, pb, k)
    q_int = P.mass_flow(q_int, s_a, s_b)
    qa = (cpa - pa) / za / s_a
    qb = (cpb - pb) / zb / s_b
    vol_a = k[P.K_V0A] + k[P.K_AA] * x
    vol_b = k[P.K_V0B] + k[P.K_AB] * (k[P.K_S] - x)
    dy[P.Y_PA] = P.node_rate(pa, qa - q_int - q_ea / s_a, vol_a, k[P.K_AA] * v, xc,
                             0.0, 0.0, xb, k)
    dy[P.Y_PB] = P.node_rate(pb, qb + q_int - q_eb / s_b, vol_b, -k[P.K_AB] * v, xc,
                             0.0, 0.0, xb, k)
    dy[P.Y_PP] = 0.0
    dy[P.Y_MPUMP] = dy[P.Y_MRELIEF] = dy[P.Y_MSLIP] = dy[P.Y_MTANK] = 0.0
    dy[P.Y_MEXT] = (q_ea + q_eb)


@njit(cache=True)
def run_kernel(y0, k, ct, cu, dt, n_steps, g0s, ns, bzs, rdxs, unst, decay, gain, out):
    """The rig with four MOC hoses; ``out[i]`` = lumped state after step i."""
    n_nodes = g0s[3] + ns[3] + 1
    p = np.full(n_nodes, y0[P.Y_PA])
    q = np.zeros(n_nodes)
    qu = np.zeros(n_nodes)
    cav = np.zeros(n_nodes)
    pn, qn, qun, cavn = p.copy(), q.copy(), qu.copy(), cav.copy()
    yk = np.zeros((decay.size, n_nodes))
    pvap = k[P.K_PVAP]
    pt = k[P.K_PTANK]
    dpt = k[P.K_DPT]
    ny = y0.size
    y = y0.copy()
    k1, k2, k3, k4, tmp = (np.empty(ny), np.empty(ny), np.empty(ny), np.empty(ny),
                           np.empty(ny))
    out[0, :] = y
    gp, ga, gb, gt = g0s[0], g0s[1], g0s[2], g0s[3]
    np_, na, nb, nt = ns[0], ns[1], ns[2], ns[3]
    bp, ba, bb, bt = bzs[0], bzs[1], bzs[2], bzs[3]
    floors = 0
    for i in range(n_steps):
        t = i * dt
        cm0_p, cpn_p = end_constants(p, q, qu, yk, gp, np_, bp, rdxs[0], unst)
        cm0_a, cpn_a = end_constants(p, q, qu, yk, ga, na, ba, rdxs[1], unst)
        cm0_b, cpn_b = end_constants(p, q, qu, yk, gb, nb, bb, rdxs[2], unst)
        cm0_t, cpn_t = end_constants(p, q, qu, yk, gt, nt, bt, rdxs[3], unst)
        for li in range(4):
            interior(p, q, qu, cav, yk, g0s[li], ns[li], bzs[li], rdxs[li], unst, pvap, dt,
                     pn, qn, qun, cavn)
        # lumped states over the step, the chambers fed through their hoses' C+
        chamber_rates(t, y, k, ct, cu, cpn_a, ba, cpn_b, bb, k1)
        for j in range(ny):
            tmp[j] = y[j] + 0.5 * dt * k1[j]
        chamber_rates(t + 0.5 * dt, tmp, k, ct, cu, cpn_a, ba, cpn_b, bb, k2)
        for j in range(ny):
            tmp[j] = y[j] + 0.5 * dt * k2[j]
        chamber_rates(t + 0.5 * dt, tmp, k, ct, cu, cpn_a, ba, cpn_b, bb, k3)
        for j in range(ny):
            tmp[j] = y[j] + dt * k3[j]
        chamber_rates(t + dt, tmp, k, ct, cu, cpn_a, ba, cpn_b, bb, k4)
        for j in range(ny):
            y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        P.after_step(y, k)
        # boundaries at t + dt
        # pump at the P hose's start
        qg = P.pump_geometric(t + dt, k)
        ks = k[P.K_KSLIP]
        q0 = (qg - ks * (cm0_p - pt)) / (1.0 + ks * bp)
        p0 = cm0_p + bp * q0
        q_rel = 0.0
        if p0 > k[P.K_PRELIEF]:
            gr = k[P.K_GRELIEF]
            q0 = (qg - ks * (cm0_p - pt) - gr * (cm0_p - k[P.K_PRELIEF])) / \
                (1.0 + (ks + gr) * bp)
            p0 = cm0_p + bp * q0
            q_rel = gr * (p0 - k[P.K_PRELIEF])
        if p0 < pvap:
            p0 = pvap
            q0 = (p0 - cm0_p) / bp
            floors += 1
        pn[gp], qn[gp], qun[gp] = p0, q0, q0
        # valve between the P hose's end and the A, B, T hoses' starts
        ueff = P.opening(y[P.Y_SPOOL], k)
        kk = k[P.K_CV] * abs(ueff)
        q_pa = q_bt = q_pb = q_at = 0.0
        if ueff > 0.0:
            q_pa = P.orifice_between(kk, cpn_p - cm0_a, bp + ba, dpt)
            q_bt = P.orifice_between(kk, cm0_b - cm0_t, bb + bt, dpt)
        elif ueff < 0.0:
            q_pb = P.orifice_between(kk, cpn_p - cm0_b, bp + bb, dpt)
            q_at = P.orifice_between(kk, cm0_a - cm0_t, ba + bt, dpt)
        floors += _set_end(pn, qn, qun, gp + np_, cpn_p, bp, q_pa + q_pb, True, pvap)
        floors += _set_end(pn, qn, qun, ga, cm0_a, ba, q_pa - q_at, False, pvap)
        floors += _set_end(pn, qn, qun, gb, cm0_b, bb, q_pb - q_bt, False, pvap)
        floors += _set_end(pn, qn, qun, gt, cm0_t, bt, q_bt + q_at, False, pvap)
        # chambers at the A and B hoses' ends, tank at the T hose's end
        g = ga + na
        pn[g], qn[g], qun[g] = y[P.Y_PA], (cpn_a - y[P.Y_PA]) / ba, (cpn_a - y[P.Y_PA]) / ba
        g = gb + nb
        pn[g], qn[g], qun[g] = y[P.Y_PB], (cpn_b - y[P.Y_PB]) / bb, (cpn_b - y[P.Y_PB]) / bb
        g = gt + nt
        pn[g], qn[g], qun[g] = pt, (cpn_t - pt) / bt, (cpn_t - pt) / bt
        for g in (gp, ga, gb, gt, ga + na, gb + nb, gt + nt, gp + np_):
            cavn[g] = 0.0
        if unst:
            friction_history(yk, q, qn, decay, gain)
        p, pn = pn, p
        q, qn = qn, q
        qu, qun = qun, qu
        cav, cavn = cavn, cav
        y[P.Y_PP] = p[gp + np_]  # the valve's P port
        y[P.Y_MPUMP] += q0 * dt
        y[P.Y_MRELIEF] += q_rel * dt
        y[P.Y_MTANK] += q[gt + nt] * dt
        out[i + 1, :] = y
    return floors


def line_layout(spec, dt: float, friction: bool):
    """Per hose: first node index, reaches, impedance, friction per reach, wave speed."""
    rho, mu = spec.density, spec.dynamic_viscosity
    a0 = math.sqrt(spec.bulk_modulus / rho)
    g0s, ns, bzs, rdxs, speeds = [], [], [], [], []
    g = 0
    for name in LINES:
        hose = getattr(spec, f"hose_{name.lower()}")
        n = max(4, round(hose.length / (a0 * dt)))
        a = hose.length / (n * dt)
        g0s.append(g)
        ns.append(n)
        bzs.append(rho * a / hose.area)
        r = 128.0 * mu / (math.pi * hose.bore**4)
        rdxs.append(r * hose.length / n if friction else 0.0)
        speeds.append(a)
        g += n + 1
    return (np.array(g0s), np.array(ns), np.array(bzs), np.array(rdxs), np.array(speeds))


def run_moc(spec, y0, k, ct, cu, dt, n_steps, friction: bool = True):
    g0s, ns, bzs, rdxs, speeds = line_layout(spec, dt, friction)
    bores = {spec.hose_p.bore, spec.hose_a.bore, spec.hose_b.bore, spec.hose_t.bore}
    if len(bores) != 1:
        raise ValueError("moc: the unsteady friction history assumes one hose bore")
    d = bores.pop()
    dtau = 4.0 * spec.kinematic_viscosity * dt / d**2
    decay = np.exp(-N_K * dtau)
    gain = M_K * np.exp(-N_K * dtau / 2.0)
    out = np.empty((n_steps + 1, P.N_Y))
    floors = run_kernel(y0, k, ct, cu, dt, n_steps, g0s, ns, bzs, rdxs, friction, decay, gain,
                        out)
    return out, {"reaches": ns.tolist(), "wave_speeds": speeds.tolist(),
                 "vapour_floor_events": int(floors)}


# -- one line on its own, for the tests ------------------------------------------------
@njit(cache=True)
def _single_kernel(n, bz, rdx, unst, decay, gain, p_in, q_out_t, dt, pvap, p_init, q_init,
                   out_p, out_q):
    """A line fed at its start by a reservoir at ``p_in`` and drained at its end by the
    prescribed flow ``q_out_t[i]`` (a closing valve: 0)."""
    p = np.full(n + 1, p_init)
    # steady friction gradient of the initial flow
    for g in range(n + 1):
        p[g] = p_init - rdx * q_init * g
    q = np.full(n + 1, q_init)
    qu = q.copy()
    cav = np.zeros(n + 1)
    pn, qn, qun, cavn = p.copy(), q.copy(), qu.copy(), cav.copy()
    yk = np.zeros((decay.size, n + 1))
    for i in range(q_out_t.size):
        cm0, cpn = end_constants(p, q, qu, yk, 0, n, bz, rdx, unst)
        interior(p, q, qu, cav, yk, 0, n, bz, rdx, unst, pvap, dt, pn, qn, qun, cavn)
        pn[0] = p_in
        qn[0] = qun[0] = (p_in - cm0) / bz
        qe = q_out_t[i]
        pe = cpn - bz * qe
        if pe < pvap:
            pe = pvap
        pn[n], qn[n], qun[n] = pe, qe, qe
        cavn[0] = cavn[n] = 0.0
        if unst:
            friction_history(yk, q, qn, decay, gain)
        p, pn = pn, p
        q, qn = qn, q
        qu, qun = qun, qu
        cav, cavn = cavn, cav
        out_p[i] = p[n]
        out_q[i] = q[0]


def single_line(length: float, bore: float, density: float, kinematic_viscosity: float,
                bulk_modulus: float, p_in: float, q_out: np.ndarray, dt: float, *,
                friction: bool = True, unsteady: bool = True, q_init: float = 0.0,
                vapour_pressure: float = 2.0e3) -> tuple[np.ndarray, np.ndarray]:
    """Pressure at the line's end and flow at its start, per step, for ``q_out`` per step."""
    a0 = math.sqrt(bulk_modulus / density)
    n = max(4, round(length / (a0 * dt)))
    a = length / (n * dt)
    area = math.pi * bore**2 / 4.0
    bz = density * a / area
    mu = density * kinematic_viscosity
    rdx = 128.0 * mu / (math.pi * bore**4) * length / n if friction else 0.0
    dtau = 4.0 * kinematic_viscosity * dt / bore**2
    decay = np.exp(-N_K * dtau)
    gain = M_K * np.exp(-N_K * dtau / 2.0)
    out_p = np.empty(q_out.size)
    out_q = np.empty(q_out.size)
    _single_kernel(n, bz, rdx, friction and unsteady, decay, gain, p_in,
                   np.asarray(q_out, float), dt, vapour_pressure, p_in, q_init, out_p, out_q)
    return out_p, out_q
