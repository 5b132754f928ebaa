"""The in-process run of a whole network in one compiled loop (numba), for speed.

The Python components (``physics``) are the model and its reference implementation; the ROS
nodes step them one exchange step at a time. An in-process run of a network built only of
the common components (command, fixed pump with relief, 4/3 valve, tank, cylinder with
built-in effects, transducer) spends most of its time in Python's per-step overhead
(~45 us/step for six components), so this module runs the same lockstep loop
(``sim.runner``: line waves delayed ``n`` exchange steps, scalar signals one step late) with
the pump, valve and tank steps transcribed operation for operation and the cylinder's own
compiled kernel (``physics.kernels.cylinder_substeps``), the orifice law
(``physics.orifice.orifice_flow``) and the motor ramp (``physics.pump._ramp_mean``) called
directly, compiled from the same source the Python components use. A test holds every
signal and every 10 kHz sample against the Python loop (``tests/test_compiled_runner.py``);
any component, effect hook or signal that is not covered here makes :func:`plan` say why,
and the runner falls back to the Python loop.

Transcribed, with their sources: pump (``physics.pump.FixedPump.step``: exact relief solve at
the TLM boundary, seed 000), valve (``physics.valve.DirectionalValve43.step``: first-order
spool, dead time, overlap, closed-form orifices ``physics.orifice``, centre leakage, seed
000 eq. 1-5), tank (``physics.tank.Tank.step``) and the line-end cavity (``Port.floor``).
The command source has no inputs: its outputs are computed by the Python object before the
loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..errors import SimulationError
from ..physics import kernels as K
from ..physics.orifice import orifice_flow
from ..physics.pump import _ramp_mean

# port table columns
P_C, P_ZC, P_E, P_F, P_VOID, P_CONN = range(6)
# pump parameter columns
(U_PORT, U_D, U_SPEED, U_ETA, U_PREL, U_G, U_PTANK, U_START, U_RAMP, U_KLEAK, U_FRAC,
 U_PVAP) = range(12)
# valve parameter columns
(V_P, V_T, V_A, V_B, V_CV, V_TAU, V_MAXC, V_DPT, V_LEAK, V_OVER, V_NDEAD, V_PVAP) = range(12)


def _floor(pt: np.ndarray, i: int, p_min: float, h: float) -> None:
    """``Port.floor`` on row ``i`` of the port table (mass-conserving line-end cavity)."""
    zc = pt[i, P_ZC]
    if zc <= 0.0 or (pt[i, P_E] >= p_min and pt[i, P_VOID] <= 0.0):
        return
    f_line = (pt[i, P_C] - p_min) / zc
    void = pt[i, P_VOID] + (pt[i, P_F] - f_line) * h
    if void <= 0.0:
        pt[i, P_VOID] = 0.0
        return
    pt[i, P_VOID] = void
    pt[i, P_E] = p_min
    pt[i, P_F] = f_line


def _pump(pt, pp, rec, j, t, h):
    """``FixedPump.step`` (fixed displacement) for pump row ``j``; returns energy out [J]."""
    i = int(pp[j, U_PORT])
    ramp = _ramp_mean(t - pp[j, U_START], h, pp[j, U_RAMP])
    q_geo = pp[j, U_D] * pp[j, U_FRAC] * pp[j, U_SPEED] / (2.0 * math.pi) * ramp * pp[j, U_ETA]
    zc, c = pt[i, P_ZC], pt[i, P_C]
    k_leak = pp[j, U_KLEAK]
    p_tank = pp[j, U_PTANK]
    p = (c + zc * (q_geo + k_leak * p_tank)) / (1.0 + zc * k_leak)
    q_relief = 0.0
    if p > pp[j, U_PREL]:
        g = pp[j, U_G]
        p = (c + zc * (q_geo + g * pp[j, U_PREL] + k_leak * p_tank)) / (
            1.0 + zc * (g + k_leak))
        q_relief = g * (p - pp[j, U_PREL])
    q_out = q_geo - q_relief - k_leak * (p - p_tank)
    pt[i, P_E] = p
    pt[i, P_F] = -q_out
    _floor(pt, i, pp[j, U_PVAP], h)
    rec[0], rec[1], rec[2], rec[3] = p, q_out, q_relief, pp[j, U_FRAC]
    return (pt[i, P_E] - p_tank) * q_out * h


def _valve(pt, vp, vs, dead, rec, j, k, u_cmd, h):
    """``DirectionalValve43.step`` for valve row ``j`` at step ``k``; ``vs[j]`` = (spool,
    exp(-h/tau)); ``dead[j]`` the dead-time ring."""
    u = max(-vp[j, V_MAXC], min(vp[j, V_MAXC], u_cmd))
    n_dead = int(vp[j, V_NDEAD])
    if n_dead > 0:
        slot = k % n_dead
        u_old = dead[j, slot]
        dead[j, slot] = u
        u = u_old
    spool = u + (vs[j, 0] - u) * vs[j, 1]
    vs[j, 0] = spool
    u_eff = math.copysign(max(abs(spool) - vp[j, V_OVER], 0.0), spool)
    kk = vp[j, V_CV] * abs(u_eff)
    dp_t = vp[j, V_DPT]
    iP, iT, iA, iB = int(vp[j, V_P]), int(vp[j, V_T]), int(vp[j, V_A]), int(vp[j, V_B])
    q_pa = q_bt = q_pb = q_at = 0.0
    if u_eff > 0.0:
        q_pa = orifice_flow(kk, pt[iP, P_C] - pt[iA, P_C], pt[iP, P_ZC] + pt[iA, P_ZC], dp_t)
        q_bt = orifice_flow(kk, pt[iB, P_C] - pt[iT, P_C], pt[iB, P_ZC] + pt[iT, P_ZC], dp_t)
        pt[iP, P_F], pt[iA, P_F], pt[iB, P_F], pt[iT, P_F] = q_pa, -q_pa, q_bt, -q_bt
    elif u_eff < 0.0:
        q_pb = orifice_flow(kk, pt[iP, P_C] - pt[iB, P_C], pt[iP, P_ZC] + pt[iB, P_ZC], dp_t)
        q_at = orifice_flow(kk, pt[iA, P_C] - pt[iT, P_C], pt[iA, P_ZC] + pt[iT, P_ZC], dp_t)
        pt[iP, P_F], pt[iB, P_F], pt[iA, P_F], pt[iT, P_F] = q_pb, -q_pb, q_at, -q_at
    else:
        pt[iP, P_F] = pt[iA, P_F] = pt[iB, P_F] = pt[iT, P_F] = 0.0
    g = vp[j, V_LEAK]
    if g > 0.0:  # P->A, P->B, A->T, B->T
        for src, dst in ((iP, iA), (iP, iB), (iA, iT), (iB, iT)):
            q = g * (pt[src, P_C] - pt[dst, P_C]) / (1.0 + g * (pt[src, P_ZC] + pt[dst, P_ZC]))
            pt[src, P_F] += q
            pt[dst, P_F] -= q
    for i in (iP, iT, iA, iB):
        pt[i, P_E] = pt[i, P_C] - pt[i, P_ZC] * pt[i, P_F]
        _floor(pt, i, vp[j, V_PVAP], h)
    rec[0], rec[1], rec[2], rec[3], rec[4] = spool, q_pa, q_bt, q_pb, q_at


def _loop(k0, k1, h, pt, conn, ring_a, ring_b, u_in, pp, p_energy, prec, vp, vs, dead, vrec,
          tk, tvol, trec, cports, cst, cgeo, cterms, carea, cend, cbound, cflows, n_samples,
          n_sub, dt, crec, csa, csb, port_rec):
    """Steps ``k0 .. k1-1``. Returns -1, or the index of the cylinder whose state left the
    finite range (``cst[j, 0]`` holds the step)."""
    n_conn = conn.shape[0]
    for k in range(k0, k1):
        t = k * h
        for m in range(n_conn):
            n = conn[m, 2]
            pt[conn[m, 0], P_C] = ring_a[m, k % n]
            pt[conn[m, 1], P_C] = ring_b[m, k % n]
        for j in range(pp.shape[0]):
            p_energy[j] += _pump(pt, pp, prec[j, k + 1], j, t, h)
        for j in range(vp.shape[0]):
            _valve(pt, vp, vs, dead, vrec[j, k + 1], j, k, u_in[j, k], h)
        for j in range(tk.shape[0]):
            i = int(tk[j, 0])
            q = (pt[i, P_C] - tk[j, 1]) / pt[i, P_ZC] if pt[i, P_CONN] > 0.0 else 0.0
            pt[i, P_E] = tk[j, 1]
            pt[i, P_F] = q
            tvol[j] += q * h
            trec[j, k + 1, 0] = q
        for j in range(cports.shape[0]):
            iA, iB, iR = cports[j, 0], cports[j, 1], cports[j, 2]
            bd = cbound[j]
            rod_on = pt[iR, P_CONN] > 0.0
            bd[0], bd[1], bd[2], bd[3] = pt[iA, P_C], pt[iA, P_ZC], pt[iB, P_C], pt[iB, P_ZC]
            bd[4], bd[5] = pt[iA, P_CONN], pt[iB, P_CONN]
            bd[6] = pt[iR, P_C] if rod_on else 0.0
            bd[7] = pt[iR, P_ZC] if rod_on else 0.0
            sa = csa[j, k * n_samples[j]:(k + 1) * n_samples[j]]
            sb = csb[j, k * n_samples[j]:(k + 1) * n_samples[j]]
            st = cst[j]
            K.cylinder_substeps(st, cgeo[j], cterms[j], carea[j], cend[j], bd, n_samples[j],
                                n_sub[j], dt[j], sa, sb, cflows[j])
            v, pa, pb = st[K.S_V], st[K.S_PA], st[K.S_PB]
            if not (math.isfinite(pa) and math.isfinite(pb) and math.isfinite(v)):
                return j * (1 << 40) + k
            pt[iA, P_F], pt[iB, P_F] = cflows[j, 0], cflows[j, 1]
            pt[iA, P_E], pt[iB, P_E] = pa, pb
            pt[iR, P_F] = -v
            pt[iR, P_E] = (pt[iR, P_C] + pt[iR, P_ZC] * v) if rod_on else 0.0
            r = crec[j, k + 1]
            r[0], r[1], r[2], r[3] = st[K.S_X], v, pa, pb
            r[4], r[5], r[6], r[7] = cflows[j, 0], cflows[j, 1], st[K.S_VINA], st[K.S_VINB]
        for m in range(n_conn):
            n = conn[m, 2]
            ia, ib = conn[m, 0], conn[m, 1]
            ring_a[m, k % n] = pt[ib, P_E] - pt[ib, P_ZC] * pt[ib, P_F]
            ring_b[m, k % n] = pt[ia, P_E] - pt[ia, P_ZC] * pt[ia, P_F]
        for m in range(port_rec.shape[1] // 2):
            i = conn[m // 2, m % 2]
            port_rec[k + 1, 2 * m] = pt[i, P_E]
            port_rec[k + 1, 2 * m + 1] = pt[i, P_F]
    return -1


if K.JIT:
    _floor = K.jit(_floor)
    _pump = K.jit(_pump)
    _valve = K.jit(_valve)
    _loop = K.jit(_loop)


# -- planning and running -------------------------------------------------------------------
CYLINDER_OUTPUTS = ("x", "v", "p_a", "p_b", "q_a", "q_b", "volume_in_a", "volume_in_b")
PUMP_OUTPUTS = ("p", "q", "q_relief", "fraction")
VALVE_OUTPUTS = ("spool", "q_pa", "q_bt", "q_pb", "q_at")


def plan(rig, comps: list, deferred: list) -> str | None:
    """None when the compiled loop covers this rig, else the reason it does not."""
    if not K.JIT:
        return "numba is off (HYDRIG_JIT=0)"
    for c in comps:
        if c.kind not in ("command", "pump", "valve", "tank", "cylinder"):
            return f"{c.name} is a {c.kind} component, which the compiled loop does not cover"
        if c.kind == "pump" and c.p.variable_displacement:
            return f"{c.name} has variable displacement"
        if c.kind == "cylinder" and c._plugins:
            return f"{c.name} has plug-in effects"
        if c.kind == "command" and c.inputs:
            return f"{c.name} has inputs"
    for s in rig.signals:
        src, dst = rig.components[s.src[0]], rig.components[s.dst[0]]
        if s.samples:
            if dst not in deferred:
                return f"samples to {dst.name}, which is stepped in the loop"
        elif not (src.kind == "command" and dst.kind == "valve" and s.dst[1] == "command"):
            return f"scalar signal {s.src[0]}.{s.src[1]} -> {s.dst[0]}.{s.dst[1]}"
    valves_fed = [s.dst[0] for s in rig.signals if not s.samples]
    if len(set(valves_fed)) != len(valves_fed):
        return "a valve with two command signals"
    return None


def run_compiled(rig, comps: list, n_steps: int, h: float,
                 progress: Callable[[float, float], None] | None, duration: float):
    """Run ``comps`` (all covered by :func:`plan`) for ``n_steps``; returns (signals at the
    exchange rate with the initial row, samples {key: array}, wall seconds). Leaves every
    component and port in the state the Python loop would have left it in."""
    ports = [p for c in comps for p in c.ports.values()]
    index = {id(p): i for i, p in enumerate(ports)}
    pt = np.array([[p.c, p.zc, p.e, p.f, p.void, 1.0 if p.connected else 0.0]
                   for p in ports], dtype=float).reshape(len(ports), 6)
    conn = np.array([[index[id(rig.port(c.a))], index[id(rig.port(c.b))], c.line.delay_steps]
                     for c in rig.connections], dtype=np.int64).reshape(-1, 3)
    n_max = max([c.line.delay_steps for c in rig.connections], default=1)
    ring_a = np.empty((len(rig.connections), n_max))
    ring_b = np.empty((len(rig.connections), n_max))
    for m, c in enumerate(rig.connections):  # quiescent: the far end's initial wave
        pa, pb = rig.port(c.a), rig.port(c.b)
        ring_a[m, :] = pb.wave_out()
        ring_b[m, :] = pa.wave_out()
    by = {kind: [c for c in comps if c.kind == kind] for kind in
          ("command", "pump", "valve", "tank", "cylinder")}

    # command: no inputs, so its outputs for every step come first, from the Python object
    cmd_out: dict[str, np.ndarray] = {}
    for c in by["command"]:
        rows = np.empty((n_steps + 1, 1))
        rows[0, 0] = c.outputs["u"]
        rows[1:, 0] = c.steps(n_steps, h)
        cmd_out[c.name] = rows
    valves = by["valve"]
    u_in = np.zeros((len(valves), n_steps))
    for s in rig.signals:
        if not s.samples:
            j = valves.index(rig.components[s.dst[0]])
            src = rig.components[s.src[0]]
            col = list(src.outputs).index(s.src[1])
            u_in[j] = cmd_out[src.name][:n_steps, col]  # one exchange step late
    for j, v in enumerate(valves):
        if not any(s.dst[0] == v.name and not s.samples for s in rig.signals):
            u_in[j] = v.inputs["command"]

    pp = np.array([[index[id(p.port)], p.p.displacement, p.p.speed, p.p.volumetric_efficiency,
                    p.p.relief_pressure, p.p.relief_gradient, p.p.tank_pressure,
                    p.p.start_time, p.p.ramp_time, p.leak_conductance, p.fraction,
                    p.vapour_pressure] for p in by["pump"]], dtype=float).reshape(-1, 12)
    p_energy = np.array([p.energy_out for p in by["pump"]], dtype=float)
    prec = np.zeros((len(by["pump"]), n_steps + 1, 4))
    for j, p in enumerate(by["pump"]):
        prec[j, 0] = [p.outputs[k] for k in PUMP_OUTPUTS]
    vp = np.array([[index[id(v.P)], index[id(v.T)], index[id(v.A)], index[id(v.B)],
                    v.p.flow_coefficient, v.tau, v.p.max_command, v.p.transition_pressure,
                    v.p.leakage_conductance, v.overlap,
                    round(v.dead_time / h) if v.dead_time > 0.0 else 0, v.vapour_pressure]
                   for v in valves], dtype=float).reshape(-1, 12)
    vs = np.array([[v.spool, math.exp(-h / v.tau)] for v in valves], dtype=float).reshape(-1, 2)
    dead = np.zeros((len(valves), max([int(r[V_NDEAD]) for r in vp], default=0) + 1))
    vrec = np.zeros((len(valves), n_steps + 1, 5))
    for j, v in enumerate(valves):
        vrec[j, 0] = [v.outputs[k] for k in VALVE_OUTPUTS]
        if v.dead_time > 0.0 and v._queue:
            raise SimulationError(f"{v.name}: the compiled loop starts with an empty dead-time "
                                  "queue")
    tk = np.array([[index[id(t.port)], t.p.pressure] for t in by["tank"]],
                  dtype=float).reshape(-1, 2)
    tvol = np.array([t.volume_in for t in by["tank"]], dtype=float)
    trec = np.zeros((len(by["tank"]), n_steps + 1, 1))
    for j, t in enumerate(by["tank"]):
        trec[j, 0, 0] = t.outputs["q"]

    cyls = by["cylinder"]
    nc = len(cyls)
    cports = np.array([[index[id(c.A)], index[id(c.B)], index[id(c.rod)]] for c in cyls],
                      dtype=np.int64).reshape(-1, 3)
    cst = np.array([c._state for c in cyls]).reshape(nc, K.N_STATE)
    cgeo = np.array([c._geom for c in cyls]).reshape(nc, K.N_GEOM)
    cterms = np.array([c.terms for c in cyls]).reshape(nc, K.N_TERMS)
    n_tc = max([c.coupling_area.size for c in cyls], default=0)
    carea = np.zeros((nc, n_tc))
    cend = np.full((nc, n_tc), np.inf)  # unused stages never match (pushed < inf -> area 0)
    for j, c in enumerate(cyls):
        carea[j, :c.coupling_area.size] = c.coupling_area
        cend[j, :c.coupling_end.size] = c.coupling_end
    cbound = np.array([c._bound for c in cyls]).reshape(nc, K.N_BOUND)
    cflows = np.array([c._flows for c in cyls]).reshape(nc, 2)
    n_samples = np.array([max(1, round(h * c.p.sample_rate)) for c in cyls], dtype=np.int64)
    n_sub = np.array([int(c.p.substeps) for c in cyls], dtype=np.int64)
    dt = np.array([h / (n_samples[j] * n_sub[j]) for j in range(nc)], dtype=float)
    crec = np.zeros((nc, n_steps + 1, 8))
    for j, c in enumerate(cyls):
        crec[j, 0] = [c.outputs[k] for k in CYLINDER_OUTPUTS]
    n_smax = int(max(n_samples, default=1))
    csa = np.zeros((nc, n_steps * n_smax))
    csb = np.zeros((nc, n_steps * n_smax))

    end_of = {int(conn[m, side]): (m, side) for m in range(len(rig.connections))
              for side in (0, 1)}
    # the loop records line end (m, side) in columns 2*(2m + side) (e) and +1 (f)
    port_rec = np.zeros((n_steps + 1, 4 * len(rig.connections)))
    for m in range(len(rig.connections)):
        for s in (0, 1):
            i = int(conn[m, s])
            port_rec[0, 2 * (2 * m + s)] = pt[i, P_E]
            port_rec[0, 2 * (2 * m + s) + 1] = pt[i, P_F]

    # zero steps first: loads (or compiles) the loop outside the timing, so ``wall`` is the
    # simulation's own
    _loop(0, 0, h, pt, conn, ring_a, ring_b, u_in, pp, p_energy, prec, vp, vs, dead, vrec, tk,
          tvol, trec, cports, cst, cgeo, cterms, carea, cend, cbound, cflows, n_samples, n_sub,
          dt, crec, csa, csb, port_rec)
    t0 = time.perf_counter()
    chunk = max(1, n_steps // 20) if progress is not None else n_steps
    for k0 in range(0, n_steps, max(chunk, 1)):
        k1 = min(n_steps, k0 + chunk)
        code = _loop(k0, k1, h, pt, conn, ring_a, ring_b, u_in, pp, p_energy, prec, vp, vs,
                     dead, vrec, tk, tvol, trec, cports, cst, cgeo, cterms, carea, cend,
                     cbound, cflows, n_samples, n_sub, dt, crec, csa, csb, port_rec)
        if code >= 0:
            j, k = divmod(int(code), 1 << 40)
            st = cst[j]
            raise SimulationError(
                f"{cyls[j].name}: state left the finite range at t = {k * h:.6g} s "
                f"(p_a={st[K.S_PA]}, p_b={st[K.S_PB]}, v={st[K.S_V]})")
        if progress is not None:
            progress(k1 * h, duration)
    wall = time.perf_counter() - t0

    # write the end state back into the Python objects
    for p, row in zip(ports, pt, strict=True):
        p.c, p.zc, p.e, p.f, p.void = (float(x) for x in row[:5])
    for j, p in enumerate(by["pump"]):
        p.energy_out = float(p_energy[j])
        p.outputs.update(zip(PUMP_OUTPUTS, prec[j, -1].tolist(), strict=True))
    for j, v in enumerate(valves):
        v.spool = float(vs[j, 0])
        v.inputs["command"] = float(u_in[j, -1]) if n_steps else v.inputs["command"]
        v.outputs.update(zip(VALVE_OUTPUTS, vrec[j, -1].tolist(), strict=True))
        n = int(vp[j, V_NDEAD])
        if n:  # the queue as the Python valve would hold it: the last n commands, oldest first
            v._queue.clear()
            v._queue.extend(float(dead[j, (n_steps + i) % n]) for i in range(n))
    for j, t in enumerate(by["tank"]):
        t.volume_in = float(tvol[j])
        t.outputs["q"] = float(trec[j, -1, 0])
    samples: dict[str, np.ndarray] = {}
    for j, c in enumerate(cyls):
        c._state[:] = cst[j]
        c._bound[:] = cbound[j]
        c._flows[:] = cflows[j]
        c.outputs.update(zip(CYLINDER_OUTPUTS, crec[j, -1].tolist(), strict=True))
        n = int(n_samples[j])
        samples[f"{c.name}.p_a"] = csa[j, :n_steps * n].copy()
        samples[f"{c.name}.p_b"] = csb[j, :n_steps * n].copy()
        c.samples["p_a"] = samples[f"{c.name}.p_a"][-n:] if n_steps else np.empty(0)
        c.samples["p_b"] = samples[f"{c.name}.p_b"][-n:] if n_steps else np.empty(0)

    signals: dict[str, np.ndarray] = {}
    for c in by["command"]:
        for col, key in enumerate(c.outputs):
            signals[f"{c.name}.{key}"] = cmd_out[c.name][:, col]
    for group, rec, keys in ((by["pump"], prec, PUMP_OUTPUTS), (valves, vrec, VALVE_OUTPUTS),
                             (by["tank"], trec, ("q",)), (cyls, crec, CYLINDER_OUTPUTS)):
        for j, c in enumerate(group):
            for col, key in enumerate(keys):
                signals[f"{c.name}.{key}"] = rec[j, :, col]
    for c in comps:  # every connected port, as the Python runner records them
        for name, p in c.ports.items():
            if p.connected:
                m, side = end_of[index[id(p)]]
                col = 2 * (2 * m + side)
                signals[f"{c.name}.{name}.e"] = port_rec[:, col]
                signals[f"{c.name}.{name}.f"] = port_rec[:, col + 1]
    return signals, samples, wall
