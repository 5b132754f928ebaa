"""Compiled inner loops: the cylinder's sub-steps and the built-in cylinder effects' terms.

The built-in cylinder effects (friction laws, leakage, entrained air, end cushions, the
telescopic coupling) each add their coefficients to one *terms* vector (``T_*`` indices); the
functions below evaluate the sum of all of them. Their equations are stated in each effect's
module; this file is the one implementation of them, used by :class:`Cylinder` (inside
:func:`cylinder_substeps`) and by :class:`TelescopicCylinder` (called from Python).

With numba installed they are compiled (``physics.jit.kernel``: ``njit``, cached on disk
under a stamp of every kernel module's source); ``HYDRIG_JIT=0`` runs the
same functions as plain Python (same numbers to round-off; about 50x slower).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import JIT
from .jit import kernel as jit  # the other physics modules' compiled functions use it too
from .orifice import orifice_flow

# -- terms vector -------------------------------------------------------------------------
T_FC = 0  # Coulomb sliding force [N] (sum)
T_FS = 1  # static (breakaway) limit [N] (sum)
T_STR_DF = 2  # Stribeck excess F_s - F_c [N]
T_STR_VS = 3  # Stribeck velocity [m/s] (0: none)
T_B = 4  # viscous coefficient [N s/m] (sum)
T_SEAL_F0 = 5  # seal friction at zero pressure [N]
T_SEAL_KP = 6  # seal friction per Pa [N/Pa]
T_LEAK_I = 7  # internal leakage conductance A->B [m^3/(s Pa)]
T_LEAK_A = 8  # external leakage conductance from A [m^3/(s Pa)]
T_LEAK_B = 9  # external leakage conductance from B [m^3/(s Pa)]
T_AIR_X0 = 10  # entrained air fraction at p0
T_AIR_P0 = 11  # p0 [Pa]
T_CUSH_L = 12  # cushion length [m]
T_CUSH_B = 13  # cushion damping [N s/m]
T_LG_ON = 14  # LuGre on (1.0)
T_LG_FC = 15
T_LG_FS = 16
T_LG_VS = 17
T_LG_S0 = 18
T_LG_S1 = 19
T_LG_S2 = 20
T_TC_ON = 21  # telescopic coupling on (1.0)
T_TC_X0 = 22  # contact position [m]
T_TC_KR = 23  # return restriction conductance [m^3/(s Pa^0.5)]
T_TC_PB = 24  # back pressure (gauge) [Pa]
T_TC_SEAL = 25  # seal force of the largest stage [N]
T_TC_VR = 26  # tanh regularisation velocity [m/s]
T_TC_AMAX = 27  # largest stage area [m^2]
T_P_AMB = 28  # ambient pressure [Pa]
T_STROKE = 29  # stroke [m]
T_AIR_VHA = 30  # oil volume of the hose(s) at port A whose air is lumped into chamber A [m^3]
T_AIR_VHB = 31  # the same at port B [m^3]
T_TC_V0 = 32  # telescopic chamber's dead volume (all stages in) [m^3]
T_TC_COMP = 33  # telescopic chamber compressible (1.0): its pressure is a state (S_PT)
T_TC_DPT = 34  # laminar/turbulent transition of its return restriction [Pa]
T_CAIR_X0 = 35  # air trapped in the chambers (chamber_air): fraction at its p0
T_CAIR_P0 = 36  # its p0 [Pa]
N_TERMS = 37

# -- cylinder state vector ----------------------------------------------------------------
(S_X, S_V, S_PA, S_PB, S_Z, S_DZ, S_PUSHED, S_VOIDA, S_VINA, S_VINB, S_EHYD, S_EFRIC,
 S_VOIDB, S_PT) = range(14)  # S_PT: telescopic chamber pressure (gauge) [Pa]
N_STATE = 14

# -- geometry vector ----------------------------------------------------------------------
G_AA, G_AB, G_S, G_V0A, G_V0B, G_M, G_FCONST, G_VSTICK, G_PVAP, G_BE = range(10)
N_GEOM = 10

# -- boundary vector (per exchange step) ---------------------------------------------------
(B_CA, B_ZA, B_CB, B_ZB, B_AOPEN, B_BOPEN, B_RODC, B_RODZ, B_XF, B_XLA, B_XLB,
 B_XSTATIC) = range(12)
N_BOUND = 12


def new_terms(ambient_pressure: float, stroke: float) -> np.ndarray:
    t = np.zeros(N_TERMS)
    t[T_P_AMB] = ambient_pressure
    t[T_STROKE] = stroke
    return t


def coupling_area(tc_area: np.ndarray, tc_end: np.ndarray, pushed: float) -> float:
    """Area of the telescopic stage being pushed in after ``pushed`` m (0: all in)."""
    for i in range(tc_area.size):
        if pushed < tc_end[i] - 1e-12:
            return tc_area[i]
    return 0.0


def effect_force(tm: np.ndarray, tc_area: np.ndarray, tc_end: np.ndarray, x: float, v: float,
                 pa: float, pb: float, pushed: float) -> float:
    """Sum of the built-in effects' forces on the piston [N], +x = extending; LuGre's, which
    depends on the step's bristle state, is :func:`lugre_force`."""
    f = 0.0
    p_amb = tm[T_P_AMB]
    if v != 0.0:
        sgn = 1.0 if v > 0.0 else -1.0
        mag = tm[T_FC] + tm[T_SEAL_F0] + tm[T_SEAL_KP] * (max(pa - p_amb, 0.0)
                                                          + max(pb - p_amb, 0.0))
        if tm[T_STR_VS] > 0.0:
            r = v / tm[T_STR_VS]
            mag += tm[T_STR_DF] * math.exp(-r * r)
        f -= sgn * mag
        if tm[T_CUSH_B] > 0.0:
            length = tm[T_CUSH_L]
            depth = x - (tm[T_STROKE] - length) if v > 0.0 else length - x
            if depth > 0.0:
                f -= tm[T_CUSH_B] * min(depth / length, 1.0) * v
    f -= tm[T_B] * v
    if tm[T_TC_ON] > 0.0 and v > 0.0:
        travel = x - tm[T_TC_X0]
        if travel >= pushed - 1e-9:
            area = coupling_area(tc_area, tc_end, pushed)
            if area > 0.0:
                f_seal = tm[T_TC_SEAL] * area / tm[T_TC_AMAX]
                if tm[T_TC_COMP] > 0.0:  # the chamber's pressure force: cylinder_substeps
                    f -= f_seal * math.tanh(v / tm[T_TC_VR])
                else:
                    q = area * v / tm[T_TC_KR]
                    p_t = tm[T_TC_PB] + q * q
                    f -= (area * p_t + f_seal) * math.tanh(v / tm[T_TC_VR])
    return f


def coupling_volume(tm: np.ndarray, tc_area: np.ndarray, tc_end: np.ndarray,
                    pushed: float) -> float:
    """Oil in the telescopic chamber after ``pushed`` m [m^3]: its dead volume and the
    stages not yet pushed in (``tc_area`` ascending, ``tc_end`` the travel at each end)."""
    vol = tm[T_TC_V0]
    start = 0.0
    for i in range(tc_area.size):
        if tc_area[i] > 0.0 and tc_end[i] > pushed:
            vol += tc_area[i] * (tc_end[i] - max(pushed, start))
        start = tc_end[i]
    return vol


def coupling_pressure(tm: np.ndarray, p_t: float, q_in: float, c_t: float,
                      dt: float) -> float:
    """The telescopic chamber's pressure (gauge) after ``dt``: backward Euler of
    ``C_t dp_t/dt = q_in - Q_r(p_t - p_back)`` (``effects.telescopic_coupling``).

    With ``Z = dt / C_t`` the implicit step is ``p' = c1 - Z Q_r``, ``c1 = p_t + Z q_in``: a
    pressure behind an impedance, so the orifice law's closed form between line ends
    (``orifice.orifice_flow``) solves it exactly, stable for any ``C_t`` (``C_t -> 0``: the
    algebraic ``Q_r = q_in``).
    """
    z = dt / c_t
    c1 = p_t + z * q_in
    q = orifice_flow(tm[T_TC_KR], c1 - tm[T_TC_PB], z, tm[T_TC_DPT])
    return c1 - z * q


def static_limit(tm: np.ndarray, pa: float, pb: float) -> float:
    """Breakaway force of the built-in effects at rest [N]."""
    p_amb = tm[T_P_AMB]
    return tm[T_FS] + tm[T_SEAL_F0] + tm[T_SEAL_KP] * (max(pa - p_amb, 0.0)
                                                       + max(pb - p_amb, 0.0))


def free_air_volume(x0: float, p0: float, p: float) -> float:
    """``s(p) = 1 - x0 + x0 p0/p``: the volume at ``p`` of what is a unit volume at ``p0``
    with a fraction ``x0`` of free air (isothermal air; the oil's own compression is left
    to its bulk modulus)."""
    return 1.0 - x0 + x0 * p0 / p


def air_compressibility(tm: np.ndarray, p: float) -> float:
    """The free air's share ``x(p)/p`` of ``1/Be_eff`` [1/Pa] (Merritt eq. 2-27, isothermal
    air): ``x(p) = (x0 p0/p) / s(p)``, the air's volume fraction at ``p``."""
    x0 = tm[T_AIR_X0]
    if x0 <= 0.0:
        return 0.0
    p = max(p, 1.0e3)
    return x0 * tm[T_AIR_P0] / p / free_air_volume(x0, tm[T_AIR_P0], p) / p


def trapped_air_compressibility(tm: np.ndarray, p: float) -> float:
    """The share ``x_c(p)/p`` of ``1/Be_eff`` [1/Pa] of the air trapped in a chamber
    (``chamber_air``: a fraction ``x_c0`` of the chamber's volume at ``p_c0``; the same
    isothermal law as :func:`air_compressibility`, Merritt eq. 2-27)."""
    x0 = tm[T_CAIR_X0]
    if x0 <= 0.0:
        return 0.0
    p = max(p, 1.0e3)
    return x0 * tm[T_CAIR_P0] / p / free_air_volume(x0, tm[T_CAIR_P0], p) / p


def bulk_modulus(tm: np.ndarray, p: float, be: float) -> float:
    """Effective bulk modulus with entrained air (Merritt eq. 2-27, isothermal air)."""
    if tm[T_AIR_X0] <= 0.0:
        return be
    return 1.0 / (1.0 / be + air_compressibility(tm, p))


def chamber_modulus(tm: np.ndarray, p: float, be: float, vol: float, hose_vol: float) -> float:
    """Bulk modulus of a chamber of volume ``vol`` whose capacitance also takes the free air
    of ``hose_vol`` of oil in the hoses at its port (``entrained_air``).

    The capacitance of oil with air, ``C = V / Be_eff`` with ``1/Be_eff = 1/Be + x(p)/p``
    (Merritt eq. 2-27), summed over the chamber and its hose; the hose's oil part
    ``V_h / Be`` stays in the TLM line (its wave speed), its air part ``V_h x(p)/p`` is
    lumped here, at the hose's cylinder end::

        C = V / Be + (V + V_h) x(p)/p,    Be_chamber = V / C

    Lumping is good while the hose's pressure follows the chamber's (the valve's
    restriction at the hose's far end, the line's transit time short beside the
    pressure build-up), and air compliance, where it matters (low pressure), dominates the
    oil's by orders of magnitude. ``hose_vol = 0``: :func:`bulk_modulus`.

    Air trapped in the chamber itself (``chamber_air``, :func:`trapped_air_compressibility`)
    adds its own ``V x_c(p)/p``; it is not carried by the flow, so it makes the chamber
    compliant without changing the volume the oil flowing in occupies::

        C = V / Be + (V + V_h) x(p)/p + V x_c(p)/p
    """
    c_trap = trapped_air_compressibility(tm, p)
    if hose_vol <= 0.0 and c_trap <= 0.0:
        return bulk_modulus(tm, p, be)
    return 1.0 / (1.0 / be + air_compressibility(tm, p) * (1.0 + hose_vol / vol) + c_trap)


def lugre_g(tm: np.ndarray, v: float) -> float:
    """The LuGre Stribeck curve ``g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2)`` [N]."""
    r = v / tm[T_LG_VS]
    return max(tm[T_LG_FC] + (tm[T_LG_FS] - tm[T_LG_FC]) * math.exp(-r * r), 1e-9)


def lugre_z(tm: np.ndarray, z: float, v: float, dt: float) -> float:
    """The LuGre bristle deflection after ``dt`` at a velocity ``v`` held over the step: the
    exact solution of the linear ``dz/dt = v - a z``, ``a = sigma0 |v| / g(v)``,

        z' = z exp(-a dt) + v dt phi(a dt),     phi(u) = (1 - exp(-u)) / u

    (``u -> 0``: ``z + v dt``, the presliding spring; ``u >> 1``: ``z -> g(v) sign(v)/sigma0``,
    steady sliding); stable and exact in z for any step (:func:`lugre_force`)."""
    u = dt * tm[T_LG_S0] * abs(v) / lugre_g(tm, v)
    if u < 1e-4:
        return z * (1.0 - u + 0.5 * u * u) + v * dt * (1.0 - 0.5 * u + u * u / 6.0)
    return z * math.exp(-u) - v * dt * math.expm1(-u) / u


def lugre_force(tm: np.ndarray, z: float, v: float, dt: float) -> tuple[float, float]:
    """The LuGre friction force on a rod moving at ``v`` over a step ``dt`` from the bristle
    deflection ``z``, and its slope ``dF/dv`` [N, N s/m] (Canudas de Wit, Olsson, Astrom and
    Lischinsky, "A new model for control of systems with friction", IEEE TAC 40(3), 1995,
    eq. 2-6), +x = extending:

        g(v)  = F_c + (F_s - F_c) exp(-(v/v_s)^2)
        dz/dt = v - sigma0 |v| z / g(v)
        F     = -(sigma0 z' + sigma1 (z' - z)/dt + sigma2 v)

    with ``z'`` the bristles at the step's end (:func:`lugre_z`, exact for ``v`` held over the
    step) and ``(z' - z)/dt`` their mean rate. At rest the bristles are a spring (presliding
    displacement ``F/sigma0``, damped by sigma1); they carry up to ``g(0) = F_s`` before the
    rod breaks away, and in steady sliding ``F = -(g(v) sign(v) + sigma2 v)``. The slope makes
    the rod's velocity step implicit in the whole law (:func:`lugre_velocity`): the stuck rod
    on its bristle spring is a stiff spring-mass mode (``sigma0 / m``) that an explicit
    bristle force would integrate unstably at ``dt > 2 sqrt(m / sigma0)``.
    """
    s0, s1 = tm[T_LG_S0], tm[T_LG_S1]
    vs, dfs = tm[T_LG_VS], tm[T_LG_FS] - tm[T_LG_FC]
    r = v / vs
    ex = math.exp(-r * r)
    g = tm[T_LG_FC] + dfs * ex
    if g < 1e-9:
        g = 1e-9
    av = abs(v)
    sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    u = dt * s0 * av / g
    # du/dv, with dg/dv = -2 (F_s - F_c) v / v_s^2 exp(-(v/v_s)^2)
    du = dt * s0 * (sgn / g + av * 2.0 * dfs * r / vs * ex / (g * g))
    if u < 1e-4:
        e, de = 1.0 - u + 0.5 * u * u, -1.0 + u
        phi, dphi = 1.0 - 0.5 * u + u * u / 6.0, -0.5 + u / 3.0
    else:
        e = math.exp(-u)
        de = -e
        phi = -math.expm1(-u) / u
        dphi = (e - phi) / u
    z1 = z * e + v * dt * phi
    dz1 = (z * de + v * dt * dphi) * du + dt * phi  # dz'/dv
    k = s0 + s1 / dt
    f = -(k * z1 - s1 / dt * z + tm[T_LG_S2] * v)
    return f, -(k * dz1 + tm[T_LG_S2])


def lugre_velocity(tm: np.ndarray, z: float, c0: float, c1: float, v: float,
                   dt: float) -> float:
    """The rod's velocity ``w`` after a step with the LuGre force implicit:
    ``c1 w = c0 + F(w)`` (:func:`lugre_force`), where ``c1 w = c0`` is the kernel's
    semi-implicit velocity step without it (``c1 = m/dt + ...``, ``c0 = m v/dt + ...``).
    Newton from the velocity ``v`` at the step's start; ``F`` is smooth but at ``w = 0``
    (``|w|``), and ``c1 = m/dt`` dominates its slope at any usable step, so two or three
    iterations reach round-off."""
    w = v
    for _ in range(8):
        f, s = lugre_force(tm, z, w, dt)
        d = c1 - s
        if d < 0.5 * c1:  # a falling Stribeck branch steeper than m/dt: damped iteration
            d = 0.5 * c1
        dw = (c0 + f - c1 * w) / d
        w += dw
        if abs(dw) <= 1e-13 + 1e-10 * abs(w):
            break
    return w


def cavitate(p_new: float, void: float, p_vap: float, compliance: float) -> tuple[float, float]:
    """Vapour cavity in a chamber: (pressure, void volume) after a step.

    ``compliance = V / Be`` [m^3/Pa]. Below ``p_vap`` the chamber holds at ``p_vap`` and the
    missing oil becomes void volume; compression first collapses the void, and the pressure
    rises again only once it is gone. Mass is conserved through the event.
    """
    if p_new < p_vap:
        return p_vap, void + (p_vap - p_new) * compliance
    if void > 0.0:
        excess = (p_new - p_vap) * compliance
        if excess <= void:
            return p_vap, void - excess
        return p_vap + (excess - void) / compliance, 0.0
    return p_new, void


def speed_damping(tm: np.ndarray, tc_area: np.ndarray, tc_end: np.ndarray, x: float,
                  v: float, pa: float, pb: float, pushed: float, f_eff: float) -> float:
    """b = -dF/dv >= 0 of the built-in effects' force ``f_eff`` at ``v != 0``, by a probe at
    ``v (1 + 1e-3)``: the linearisation that makes the velocity step implicit in them."""
    dv = 1e-3 * abs(v) if v > 0.0 else -1e-3 * abs(v)
    f_probe = effect_force(tm, tc_area, tc_end, x, v + dv, pa, pb, pushed)
    b = -(f_probe - f_eff) / dv
    return 0.0 if b < 0.0 else b


def chamber_step(p: float, q_disp: float, leak: float, vol: float, be: float, dt: float,
                 c: float, zc: float, connected: bool, void: float,
                 p_vap: float) -> tuple[float, float, float]:
    """One step of a chamber's pressure (Merritt eq. 2-7): ``(p, q, void)`` after ``dt``.

    ``q_disp``: the piston's displacement flow into the chamber (-A v on the cap side),
    ``leak`` the leakage out of it, ``vol``/``be`` its volume and bulk modulus; a connected
    port's TLM boundary ``q = (c - p) / zc`` is taken implicitly in p (a closed one: q = 0);
    then the vapour cavity (:func:`cavitate`).

    With ``k = dt be / vol`` the connected step is written over ``zc vol + dt be`` (numerator
    and denominator times ``vol``): one division, where ``k`` and ``1 / (zc + k)`` were two
    in a row on the sub-step's critical path (the volume follows the piston).
    """
    if connected:  # p' = (p + k (c/zc + q_disp - leak)) / (1 + k/zc), q = (c - p')/zc
        kv = dt * be
        r = 1.0 / (zc * vol + kv)
        p_new = (p * zc * vol + kv * (c + zc * (q_disp - leak))) * r
        q = ((c - p) * vol - kv * (q_disp - leak)) * r
    else:
        p_new = p + dt * be / vol * (q_disp - leak)
        q = 0.0
    if p_new < p_vap or void > 0.0:  # the cavity (its compliance only where it is needed)
        p_new, void = cavitate(p_new, void, p_vap, vol / be)
    return p_new, q, void


def cylinder_substeps(st: np.ndarray, g: np.ndarray, tm: np.ndarray, tc_area: np.ndarray,
                      tc_end: np.ndarray, bd: np.ndarray, n_samples: int, n_sub: int,
                      dt: float, out_pa: np.ndarray, out_pb: np.ndarray,
                      flows_out: np.ndarray, law_f: tuple, law_s: tuple, law_la: tuple,
                      law_lb: tuple, law_a: tuple, q0: int, nq: int, lp: np.ndarray,
                      ls: np.ndarray) -> None:
    """Advance the double-acting cylinder ``n_samples * n_sub`` steps of ``dt`` (in place).

    Equations: see ``physics.cylinder``. Semi-implicit Euler: velocity (rod impedance and the
    effects' velocity-dependent forces implicit, linearised with ``b = -dF/dv`` from a probe;
    the LuGre force implicit in full, :func:`lugre_velocity`; Karnopp stiction of the other
    laws against the drive and the bristles' spring), position with end stops, the LuGre
    bristles (:func:`lugre_z`), then the chamber pressures with the line
    terms implicit; ``out_pa``/``out_pb`` get the pressures at each sample and
    ``flows_out`` the port flows (into A, into B) of the last sub-step. Plug-in laws
    (``effects.compiled_law``) ``q0 .. q0 + nq - 1`` of ``law_*`` (parameter rows ``lp``,
    state rows ``ls``): their forces, static limits and leaks (flow leaving A, B) before
    each sub-step (in place of ``bd``'s ``B_XF``, ``B_XSTATIC``, ``B_XLA``, ``B_XLB``), their
    state after it.
    """
    x, v, pa, pb = st[S_X], st[S_V], st[S_PA], st[S_PB]
    z, dz, pushed = st[S_Z], st[S_DZ], st[S_PUSHED]
    aa, ab, stroke, m = g[G_AA], g[G_AB], g[G_S], g[G_M]
    fconst, v_stick, p_vap, be0 = g[G_FCONST], g[G_VSTICK], g[G_PVAP], g[G_BE]
    ca, za, cb, zb = bd[B_CA], bd[B_ZA], bd[B_CB], bd[B_ZB]
    a_open, b_open = bd[B_AOPEN] > 0.0, bd[B_BOPEN] > 0.0
    rod_c, rod_z = bd[B_RODC], bd[B_RODZ]
    xf, xla, xlb, xstatic = bd[B_XF], bd[B_XLA], bd[B_XLB], bd[B_XSTATIC]
    has_static = tm[T_FS] > 0.0 or tm[T_SEAL_F0] > 0.0 or tm[T_SEAL_KP] > 0.0 or xstatic > 0.0
    lugre = tm[T_LG_ON] > 0.0
    coupled = tm[T_TC_ON] > 0.0
    # the probe finds b = 0 exactly when no term depends on the speed's magnitude (Coulomb
    # and seal friction depend on its sign only): then it is skipped
    probe = tm[T_B] != 0.0 or tm[T_STR_VS] > 0.0 or tm[T_CUSH_B] > 0.0 or coupled
    k_i, k_a, k_b, p_amb = tm[T_LEAK_I], tm[T_LEAK_A], tm[T_LEAK_B], tm[T_P_AMB]
    air = tm[T_AIR_X0] > 0.0 or tm[T_CAIR_X0] > 0.0
    void_a, void_b = st[S_VOIDA], st[S_VOIDB]
    chamber_t = coupled and tm[T_TC_COMP] > 0.0  # the telescopic chamber's pressure state
    p_t = st[S_PT]
    va_in, vb_in, e_hyd, e_fric = 0.0, 0.0, 0.0, 0.0
    qa = 0.0
    qb = 0.0
    has_static_terms = has_static
    for i in range(n_samples):
        for _ in range(n_sub):
            if nq > 0:  # plug-in laws, at the state before the sub-step
                xf = 0.0
                xstatic = 0.0
                xla = 0.0
                xlb = 0.0
                for q in range(q0, q0 + nq):
                    xf += law_f[q](lp[q], ls[q], x, v, pa, pb)
                    xstatic += law_s[q](lp[q], ls[q], x, v, pa, pb)
                    xla += law_la[q](lp[q], ls[q], x, v, pa, pb)
                    xlb += law_lb[q](lp[q], ls[q], x, v, pa, pb)
                has_static = has_static_terms or xstatic > 0.0
            f_drive = pa * aa - pb * ab + fconst - rod_c + xf
            f_eff = effect_force(tm, tc_area, tc_end, x, v, pa, pb, pushed)
            v_old = v
            # the other laws' stiction holds the rod against the drive and the bristles
            f_hold = f_drive - tm[T_LG_S0] * z if lugre else f_drive
            if has_static and abs(v) < v_stick and \
                    abs(f_hold) <= static_limit(tm, pa, pb) + xstatic:
                v = 0.0
            else:
                # velocity-dependent forces linearised (implicit): b = -dF/dv >= 0
                b_eff = 0.0
                if probe and v != 0.0:
                    b_eff = speed_damping(tm, tc_area, tc_end, x, v, pa, pb, pushed, f_eff)
                if lugre:  # c1 v' = c0 + F_lugre(v')
                    v_free = lugre_velocity(tm, z, m * v / dt + f_drive + f_eff + b_eff * v,
                                            m / dt + rod_z + b_eff, v, dt)
                else:
                    # times the reciprocal: its division does not wait for this sub-step's
                    # forces (a division by the sum would, on the sub-step's critical path)
                    v_free = (v + dt / m * (f_drive + f_eff + b_eff * v)) * \
                        (1.0 / (1.0 + dt * (rod_z + b_eff) / m))
                if chamber_t and v >= 0.0 and x - tm[T_TC_X0] >= pushed - 1e-9:
                    # in contact: the chamber's force -A_k p_t', p_t' implicit (the orifice
                    # linearised, G = dQ_r/dp), so the piston sees the impedance z_t
                    area_t = coupling_area(tc_area, tc_end, pushed)
                    if area_t > 0.0:
                        c_t = coupling_volume(tm, tc_area, tc_end, pushed) / \
                            (bulk_modulus(tm, p_t + p_amb, be0) if air else be0)
                        u = p_t - tm[T_TC_PB]
                        q_r = orifice_flow(tm[T_TC_KR], u, 0.0, tm[T_TC_DPT])
                        gain = tm[T_TC_KR] / (math.sqrt(tm[T_TC_DPT]) if abs(u) < tm[T_TC_DPT]
                                              else 2.0 * math.sqrt(abs(u)))
                        w = dt / (c_t + dt * gain)
                        z_t = area_t * area_t * w
                        f_t0 = -area_t * (p_t - w * q_r)
                        if lugre:
                            v = lugre_velocity(tm, z, m * v / dt + f_drive + f_eff + f_t0
                                               + b_eff * v, m / dt + rod_z + b_eff + z_t, v,
                                               dt)
                        else:
                            v = (v + dt / m * (f_drive + f_eff + f_t0 + b_eff * v)) / \
                                (1.0 + dt * (rod_z + b_eff + z_t) / m)
                        if v < 0.0:  # the rod only pushes: it leaves (v_free < 0) or
                            v = min(v_free, 0.0)  # is held by the chamber this sub-step
                        else:
                            e_fric -= (f_t0 - z_t * v) * v * dt
                    else:
                        v = v_free
                else:
                    v = v_free
                if has_static and v * v_old < 0.0:
                    v = 0.0
            e_fric -= f_eff * v * dt
            x += v * dt
            if x <= 0.0:
                x = 0.0
                if v < 0.0:
                    v = 0.0
            elif x >= stroke:
                x = stroke
                if v > 0.0:
                    v = 0.0
            if lugre:
                z_new = lugre_z(tm, z, v, dt)
                dz = (z_new - z) / dt
                e_fric += (tm[T_LG_S0] * z_new + tm[T_LG_S1] * dz + tm[T_LG_S2] * v) * v * dt
                z = z_new
            if coupled:
                travel = x - tm[T_TC_X0]
                q_t = 0.0
                if chamber_t and travel > pushed:
                    q_t = coupling_area(tc_area, tc_end, pushed) * (travel - pushed) / dt
                if chamber_t:  # the chamber over the step: displaced oil in, orifice out
                    c_t = coupling_volume(tm, tc_area, tc_end, pushed) / \
                        (bulk_modulus(tm, p_t + p_amb, be0) if air else be0)
                    p_t = coupling_pressure(tm, p_t, q_t, c_t, dt)
                if travel > pushed:
                    pushed = travel
            la = k_i * (pa - pb) + k_a * max(pa - p_amb, 0.0) + xla
            lb = -k_i * (pa - pb) + k_b * max(pb - p_amb, 0.0) + xlb
            vol_a = g[G_V0A] + aa * x
            vol_b = g[G_V0B] + ab * (stroke - x)
            be_a = chamber_modulus(tm, pa, be0, vol_a, tm[T_AIR_VHA]) if air else be0
            be_b = chamber_modulus(tm, pb, be0, vol_b, tm[T_AIR_VHB]) if air else be0
            pa, qa, void_a = chamber_step(pa, -aa * v, la, vol_a, be_a, dt, ca, za, a_open,
                                          void_a, p_vap)
            pb, qb, void_b = chamber_step(pb, ab * v, lb, vol_b, be_b, dt, cb, zb, b_open,
                                          void_b, p_vap)
            va_in += qa * dt
            vb_in += qb * dt
            e_hyd += (pa * qa + pb * qb) * dt
            for q in range(q0, q0 + nq):
                law_a[q](lp[q], ls[q], dt, x, v)
        out_pa[i] = pa
        out_pb[i] = pb
    st[S_X], st[S_V], st[S_PA], st[S_PB] = x, v, pa, pb
    st[S_Z], st[S_DZ], st[S_PUSHED] = z, dz, pushed
    st[S_VOIDA] = void_a
    st[S_VOIDB] = void_b
    st[S_PT] = p_t
    st[S_VINA] += va_in
    st[S_VINB] += vb_in
    st[S_EHYD] += e_hyd
    st[S_EFRIC] += e_fric
    flows_out[0] = qa
    flows_out[1] = qb


if JIT:
    coupling_area = jit(coupling_area)
    effect_force = jit(effect_force)
    static_limit = jit(static_limit)
    free_air_volume = jit(free_air_volume)
    air_compressibility = jit(air_compressibility)
    trapped_air_compressibility = jit(trapped_air_compressibility)
    bulk_modulus = jit(bulk_modulus)
    chamber_modulus = jit(chamber_modulus)
    lugre_g = jit(lugre_g)
    lugre_z = jit(lugre_z)
    lugre_force = jit(lugre_force)
    lugre_velocity = jit(lugre_velocity)
    coupling_volume = jit(coupling_volume)
    coupling_pressure = jit(coupling_pressure)
    cavitate = jit(cavitate)
    speed_damping = jit(speed_damping)
    chamber_step = jit(chamber_step)
    cylinder_substeps = jit(cylinder_substeps)
