"""Truth form 3 (``pi``): hoses as lumped pi-segments, a stiff implicit integrator (BDF2).

A third model form of the same rig, other than :mod:`.lumped` (no hose dynamics, RK4) and
:mod:`.moc` (distributed lines): every hose is ``N_SEG`` R-L segments between ``N_SEG + 1``
capacitive nodes (half a segment's volume at each end node; the end node at the cylinder is
the chamber itself, the one at the tank is the tank). Per segment of length ``l``
(Watton, *Fundamentals of Fluid Power Control*, sec. 3.5; Beater, *Pneumatic and
Hydraulic Drives*, the lumped line):

    rho l / A  dq/dt = p_up - p_down - R q,     R = 128 mu l / (pi d^4)  (Hagen-Poiseuille)

(``q`` a reference-volume flow, mass / rho0). Node capacitance from the node's oil and the
hose wall: the hose volume swells as a thin-walled tube (Merritt, *Hydraulic Control
Systems*, eq. 2-31), ``V(p) = V0 (1 + (p - p_atm)/Be_wall)``; the node holds ``V(p)/v(p)``.

Oil with a pressure-dependent bulk modulus (Murnaghan: tangent modulus linear in pressure,
``Be(p) = Be0 + K1 (p - p_atm)``, K1 = 11 for mineral oil, Totten, *Handbook of Hydraulic
Fluid Technology*, ch. 3), ``Be0`` set so that ``Be(100 bar) = `` the rig YAML's modulus,
plus the generator's free air (isothermal, Merritt ch. 2):

    v(p) = (1 - x0) (1 + K1 (p - p_atm)/Be0)^(-1/K1) + x0 p_atm / p

Spool: second order, as valve data sheets give it (a natural frequency and a damping ratio),
``U'' = w^2 (U_in - U) - 2 zeta w U'``, zeta = ``SPOOL_ZETA``, ``w = 2 zeta / tau`` so that
the response's first moment (its mean delay) is the YAML's (or the hidden
``valve_time_constant``'s) time constant ``tau``.

Pump: an axial piston pump of ``PISTONS`` pistons, kinematic flow ripple (Ivantysyn and
Ivantysynova, *Hydrostatic Pumps and Motors*, ch. 4): each piston delivers ``~ max(sin,
0)`` of the shaft angle, ``Q = Q_mean (pi / z) sum_i max(sin(theta + 2 pi i / z), 0)``
(1.5 % peak to peak at 2 z n for z = 9). Relief: a direct-acting poppet (Manring,
*Hydraulic Control Systems*, ch. 5): opening proportional to the overpressure, orifice flow
through it, ``Q = K_r (p - p_crack) sqrt(p - p_tank)``, ``K_r`` set so that the pump's full
flow passes at the YAML's override ``p_crack + Q_pump / G_relief`` (its pressure-override
slope). Valve paths, leaks, friction, telescopic chamber, sensors: :mod:`.parts`.

Integrator: BDF2 at a fixed step (default 5e-5 s; backward Euler for the first step),
modified Newton with a finite-difference Jacobian kept while Newton converges, refreshed
when it does not (then the step is retried; if it still fails, four backward-Euler substeps
with fresh Jacobians). A-stable: the telescopic contact's regularised band and the stiff
end stops need no finer step here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import parts as P
from .rigspec import RigSpec

N_SEG = 3  # segments per hose
PISTONS = 9
SPOOL_ZETA = 0.7
K1_OIL = 11.0  # d(Be)/dp of mineral oil
P_BE_REF = 100.0e5  # gauge pressure at which Be(p) equals the YAML's modulus
WALL_MODULUS = 4.0e9  # Be_wall = E s / d of a two-wire braided hose [Pa]

# extra state slots after parts' N_Y: spool velocity, then per hose (P, A, B, T) its free
# node pressures (N_SEG each) and segment flows (N_SEG each)
Y_SV = P.N_Y
N_STATE = P.N_Y + 1 + 4 * 2 * N_SEG

# extra coefficients (vector ``e``)
E_BE0, E_K1, E_BEW, E_KR, E_OMEGA_PUMP, E_ZETA = range(6)
E_R, E_L, E_VN = 6, 10, 14  # per hose: segment resistance, inertance, node volume (4 each)
N_E = 18


def p_slot(h: int, j: int) -> int:
    """State slot of hose h's free node j (0 .. N_SEG - 1)."""
    return P.N_Y + 1 + h * 2 * N_SEG + j


def q_slot(h: int, j: int) -> int:
    return P.N_Y + 1 + h * 2 * N_SEG + N_SEG + j


@njit(cache=True)
def spec_volume(p: float, x0: float, be0: float, k1: float) -> float:
    """Specific volume per unit volume at 1 atm: Murnaghan oil plus free air."""
    p = max(p, 100.0)
    return (1.0 - x0) * (1.0 + k1 * (p - P.P_ATM) / be0) ** (-1.0 / k1) + x0 * P.P_ATM / p


@njit(cache=True)
def spec_compliance(p: float, x0: float, be0: float, k1: float) -> float:
    """-dv/dp of :func:`spec_volume`."""
    p = max(p, 100.0)
    base = 1.0 + k1 * (p - P.P_ATM) / be0
    return (1.0 - x0) * base ** (-1.0 / k1 - 1.0) / be0 + x0 * P.P_ATM / (p * p)


@njit(cache=True)
def node_dp(p, q_net, vol, dvol, x0, wall, e):
    """dp/dt of a node of geometric volume ``vol`` (rate ``dvol``, free air ``x0``), walls of
    modulus ``wall`` (0: rigid) and net inflow ``q_net`` [reference m^3/s]."""
    be0, k1 = e[E_BE0], e[E_K1]
    s = spec_volume(p, x0, be0, k1)
    c = spec_compliance(p, x0, be0, k1)
    v = vol
    dvdp = 0.0
    if wall > 0.0:
        v = vol * (1.0 + (p - P.P_ATM) / wall)
        dvdp = vol / wall
    cap = v * c / (s * s) + dvdp / s
    return (q_net - dvol / s) / cap


@njit(cache=True)
def ripple(theta: float) -> float:
    """Kinematic flow of PISTONS pistons, per unit mean flow."""
    acc = 0.0
    for i in range(PISTONS):
        acc += max(math.sin(theta + 2.0 * math.pi * i / PISTONS), 0.0)
    return acc * math.pi / PISTONS


@njit(cache=True)
def shaft_angle(t: float, k: np.ndarray, omega: float) -> float:
    """Shaft angle after the start, the speed run up linearly over the ramp."""
    tau = t - k[P.K_TSTART]
    if tau <= 0.0:
        return 0.0
    ramp = k[P.K_TRAMP]
    if ramp <= 0.0:
        return omega * tau
    if tau < ramp:
        return omega * tau * tau / (2.0 * ramp)
    return omega * (tau - 0.5 * ramp)


@njit(cache=True)
def rates(t, y, k, e, ct, cu, dy):
    P.common_rates(t, y, k, ct, cu, dy)
    x, v, pa, pb, pp = y[P.Y_X], y[P.Y_V], y[P.Y_PA], y[P.Y_PB], y[P.Y_PP]
    ptank = k[P.K_PTANK]
    xb, xc = k[P.K_XAIR_BASE], k[P.K_XAIR_CH]
    be0, k1, wall = e[E_BE0], e[E_K1], e[E_BEW]
    nseg = N_SEG
    # spool, second order (overrides the parts' first-order lag)
    w = 2.0 * e[E_ZETA] / k[P.K_TAU_SPOOL]
    sv = y[Y_SV]
    dy[P.Y_SPOOL] = sv
    dy[Y_SV] = w * w * (P.spool_target(t, k, ct, cu) - y[P.Y_SPOOL]) - 2.0 * e[E_ZETA] * w * sv
    # node pressures along each hose: index 0 .. nseg (hose P: 0 = pump end (Y_PP), nseg =
    # valve; A, B: 0 = valve, nseg = chamber; T: 0 = valve, nseg = tank)
    base = P.N_Y + 1
    pn = np.empty((4, nseg + 1))
    for h in range(4):
        off = base + h * 2 * nseg
        if h == 0:
            pn[0, 0] = pp
            for j in range(nseg):
                pn[0, j + 1] = y[off + j]
        else:
            for j in range(nseg):
                pn[h, j] = y[off + j]
        if h == 1:
            pn[1, nseg] = pa
        elif h == 2:
            pn[2, nseg] = pb
        elif h == 3:
            pn[3, nseg] = ptank
    # segment flows' rates (reference volume)
    for h in range(4):
        off = base + h * 2 * nseg + nseg
        for j in range(nseg):
            q = y[off + j]
            dy[off + j] = (pn[h, j] - pn[h, j + 1] - e[E_R + h] * q) / e[E_L + h]
    # valve: orifices between the valve-end nodes
    p_vp, p_va, p_vb, p_vt = pn[0, nseg], pn[1, 0], pn[2, 0], pn[3, 0]
    ueff = P.opening(y[P.Y_SPOOL], k)
    kk = k[P.K_CV] * abs(ueff)
    dpt = k[P.K_DPT]
    s_vp = spec_volume(p_vp, xb, be0, k1)
    s_va = spec_volume(p_va, xb, be0, k1)
    s_vb = spec_volume(p_vb, xb, be0, k1)
    s_vt = spec_volume(p_vt, xb, be0, k1)
    q_pa = q_bt = q_pb = q_at = 0.0
    if ueff > 0.0:
        q_pa = P.mass_flow(P.orifice(kk, p_vp - p_va, dpt), s_vp, s_va)
        q_bt = P.mass_flow(P.orifice(kk, p_vb - p_vt, dpt), s_vb, s_vt)
    elif ueff < 0.0:
        q_pb = P.mass_flow(P.orifice(kk, p_vp - p_vb, dpt), s_vp, s_vb)
        q_at = P.mass_flow(P.orifice(kk, p_va - p_vt, dpt), s_va, s_vt)
    # pump (ripple), slip and poppet relief at the pump-end node
    s_pp = spec_volume(pp, xb, be0, k1)
    q_geo = P.pump_geometric(t, k) * ripple(shaft_angle(t, k, e[E_OMEGA_PUMP])) / s_pp
    over = pp - k[P.K_PRELIEF]
    q_relief = e[E_KR] * over * math.sqrt(max(pp - ptank, 0.0)) / s_pp if over > 0.0 else 0.0
    q_slip = k[P.K_KSLIP] * (pp - ptank) / s_pp
    # node balances
    for h in range(4):
        offp = base + h * 2 * nseg
        offq = offp + nseg
        vn = e[E_VN + h]
        for j in range(nseg):
            node = j + 1 if h == 0 else j
            q_in = y[offq + node - 1] if node > 0 else 0.0
            q_out = y[offq + node] if node < nseg else 0.0
            vol = vn if 0 < node < nseg else 0.5 * vn
            if h == 0 and node == nseg:
                q_out += q_pa + q_pb
            elif h == 1 and node == 0:
                q_in += q_pa - q_at
            elif h == 2 and node == 0:
                q_in += q_pb - q_bt
            elif h == 3 and node == 0:
                q_in += q_bt + q_at
            dy[offp + j] = node_dp(pn[h, node], q_in - q_out, vol, 0.0, xb, wall, e)
    q_p0 = y[base + nseg]  # first segment flow of hose P
    dy[P.Y_PP] = node_dp(pp, q_geo - q_relief - q_slip - q_p0, 0.5 * e[E_VN], 0.0, xb, wall, e)
    # chambers with the hoses' last half-node (walls of the hose part only: rigid chamber)
    q_int, q_ea, q_eb = P.chamber_leaks(pa, pb, k)
    s_a = spec_volume(pa, xc, be0, k1)
    s_b = spec_volume(pb, xc, be0, k1)
    q_int = P.mass_flow(q_int, s_a, s_b)
    q_ea, q_eb = q_ea / s_a, q_eb / s_b
    vol_a = k[P.K_V0A] + k[P.K_AA] * x
    vol_b = k[P.K_V0B] + k[P.K_AB] * (k[P.K_S] - x)
    qa_in = y[base + 1 * 2 * nseg + nseg + nseg - 1]
    qb_in = y[base + 2 * 2 * nseg + nseg + nseg - 1]
    dy[P.Y_PA] = chamber_dp(pa, qa_in - q_int - q_ea, vol_a, k[P.K_AA] * v, xc,
                            0.5 * e[E_VN + 1], xb, wall, e)
    dy[P.Y_PB] = chamber_dp(pb, qb_in + q_int - q_eb, vol_b, -k[P.K_AB] * v, xc,
                            0.5 * e[E_VN + 2], xb, wall, e)
    dy[P.Y_MPUMP] = q_geo
    dy[P.Y_MRELIEF] = q_relief
    dy[P.Y_MSLIP] = q_slip
    dy[P.Y_MTANK] = y[base + 3 * 2 * nseg + nseg + nseg - 1]
    dy[P.Y_MEXT] = q_ea + q_eb


@njit(cache=True)
def chamber_dp(p, q_net, vol, dvol, x_ch, vhose, x_h, wall, e):
    """dp/dt of a chamber (rigid, air ``x_ch``) joined by half a hose node (``vhose``)."""
    be0, k1 = e[E_BE0], e[E_K1]
    s1 = spec_volume(p, x_ch, be0, k1)
    s2 = spec_volume(p, x_h, be0, k1)
    v2 = vhose * (1.0 + (p - P.P_ATM) / wall)
    cap = vol * spec_compliance(p, x_ch, be0, k1) / (s1 * s1) + \
        v2 * spec_compliance(p, x_h, be0, k1) / (s2 * s2) + vhose / wall / s2
    return (q_net - dvol / s1) / cap


@njit(cache=True)
def _scaled_norm(dx, atol, y):
    m = 0.0
    for i in range(dx.size):
        r = abs(dx[i]) / (atol[i] + 1e-6 * abs(y[i]))
        if r > m:
            m = r
    return m


@njit(cache=True)
def _jacobian(t, y, k, e, ct, cu, f0, atol, jac):
    n = y.size
    yp = y.copy()
    fp = np.empty(n)
    for j in range(n):
        hj = max(1e-7 * abs(y[j]), 1e-3 * atol[j])
        yp[j] = y[j] + hj
        rates(t, yp, k, e, ct, cu, fp)
        for i in range(n):
            jac[i, j] = (fp[i] - f0[i]) / hj
        yp[j] = y[j]


@njit(cache=True)
def _newton(t1, y, rhs_const, gamma, k, e, ct, cu, atol, minv, max_it):
    """Solve ``y = rhs_const + gamma f(t1, y)`` in place from the predictor in ``y``, with
    the iteration matrix inverse ``minv``; True if converged."""
    n = y.size
    f = np.empty(n)
    g = np.empty(n)
    for _ in range(max_it):
        rates(t1, y, k, e, ct, cu, f)
        for i in range(n):
            g[i] = y[i] - rhs_const[i] - gamma * f[i]
        dx = -(minv @ g)
        y += dx
        if _scaled_norm(dx, atol, y) < 1.0:
            return True
    return False


@njit(cache=True)
def _iteration_inverse(t, y, gamma, k, e, ct, cu, atol):
    n = y.size
    f0 = np.empty(n)
    rates(t, y, k, e, ct, cu, f0)
    jac = np.empty((n, n))
    _jacobian(t, y, k, e, ct, cu, f0, atol, jac)
    return np.linalg.inv(np.eye(n) - gamma * jac)


@njit(cache=True)
def _backward_euler_substeps(t, y, h, k, e, ct, cu, atol) -> bool:
    """Backward Euler from t over h in place, halving the substep until Newton (fresh
    Jacobians) converges, down to h / 256; False if it never did."""
    m = 2
    y0 = y.copy()
    while m <= 256:
        hs = h / m
        ok = True
        for j in range(y.size):
            y[j] = y0[j]
        for s in range(m):
            t1 = t + (s + 1) * hs
            minv = _iteration_inverse(t1, y, hs, k, e, ct, cu, atol)
            rhs = y.copy()
            if not _newton(t1, y, rhs, hs, k, e, ct, cu, atol, minv, 10):
                ok = False
                break
            after_step(y, k)
        if ok:
            return True
        m *= 4
    return False


@njit(cache=True)
def after_step(y, k):
    P.after_step(y, k)
    for h in range(4):
        for j in range(N_SEG):
            i = P.N_Y + 1 + h * 2 * N_SEG + j
            if y[i] < k[P.K_PVAP]:
                y[i] = k[P.K_PVAP]


@njit(cache=True)
def integrate(y0, k, e, ct, cu, h, n_steps, atol, out):
    """BDF2 at the fixed step h; ``out[i]`` = parts' states after step i. Returns
    (Jacobian refreshes, fallbacks to substeps, steps whose substeps did not converge
    either)."""
    n = y0.size
    y = y0.copy()
    y_old = y0.copy()
    out[0, :] = y[: out.shape[1]]
    gamma_be, gamma_bdf = h, 2.0 * h / 3.0
    minv = _iteration_inverse(0.0, y, gamma_be, k, e, ct, cu, atol)
    refresh = 1
    fallback = 0
    failed = 0
    rhs = np.empty(n)
    y_new = np.empty(n)
    since = 0
    for i in range(n_steps):
        t1 = (i + 1) * h
        first = i == 0
        gamma = gamma_be if first else gamma_bdf
        if i == 1:
            minv = _iteration_inverse(t1, y, gamma, k, e, ct, cu, atol)
            refresh += 1
        for j in range(n):
            if first:
                rhs[j] = y[j]
                y_new[j] = y[j]
            else:
                rhs[j] = (4.0 * y[j] - y_old[j]) / 3.0
                y_new[j] = 2.0 * y[j] - y_old[j]  # linear predictor
        ok = _newton(t1, y_new, rhs, gamma, k, e, ct, cu, atol, minv, 6)
        since += 1
        if not ok or since > 200:
            minv = _iteration_inverse(t1, y, gamma, k, e, ct, cu, atol)
            refresh += 1
            since = 0
            if not ok:
                for j in range(n):
                    y_new[j] = y[j]
                ok = _newton(t1, y_new, rhs, gamma, k, e, ct, cu, atol, minv, 8)
        if not ok:
            fallback += 1
            for j in range(n):
                y_new[j] = y[j]
            if not _backward_euler_substeps(i * h, y_new, h, k, e, ct, cu, atol):
                failed += 1
        after_step(y_new, k)
        for j in range(n):
            y_old[j] = y[j]
            y[j] = y_new[j]
        out[i + 1, :] = y[: out.shape[1]]
    return refresh, fallback, failed


def content(y: np.ndarray, k: np.ndarray, e: np.ndarray) -> float:
    """Reference volume of oil held in the hose nodes and the chambers (a full state)."""
    be0, k1, wall = e[E_BE0], e[E_K1], e[E_BEW]
    xb, xc = k[P.K_XAIR_BASE], k[P.K_XAIR_CH]

    def held(p: float, vol: float, x0: float, w: float) -> float:
        grown = vol * (1.0 + (p - P.P_ATM) / w) if w > 0.0 else vol
        return grown / spec_volume(p, x0, be0, k1)

    total = held(y[P.Y_PP], 0.5 * e[E_VN], xb, wall)
    for h in range(4):
        for j in range(N_SEG):
            node = j + 1 if h == 0 else j
            vol = e[E_VN + h] * (1.0 if 0 < node < N_SEG else 0.5)
            total += held(y[p_slot(h, j)], vol, xb, wall)
    total += held(y[P.Y_PA], 0.5 * e[E_VN + 1], xb, wall)
    total += held(y[P.Y_PB], 0.5 * e[E_VN + 2], xb, wall)
    total += held(y[P.Y_PA], k[P.K_V0A] + k[P.K_AA] * y[P.Y_X], xc, 0.0)
    total += held(y[P.Y_PB], k[P.K_V0B] + k[P.K_AB] * (k[P.K_S] - y[P.Y_X]), xc, 0.0)
    return total


def extra_coefficients(spec: RigSpec, k: np.ndarray) -> np.ndarray:
    """The pi form's own coefficients (hoses, oil law, relief, pump speed, spool damping)."""
    e = np.zeros(N_E)
    e[E_K1] = K1_OIL
    e[E_BE0] = spec.bulk_modulus - K1_OIL * P_BE_REF
    e[E_BEW] = WALL_MODULUS
    # poppet relief: the pump's full flow at the YAML's override p_crack + Q / G
    dp_full = k[P.K_PRELIEF] + spec.pump_flow / k[P.K_GRELIEF] - k[P.K_PTANK]
    e[E_KR] = k[P.K_GRELIEF] / math.sqrt(dp_full)
    e[E_OMEGA_PUMP] = spec.pump_speed
    e[E_ZETA] = SPOOL_ZETA
    mu = spec.dynamic_viscosity
    for h, hose in enumerate((spec.hose_p, spec.hose_a, spec.hose_b, spec.hose_t)):
        seg = hose.length / N_SEG
        e[E_R + h] = 128.0 * mu * seg / (math.pi * hose.bore**4)
        e[E_L + h] = spec.density * seg / hose.area
        e[E_VN + h] = hose.area * seg
    return e


def tolerances(k: np.ndarray) -> np.ndarray:
    """Newton's absolute tolerances per state."""
    atol = np.full(N_STATE, 10.0)  # pressures [Pa], sensors
    atol[P.Y_X] = atol[P.Y_XT] = 1e-8
    atol[P.Y_V] = 1e-6
    atol[P.Y_SPOOL] = 1e-5
    atol[Y_SV] = 1e-2
    atol[P.Y_Z] = 1e-10
    for i in (P.Y_MPUMP, P.Y_MRELIEF, P.Y_MSLIP, P.Y_MTANK, P.Y_MEXT):
        atol[i] = 1e-9
    for h in range(4):
        for j in range(N_SEG):
            atol[q_slot(h, j)] = 1e-9
    return atol


def run_pi(spec: RigSpec, y0: np.ndarray, k: np.ndarray, ct: np.ndarray, cu: np.ndarray,
           dt: float, n_steps: int, full: bool = False) -> tuple[np.ndarray, dict]:
    """The rig in the pi form from the parts' initial state ``y0``; hose nodes start at the
    initial pressure, at rest. ``full``: every state (the hose nodes too), not only the
    parts' ``N_Y``."""
    e = extra_coefficients(spec, k)
    y = np.zeros(N_STATE)
    y[: P.N_Y] = y0
    for h in range(4):
        for j in range(N_SEG):
            y[p_slot(h, j)] = spec.initial_pressure if h < 3 else k[P.K_PTANK]
    out = np.empty((n_steps + 1, N_STATE if full else P.N_Y))
    refresh, fallback, failed = integrate(y, k, e, ct, cu, dt, n_steps, tolerances(k), out)
    return out, {"segments": N_SEG, "jacobians": int(refresh), "substep_fallbacks":
                 int(fallback), "unconverged_steps": int(failed), "relief_kr": float(e[E_KR]),
                 "coefficients": e}
