"""The in-process run of a whole network in one compiled loop (numba), for speed.

The Python components (``physics``) are the model; the ROS nodes step them one exchange
step at a time. An in-process run of a network built only of the common components
(command, fixed pump with relief, 4/3 valve, tank, cylinder with built-in effects,
transducer) would spend most of its time in Python's per-step overhead, so this module runs
the same lockstep loop (``sim.runner``: every line stepped by the kernels of
``physics.line``, ``half_arrive`` and ``half_push``, which the Python loop and the nodes call
too; scalar signals one step late) in one compiled function that calls, for every component,
the compiled kernel its own ``step`` calls: ``physics.pump.pump_step``,
``physics.valve.valve_step``, ``physics.tank.tank_step``, ``physics.cylinder.cylinder_step``,
``physics.ram_cylinder.ram_step``, ``physics.tube.tube_step`` (with
``physics.component.port_floor`` inside them), and for the seed 004 testbed
``physics.variable_pump.variable_pump_step``, ``sampled_sensor_step``,
``pressure_controller_step``, ``flow_controller_step`` and
``emulated_cylinder.emulated_step``. Scalar signals are routed as the Python loop routes
them (one exchange step late, in the rig's order): every component input is a slot of one
input board, and each signal copies its source's recorded output of the step before onto
its slot at the start of a step. No component or line equation is
written here: this module lays the network's ports out in one port table
(``physics.component.PORT``), stacks the components' parameter and state rows
(``param_row``, ``state_row``) and the lines' half-line rows (``Line.state``: ``lst``,
``lpar``, ``lzs``; the telescopic cylinders' rows are ``g*``), and writes the end state back.
A test holds every signal and every 10 kHz sample against the Python loop
(``tests/test_compiled_runner.py``); any component, effect hook or signal that is not
covered here makes :func:`plan` say why, and the runner falls back to the Python loop. The
command source has no inputs: its outputs are computed by the Python object before the loop.
A plug-in cylinder effect with compiled laws (``physics.effects.compiled_law``) is stepped
here too: its laws reach the cylinder kernel as function pointers, so this loop is compiled
and cached once per rig shape whatever the plug-ins. A rig without plug-in laws passes ``laws=None``
instead: numba then compiles a second loop (once, cached) with the null laws as constants
and no law rows, so no law call, loop or test is left in the cylinder's sub-step. The
kernels are inlined into the loop and the loop runs without numba's reference counting
(``physics.jit.kernel(network=True)``). Each kind of component the rig lacks is passed as
None, so the loop numba compiles (once per rig shape, cached) holds only the kernels of the
kinds the rig has: the seed 003 rig's loop (ram cylinders and a tube) compiled in 53 s of
CPU with every kernel inlined, in 8.8 s with its own (load 7-10).
"""


from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .. import buffers
from ..errors import SimulationError
from ..physics import kernels as K
from ..physics import line as L
from ..physics.component import PORT
from ..physics.cylinder import CYLINDER_OUT, CYLINDER_PORT_OUT, cylinder_step
from ..physics.effects.compiled_law import CylinderLaws, no_laws
from ..physics.emulated_cylinder import EMU_OUT, emulated_step
from ..physics.flow_controller import FCTRL_OUT, flow_controller_step
from ..physics.impact import IMPACT_OUT, IMPACT_PORT_OUT, impact_step
from ..physics.pressure_controller import PCTRL_OUT, pressure_controller_step
from ..physics.pump import PUMP_OUT, pump_step
from ..physics.ram_cylinder import N_RGEOM, N_RSTATE, R_P, R_V, RAM_OUT, RAM_PORT_OUT, ram_step
from ..physics.sampled_sensor import SENSOR_OUT, sampled_sensor_step
from ..physics.tank import TANK_OUT, TANK_PORT_OUT, tank_step
from ..physics.telescopic import TELE_OUT, TELE_PORT_OUT, telescopic_step
from ..physics.tube import TUBE_OUT, TUBE_PORT_OUT, tube_step
from ..physics.valve import VALVE_OUT, valve_step
from ..physics.variable_pump import VPUMP_OUT, VPUMP_PORT_OUT, variable_pump_step
from . import kinds as _kinds

# port table columns (the components' layout, ``physics.component.PORT``)
P_C, P_ZC, P_E, P_F, P_VOID, P_CONN = PORT
# a rig without plug-in laws: the null laws as constants and no law rows (``nq = 0``), so
# the law calls are compiled out of the cylinder's sub-step (function-typed arguments are
# opaque indirect calls numba cannot inline). Only the compiler reads them: they are bound
# before ``_loop`` is compiled (``_bind_null_laws``), not when its cache entry loads.
_NO_F = _NO_S = _NO_LA = _NO_LB = _NO_A = None


def _bind_null_laws() -> None:
    """Bind the null laws (compiled or loaded now) to the globals ``_loop`` passes."""
    global _NO_F, _NO_S, _NO_LA, _NO_LB, _NO_A
    _NO_F, _NO_S, _NO_LA, _NO_LB, _NO_A = no_laws()

#: the kinds of component the loop steps, in the order of ``recs`` (their output records),
#: each kind's outputs (the columns of its record) and inputs (slots on the input board)
KINDS, OUTS, INS = _kinds.KINDS, _kinds.OUTS, _kinds.INS


def _loop(k0, k1, h, pt, conn, lst, lpar, lzs, pumps, valves, tanks, cyls, n_cyl, teles,
          gnone, impacts, rams, tubes, rec_ports, port_rec, laws, claw, lp, ls, inp, routes,
          recs, vpumps, sensors, pctrls, fctrls, emus, every, spare):
    """Steps ``k0 .. k1-1``: each component's own kernel on the network's port table.
    Returns -1, or (j << 40) + k for cylinder j (ram cylinder j - ``n_cyl``) whose state left
    the finite range at step k. Column q of ``port_rec`` records ``pt[rec_ports[q, 0],
    rec_ports[q, 1]]`` (no view of ``pt`` among the arguments: the native library's check at
    exit runs on copies, which a view would not follow); ``conn``'s port rows and
    ``rec_ports`` are unsigned, so indexing with them tests for no negative index (numba
    wraps signed ones around). Each kind of component comes as the tuple of its rows,
    or None for a rig with none of that kind: numba then compiles a loop without its kernel
    (a None argument's branch is pruned before the kernels are inlined). A loop that
    inlined every kernel, whichever the rig had, took minutes to compile for the seed 003
    rig (numba's IR passes on the inlined function: the inlining itself, SSA, lowering),
    and the unused kernels, inlined though never called, made the others' loop slower.

    Scalar signals, as the Python loop routes them: every input of a component is a slot of
    the board ``inp``; signal q (row ``routes[q]``: kind, component, output column, slot),
    in the rig's order, writes its source's output of the step before (row ``k`` of the
    kind's record ``recs[kind]``) to its slot at the start of step k.

    Decimated records (``every`` = N > 1): the outputs and ports the step k ends with are
    written to record row (k + 1) / N when N divides k + 1, else to the spare row ``spare``
    (the records' last row), so the signals still read the outputs of the step before: row
    k / N, or the spare row (the command's record, computed before the loop, is whole: row
    k). N = 1 writes row k + 1 and reads row k, as without decimation."""
    n_conn = conn.shape[0]
    for k in range(k0, k1):
        t = k * h
        if every == 1:  # (no integer division per step)
            r, w = k, k + 1
        else:
            r = k // every if k % every == 0 else spare  # the row the step before wrote
            w = (k + 1) // every if (k + 1) % every == 0 else spare  # the row this step writes
        for m in range(n_conn):  # line m: rows 2m (towards end a), 2m + 1 (towards b)
            pt[conn[m, 0], P_C] = L.half_arrive(lst, lpar, 2 * m, k)
            pt[conn[m, 1], P_C] = L.half_arrive(lst, lpar, 2 * m + 1, k)
        for q in range(routes.shape[0]):
            row = k if routes[q, 0] == 0 else r  # the command's record is whole
            inp[routes[q, 3]] = recs[routes[q, 0]][routes[q, 1], row, routes[q, 2]]
        if pumps is not None:
            pports, pp, pst, prec = pumps
            for j in range(pp.shape[0]):
                pump_step(pt, pports[j], pp[j], pst[j], prec[j, w], t, h)
        if valves is not None:
            vports, vp, vst, dead, vrec, vin = valves
            for j in range(vp.shape[0]):
                ip, it, ia, ib = vports[j, 0], vports[j, 1], vports[j, 2], vports[j, 3]
                valve_step(pt, ip, it, ia, ib, vp[j], vst[j], dead[j], vrec[j, w],
                           inp[vin[j]], h)
        if tanks is not None:
            tports, tp, tst, trec = tanks
            for j in range(tp.shape[0]):
                tank_step(pt, tports[j], tp[j], tst[j], trec[j, w], h)
        if cyls is not None:
            (cports, cst, cgeo, cterms, carea, cend, cbound, cflows, n_samples, n_sub, dt,
             crec, csa, csb) = cyls
            for j in range(cports.shape[0]):
                ns = n_samples[j]
                if laws is None:  # no plug-in laws: constants, the law calls compiled out
                    ok = cylinder_step(pt, cports[j, 0], cports[j, 1], cports[j, 2], cst[j],
                                       cgeo[j], cterms[j], carea[j], cend[j], cbound[j], ns,
                                       n_sub[j], dt[j], csa[j, k * ns:(k + 1) * ns],
                                       csb[j, k * ns:(k + 1) * ns], cflows[j], crec[j, w],
                                       _NO_F, _NO_S, _NO_LA, _NO_LB, _NO_A, 0, 0, lp, ls)
                else:
                    law_f, law_s, law_la, law_lb, law_a = laws
                    ok = cylinder_step(pt, cports[j, 0], cports[j, 1], cports[j, 2], cst[j],
                                       cgeo[j], cterms[j], carea[j], cend[j], cbound[j], ns,
                                       n_sub[j], dt[j], csa[j, k * ns:(k + 1) * ns],
                                       csb[j, k * ns:(k + 1) * ns], cflows[j], crec[j, w],
                                       law_f, law_s, law_la, law_lb, law_a, claw[j, 0],
                                       claw[j, 1], lp, ls)
                if not ok:
                    return j * (1 << 40) + k
        if rams is not None:
            rports, rst, rg, rtm, rrec, rnsub, rrel = rams
            for j in range(rst.shape[0]):
                if not ram_step(pt, rports[j], rst[j], rg[j], rtm[j], gnone, rrec[j, w], t,
                                h, rnsub[j], rrel[j]):
                    return (n_cyl + j) * (1 << 40) + k
        if tubes is not None:
            uports, up, ust, urec = tubes
            for j in range(up.shape[0]):
                tube_step(pt, uports[j, 0], uports[j, 1], up[j], ust[j], urec[j, w], h)
        if teles is not None:
            gports, gp, gst, gxs, gareas, gstrokes, gstages, gterms, g_samples, grec, gsa = teles
            for j in range(gp.shape[0]):
                ns, n_st = g_samples[j], gstages[j]
                telescopic_step(pt, gports[j, 0], gports[j, 1], gp[j], gst[j], gxs[j, :n_st],
                                gareas[j, :n_st], gstrokes[j, :n_st], gterms[j], gnone, gnone,
                                ns, gsa[j, k * ns:(k + 1) * ns], grec[j, w], h)
        if impacts is not None:
            xports, xp, xst, xrec = impacts
            for j in range(xp.shape[0]):
                impact_step(pt, xports[j], xp[j], xst[j], xrec[j, w], t, h)
        if vpumps is not None:
            wports, wp, wst, wring, wrec, win = vpumps
            for j in range(wp.shape[0]):
                variable_pump_step(pt, wports[j], wp[j], wst[j], wring[j], wrec[j, w],
                                   inp[win[j]], h)
        if sensors is not None:
            sp, sst, srec, sslot = sensors
            for j in range(sp.shape[0]):
                sampled_sensor_step(sp[j], sst[j], srec[j, w], inp[sslot[j]])
        if pctrls is not None:
            cp, cs, crc, cin = pctrls
            for j in range(cp.shape[0]):
                i = cin[j]
                pressure_controller_step(cp[j], cs[j], crc[j, w], inp[i], inp[i + 1], t, h)
        if fctrls is not None:
            fp, fs, frc, fin = fctrls
            for j in range(fp.shape[0]):
                i = fin[j]
                flow_controller_step(fp[j], fs[j], frc[j, w], inp[i], inp[i + 1],
                                     inp[i + 2], h)
        if emus is not None:
            ep, es, etm, erc, ein = emus
            for j in range(ep.shape[0]):
                i = ein[j]
                emulated_step(ep[j], es[j], etm[j], gnone, erc[j, w], inp[i], inp[i + 1], h)
        for m in range(n_conn):
            ia, ib = conn[m, 0], conn[m, 1]
            L.half_push(lst, lpar, 2 * m, k, pt[ib, P_E] - lzs[m] * pt[ib, P_F])
            L.half_push(lst, lpar, 2 * m + 1, k, pt[ia, P_E] - lzs[m] * pt[ia, P_F])
        for q in range(rec_ports.shape[0]):
            port_rec[w, q] = pt[rec_ports[q, 0], rec_ports[q, 1]]
    return -1


if K.JIT:
    _loop = K.jit(_loop, network=True, before_compile=_bind_null_laws, native=True)


# -- planning and running -------------------------------------------------------------------
CYLINDER_OUTPUTS = CYLINDER_OUT._fields
PUMP_OUTPUTS = PUMP_OUT._fields
VALVE_OUTPUTS = VALVE_OUT._fields


def _rows(rows: list[np.ndarray], n: int) -> np.ndarray:
    """The components' rows of one kind stacked (n x row length; 0 x 0 for none)."""
    return np.array(rows, dtype=float).reshape(n, -1) if n else np.zeros((0, 1))


def _record(group: list, lay, n_rows: int) -> np.ndarray:
    """The outputs (layout ``lay``) of each component of ``group``, ``n_rows`` recorded steps
    and the spare row (``_loop``): zeros, and the initial outputs in row 0. On huge pages and
    faulted in here, before the loop's timing (``buffers.zeros``): a fresh mapping's page
    faults inside the loop were 6.5 ms of the thesis rig's 0.1 ms run, in some processes
    only (glibc reuses heap memory or maps fresh pages by its own history)."""
    rec = buffers.zeros((len(group), n_rows + 1, len(lay)), touch=True)
    for j, c in enumerate(group):
        rec[j, 0] = [c.outputs[k] for k in lay._fields]
    return rec


def _group(group: list, lay, n_rows: int, h: float | None = None):
    """One kind's set-up: ``prepare(h)`` of each component (when ``h`` is given: the kinds
    whose parameter row depends on the exchange step), then their parameter rows, state
    rows (``_rows``) and output record (``_record``)."""
    if h is not None:
        for c in group:
            c.prepare(h)
    return (_rows([c.param_row for c in group], len(group)),
            _rows([c.state_row for c in group], len(group)), _record(group, lay, n_rows))


def plan(rig, comps: list, deferred: list) -> str | None:
    """None when the compiled loop covers this rig, else the reason it does not."""
    if not K.JIT:
        return "numba is off (HYDRIG_JIT=0)"
    for c in comps:
        if c.kind not in KINDS:
            return f"{c.name} is a {c.kind} component, which the compiled loop does not cover"
        if c.kind == "pump" and c.p.variable_displacement:
            return f"{c.name} has variable displacement"
        if c.kind == "cylinder" and c._plugins:
            names = ", ".join(e.name for e in c._plugins)
            return (f"{c.name} has plug-in effects with Python hooks only ({names}); give them "
                    "compiled laws (force_law, static_law, leak_a_law, leak_b_law, "
                    "advance_law: physics/effects/compiled_law.py) to run compiled")
        if c.kind == "command" and c.inputs:
            return f"{c.name} has inputs"
        if list(c.outputs) != list(OUTS[c.kind]) or list(c.inputs) != list(INS.get(c.kind, ())):
            return f"{c.name}'s outputs or inputs are not its kernel's"
    for s in rig.signals:
        src, dst = rig.components[s.src[0]], rig.components[s.dst[0]]
        if s.samples:
            if dst not in deferred:
                return f"samples to {dst.name}, which is stepped in the loop"
        elif src not in comps or dst not in comps or s.dst[1] not in INS.get(dst.kind, ()):
            return f"scalar signal {s.src[0]}.{s.src[1]} -> {s.dst[0]}.{s.dst[1]}"
    return None


def run_compiled(rig, comps: list, n_steps: int, h: float,
                 progress: Callable[[float, float], None] | None, duration: float,
                 record_every: int = 1):
    """Run ``comps`` (all covered by :func:`plan`) for ``n_steps``; returns (signals at
    every ``record_every``-th exchange step with the initial row: steps 0, N, 2N, ..., up to
    ``n_steps``; samples {key: array}, whole; wall seconds; CPU seconds of this thread).
    Leaves every component and port in the state the Python loop would have left it in."""
    every = int(record_every)
    if every < 1:
        raise ValueError(f"record_every must be at least 1, not {record_every!r}")
    n_rec = n_steps // every  # recorded rows after row 0; then the spare row
    spare = n_rec + 1
    last = n_steps // every if n_steps % every == 0 else spare  # the end outputs' row
    ports = [p for c in comps for p in c.ports.values()]
    index = {id(p): i for i, p in enumerate(ports)}
    pt = np.array([[p.c, p.zc, p.e, p.f, p.void, 1.0 if p.connected else 0.0]
                   for p in ports], dtype=float).reshape(len(ports), len(PORT))
    conn = np.array([[index[id(rig.port(c.a))], index[id(rig.port(c.b))], c.line.delay_steps]
                     for c in rig.connections], dtype=np.uint64).reshape(-1, 3)
    n_max = max([c.line.delay_steps for c in rig.connections], default=1)
    # physics.line half lines: state (ring of the longest line) and parameters
    lst = np.zeros((2 * len(rig.connections), L.S_RING + L.ring_length(n_max)))
    lpar = np.zeros((2 * len(rig.connections), L.N_HPAR))
    lzs = np.array([c.line.zs for c in rig.connections], dtype=float)
    for m, c in enumerate(rig.connections):  # quiescent: the far end's initial wave
        pa, pb = rig.port(c.a), rig.port(c.b)
        st, par = c.line.state(pb.e - c.line.zs * pb.f, pa.e - c.line.zs * pa.f)
        lst[2 * m:2 * m + 2, :st.shape[1]] = st
        lpar[2 * m:2 * m + 2] = par
    by = {kind: [c for c in comps if c.kind == kind] for kind in KINDS}

    # command: no inputs, so its outputs for every step come first, from the Python object
    cmdrec = buffers.zeros((len(by["command"]), n_steps + 1, 1))
    for j, c in enumerate(by["command"]):
        cmdrec[j, 0, 0] = c.outputs["u"]
        cmdrec[j, 1:, 0] = c.steps(n_steps, h)
    valves = by["valve"]
    # the input board: every input of every component in the loop, a slot each, as the
    # components hold them now; and the rig's scalar signals onto it, in the rig's order
    slot: dict[tuple[str, str], int] = {}
    board: list[float] = []
    for c in comps:
        for name in INS.get(c.kind, ()):
            slot[(c.name, name)] = len(board)
            board.append(float(c.inputs[name]))
    inp = np.array([*board, 0.0], dtype=float)  # one spare slot: never empty
    routes = np.array([[KINDS.index(rig.components[s.src[0]].kind),
                        by[rig.components[s.src[0]].kind].index(rig.components[s.src[0]]),
                        OUTS[rig.components[s.src[0]].kind].index(s.src[1]), slot[s.dst]]
                       for s in rig.signals if not s.samples], dtype=np.int64).reshape(-1, 4)

    def slots(group: list) -> np.ndarray:
        """The first input slot of each component of ``group``."""
        return np.array([slot[(c.name, INS[c.kind][0])] for c in group], dtype=np.int64)

    vin = slots(valves)

    pumps, tanks = by["pump"], by["tank"]
    pports = np.array([index[id(p.port)] for p in pumps], dtype=np.int64)
    pp, pst, prec = _group(pumps, PUMP_OUT, spare)
    vp, vst, vrec = _group(valves, VALVE_OUT, spare, h)
    vports = np.array([[index[id(v.P)], index[id(v.T)], index[id(v.A)], index[id(v.B)]]
                       for v in valves], dtype=np.int64).reshape(-1, 4)
    dead = np.zeros((len(valves), max([v.dead_ring.size for v in valves], default=1)))
    for j, v in enumerate(valves):
        dead[j, :v.dead_ring.size] = v.dead_ring
    tports = np.array([index[id(t.port)] for t in tanks], dtype=np.int64)
    tp, tst, trec = _group(tanks, TANK_OUT, spare)

    cyls = by["cylinder"]
    nc = len(cyls)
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
    cports = np.array([[index[id(c.A)], index[id(c.B)], index[id(c.rod)]] for c in cyls],
                      dtype=np.int64).reshape(-1, 3)
    n_samples = np.array([max(1, round(h * c.p.sample_rate)) for c in cyls], dtype=np.int64)
    n_sub = np.array([int(c.p.substeps) for c in cyls], dtype=np.int64)
    dt = np.array([h / (n_samples[j] * n_sub[j]) for j in range(nc)], dtype=float)
    crec = _record(cyls, CYLINDER_OUT, spare)
    # the plug-ins' compiled laws of every cylinder, stacked (cylinder j: rows claw[j])
    law_effects = [e for c in cyls for e in c.laws.effects]
    laws = CylinderLaws(law_effects)
    claw = np.zeros((max(nc, 1), 2), dtype=np.int64)
    q = 0
    for j, c in enumerate(cyls):
        claw[j] = (q, c.laws.count)
        laws.state[q:q + c.laws.count, :c.laws.state.shape[1]] = c.laws.state[:c.laws.count]
        q += c.laws.count
    # the samples are written even where one per step equals an output (the chamber pressure
    # the step ends with): writing them to one slot instead made the impact and telescopic
    # loops at 0.1 ms 15-40 % slower (bench_sim.py, side by side)
    n_smax = int(max(n_samples, default=1))
    csa = buffers.zeros((nc, n_steps * n_smax), touch=True)
    csb = buffers.zeros((nc, n_steps * n_smax), touch=True)

    teles = by["telescopic"]
    ng = len(teles)
    gports = np.array([[index[id(c.A)], index[id(c.rod)]] for c in teles],
                      dtype=np.int64).reshape(-1, 2)
    gp, gst, grec = _group(teles, TELE_OUT, spare)
    gstages = np.array([c.stages.x.size for c in teles], dtype=np.int64)
    n_gst = int(max(gstages, default=1))
    gxs, gareas, gstrokes = (np.zeros((ng, n_gst)) for _ in range(3))
    for j, c in enumerate(teles):
        n = c.stages.x.size
        gxs[j, :n], gareas[j, :n], gstrokes[j, :n] = (c.stages.x, c.stages.area_row,
                                                       c.stages.stroke_row)
    gterms = np.array([c.terms for c in teles]).reshape(ng, K.N_TERMS)
    g_samples = np.array([c.samples_per_step(h) for c in teles], dtype=np.int64)
    gsa = buffers.zeros((ng, n_steps * int(max(g_samples, default=1))), touch=True)

    impacts = by["impact"]
    xports = np.array([index[id(c.rod)] for c in impacts], dtype=np.int64)
    xp, xst, xrec = _group(impacts, IMPACT_OUT, spare)

    rams, tubes = by["ram_cylinder"], by["tube"]
    nr = len(rams)
    rports = np.array([index[id(c.A)] for c in rams], dtype=np.int64)
    rst = np.array([c._state for c in rams]).reshape(nr, N_RSTATE)
    rg = np.array([c._geom for c in rams]).reshape(nr, N_RGEOM)
    rtm = np.array([c.terms for c in rams]).reshape(nr, K.N_TERMS)
    rnsub = np.array([c.substeps_for(h) for c in rams], dtype=np.int64)
    rrel = np.array([c.p.release_time for c in rams], dtype=float)
    rrec = _record(rams, RAM_OUT, spare)
    uports = np.array([[index[id(c.A)], index[id(c.B)]] for c in tubes],
                      dtype=np.int64).reshape(-1, 2)
    up, ust, urec = _group(tubes, TUBE_OUT, spare)

    # the seed 004 parts: variable pumps, sampled sensors, pressure and flow controllers,
    # emulated cylinders
    vpumps = by["variable_pump"]
    wp, wst, wrec = _group(vpumps, VPUMP_OUT, spare, h)
    wports = np.array([index[id(c.port)] for c in vpumps], dtype=np.int64)
    wring = np.zeros((len(vpumps), max([c.ring.size for c in vpumps], default=1)))
    for j, c in enumerate(vpumps):
        wring[j, :c.ring.size] = c.ring
    sensors, pctrls = by["sampled_sensor"], by["pressure_controller"]
    fctrls, emus = by["flow_controller"], by["emulated_cylinder"]
    sp, sst, srec = _group(sensors, SENSOR_OUT, spare, h)
    cp, cs, crc = _group(pctrls, PCTRL_OUT, spare, h)
    fp, fs, frc = _group(fctrls, FCTRL_OUT, spare)
    ep, es, erc = _group(emus, EMU_OUT, spare)
    etm = np.array([c.terms for c in emus]).reshape(len(emus), K.N_TERMS)
    # every kind's output record, in ``KINDS``' order (the signals' sources)
    kind_recs = (cmdrec, prec, vrec, trec, crec, grec, xrec, rrec, urec, wrec, srec, crc, frc,
                 erc)

    # every connected port's effort and flow, as the Python runner records them: where the
    # component's kernel sets one to an output, to the bit (``*_PORT_OUT``), that output's
    # record; else a column of ``port_rec``, which the loop writes
    recs = {id(c): (rec, j, lay, alias)
            for group, rec, lay, alias in ((cyls, crec, CYLINDER_OUT, CYLINDER_PORT_OUT),
                                           (tanks, trec, TANK_OUT, TANK_PORT_OUT),
                                           (teles, grec, TELE_OUT, TELE_PORT_OUT),
                                           (impacts, xrec, IMPACT_OUT, IMPACT_PORT_OUT),
                                           (rams, rrec, RAM_OUT, RAM_PORT_OUT),
                                           (tubes, urec, TUBE_OUT, TUBE_PORT_OUT),
                                           (vpumps, wrec, VPUMP_OUT, VPUMP_PORT_OUT))
            for j, c in enumerate(group)}
    port_keys: list[str] = []  # every port signal, in the Python runner's order
    port_alias: dict[str, np.ndarray] = {}
    rec_ports_list = []
    for c in comps:
        rec, j, lay, alias = recs.get(id(c), (None, 0, None, {}))
        for name, p in c.ports.items():
            if p.connected:
                for col, tag in ((P_E, "e"), (P_F, "f")):
                    key = f"{c.name}.{name}.{tag}"
                    port_keys.append(key)
                    if f"{name}.{tag}" in alias:
                        port_alias[key] = rec[j, :n_rec + 1,
                                             getattr(lay, alias[f"{name}.{tag}"])]
                    else:
                        rec_ports_list.append((index[id(p)], col))
    rec_ports = np.array(rec_ports_list, dtype=np.uint64).reshape(-1, 2)
    port_rec = buffers.zeros((spare + 1, len(rec_ports_list)), touch=True)
    for q, (i, col) in enumerate(rec_ports_list):
        port_rec[0, q] = pt[i, col]

    # zero steps first: loads (or compiles) the loop outside the timing, so ``wall`` is the
    # simulation's own
    args = (h, pt, conn, lst, lpar, lzs,
            (pports, pp, pst, prec) if pumps else None,
            (vports, vp, vst, dead, vrec, vin) if valves else None,
            (tports, tp, tst, trec) if tanks else None,
            (cports, cst, cgeo, cterms, carea, cend, cbound, cflows, n_samples, n_sub, dt,
             crec, csa, csb) if cyls else None, nc,
            (gports, gp, gst, gxs, gareas, gstrokes, gstages, gterms, g_samples, grec, gsa)
            if teles else None, np.zeros(0),
            (xports, xp, xst, xrec) if impacts else None,
            (rports, rst, rg, rtm, rrec, rnsub, rrel) if rams else None,
            (uports, up, ust, urec) if tubes else None, rec_ports, port_rec,
            (laws.force, laws.static, laws.leak_a, laws.leak_b, laws.advance)
            if laws.count else None, claw, laws.params, laws.state, inp, routes, kind_recs,
            (wports, wp, wst, wring, wrec, slots(vpumps)) if vpumps else None,
            (sp, sst, srec, slots(sensors)) if sensors else None,
            (cp, cs, crc, slots(pctrls)) if pctrls else None,
            (fp, fs, frc, slots(fctrls)) if fctrls else None,
            (ep, es, etm, erc, slots(emus)) if emus else None, every, spare)
    _loop(0, 0, *args)
    t0, c0 = time.perf_counter(), time.thread_time()
    chunk = max(1, n_steps // 20) if progress is not None else n_steps
    for k0 in range(0, n_steps, max(chunk, 1)):
        k1 = min(n_steps, k0 + chunk)
        code = _loop(k0, k1, *args)
        if code >= 0:
            j, k = divmod(int(code), 1 << 40)
            if j >= nc:
                raise SimulationError(
                    f"{rams[j - nc].name}: state left the finite range at t = {k * h:.6g} s "
                    f"(p={rst[j - nc, R_P]}, v={rst[j - nc, R_V]})")
            st = cst[j]
            raise SimulationError(
                f"{cyls[j].name}: state left the finite range at t = {k * h:.6g} s "
                f"(p_a={st[K.S_PA]}, p_b={st[K.S_PB]}, v={st[K.S_V]})")
        if progress is not None:
            progress(k1 * h, duration)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0

    # write the end state back into the Python objects
    for p, row in zip(ports, pt, strict=True):
        p.c, p.zc, p.e, p.f, p.void = (float(x) for x in row[:5])
    for j, p in enumerate(pumps):
        p.state_row[:] = pst[j]
        p.outputs.update(zip(PUMP_OUTPUTS, prec[j, last].tolist(), strict=True))
    for j, v in enumerate(valves):
        v.state_row[:] = vst[j]
        v.dead_ring[:] = dead[j, :v.dead_ring.size]
        v.outputs.update(zip(VALVE_OUTPUTS, vrec[j, last].tolist(), strict=True))
    for j, t in enumerate(tanks):
        t.state_row[:] = tst[j]
        t.outputs.update(zip(TANK_OUT._fields, trec[j, last].tolist(), strict=True))
    for j, c in enumerate(vpumps):
        c.state_row[:] = wst[j]
        c.ring[:] = wring[j, :c.ring.size]
    for group, st in ((sensors, sst), (pctrls, cs), (fctrls, fs), (emus, es)):
        for j, c in enumerate(group):
            c.state_row[:] = st[j]
    for c in comps:  # the inputs as the signals left them
        for name in INS.get(c.kind, ()):
            c.inputs[name] = float(inp[slot[(c.name, name)]])
    samples: dict[str, np.ndarray] = {}
    for j, c in enumerate(cyls):
        q, n = claw[j]
        c.laws.state[:n] = laws.state[q:q + n, :c.laws.state.shape[1]]
        c._state[:] = cst[j]
        c._bound[:] = cbound[j]
        c._flows[:] = cflows[j]
        c.outputs.update(zip(CYLINDER_OUTPUTS, crec[j, last].tolist(), strict=True))
        n = int(n_samples[j])
        samples[f"{c.name}.p_a"] = csa[j, :n_steps * n].copy()
        samples[f"{c.name}.p_b"] = csb[j, :n_steps * n].copy()
        c.samples["p_a"] = samples[f"{c.name}.p_a"][-n:] if n_steps else np.empty(0)
        c.samples["p_b"] = samples[f"{c.name}.p_b"][-n:] if n_steps else np.empty(0)

    for j, c in enumerate(teles):
        c.state_row[:] = gst[j]
        c.stages.x[:] = gxs[j, :c.stages.x.size]
        c.outputs.update(zip(TELE_OUT._fields, grec[j, last].tolist(), strict=True))
        n = int(g_samples[j])
        samples[f"{c.name}.p_a"] = gsa[j, :n_steps * n].copy()
        c.samples["p_a"] = samples[f"{c.name}.p_a"][-n:] if n_steps else np.empty(0)

    for j, c in enumerate(impacts):
        c.state_row[:] = xst[j]
        c.outputs.update(zip(IMPACT_OUT._fields, xrec[j, last].tolist(), strict=True))
    for j, c in enumerate(rams):
        c._state[:] = rst[j]
        c._n_sub = (h, int(rnsub[j]))
        c.outputs.update(zip(RAM_OUT._fields, rrec[j, last].tolist(), strict=True))
    for j, c in enumerate(tubes):
        c.state_row[:] = ust[j]
        c.outputs.update(zip(TUBE_OUT._fields, urec[j, last].tolist(), strict=True))

    signals: dict[str, np.ndarray] = {}
    for kind, rec in zip(KINDS, kind_recs, strict=True):
        for j, c in enumerate(by[kind]):
            for col, key in enumerate(OUTS[kind]):  # (the command's record is whole)
                signals[f"{c.name}.{key}"] = (rec[j, ::every, col] if kind == "command"
                                              else rec[j, :n_rec + 1, col])
    for kind, rec in zip(KINDS[9:], kind_recs[9:], strict=True):  # the seed 004 parts' outputs
        for j, c in enumerate(by[kind]):
            c.outputs.update(zip(OUTS[kind], rec[j, last].tolist(), strict=True))
    columns = iter(range(len(rec_ports_list)))
    for key in port_keys:
        signals[key] = (port_alias[key] if key in port_alias
                        else port_rec[:n_rec + 1, next(columns)])
    return signals, samples, wall, cpu
