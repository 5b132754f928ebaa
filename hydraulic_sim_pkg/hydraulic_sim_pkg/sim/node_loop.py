"""One lockstep node's components stepped a block at a time in one compiled call (numba).

ROS-free. A graph node (``nodes.lockstep``) hosts one component or a small group and trades
its line ends' waves with the other nodes a block of ``B`` exchange steps at a time (the
lines' whole delay, ``nodes.plan.lookahead``). Stepping that block from Python costs, per
step, a call of every component's ``step`` wrapper and of the line kernels, and for the
cylinder numba's unboxing of the plug-in law tuples (about 0.3 ms a call, more than the
physics). :class:`NodeLoop` instead hands the whole block to :func:`_block`, which calls for
every step exactly what the node's Python loop calls, in the same order, so the numbers are
the same:

- each remote line end: ``physics.line.half_push`` of the far port's wave ``e - Zs f`` from
  the far component's step ``j = k - n + 1`` (rows of the neighbour's block messages, kept
  in the ring ``rbuf``), then ``half_arrive``; each line inside the node: both halves;
- each scalar input (a slot of one input board, ``_block``): a remote source's output of
  step ``j = k`` (the initial output at ``k = 0``), a local source's output of the step
  before (its present output at ``k = 0``), or the component's constant input;
- each component's own compiled kernel (``physics.pump.pump_step``, ``valve_step``,
  ``tank_step``, ``cylinder_step``, ``telescopic_step``, ``impact_step``, and for the seed
  004 testbed ``variable_pump_step``, ``sampled_sensor_step``, ``pressure_controller_step``,
  ``flow_controller_step``, ``emulated_step``), the same the components' ``step`` and
  ``sim.compiled`` call; a command source's outputs come from its Python object
  (``Command.steps``), computed for the whole run at the start.

The block's outgoing rows (each connected port's ``e``, ``f``, then the outputs, the
layout of ``nodes.blocks``) and 10 kHz samples come back in arrays. Components and signals
this does not cover make :func:`why_not` say why, and the node steps the Python
components as before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..physics import kernels as K
from ..physics import line as L
from ..physics.component import PORT, Component
from ..physics.cylinder import cylinder_step
from ..physics.effects.compiled_law import CylinderLaws
from ..physics.emulated_cylinder import emulated_step
from ..physics.flow_controller import flow_controller_step
from ..physics.impact import impact_step
from ..physics.pressure_controller import pressure_controller_step
from ..physics.pump import pump_step
from ..physics.sampled_sensor import sampled_sensor_step
from ..physics.tank import tank_step
from ..physics.telescopic import telescopic_step
from ..physics.valve import valve_step
from ..physics.variable_pump import variable_pump_step
from . import kinds as _kinds

P_C, P_ZC, P_E, P_F, P_VOID, P_CONN = PORT
#: the kinds the block steps (``sim.kinds`` without the ram cylinder and the tube); after
#: the command source, in the order of ``_block``'s ``recs`` (their output records)
KINDS = tuple(k for k in _kinds.KINDS if k not in ("ram_cylinder", "tube"))
#: each kind's outputs (its record's columns) and inputs (its slots on the input board)
OUT_FIELDS = {k: _kinds.OUTS[k] for k in KINDS}
IN_FIELDS = _kinds.INS

# the cylinders' plug-in laws when they have none: module constants, so that the compiled
# block takes no function-typed argument (numba unboxes those on every call from Python);
# only the compiler reads them: bound before ``_block`` is compiled, not when it loads
_NO_LAWS = CylinderLaws([])  # its rows (the laws are compiled when first read)
_LAW_F = _LAW_S = _LAW_A = _LAW_LA = _LAW_LB = None


def _bind_null_laws() -> None:
    """Bind the null laws (compiled or loaded now) to the globals ``_block`` passes."""
    global _LAW_F, _LAW_S, _LAW_A, _LAW_LA, _LAW_LB
    _LAW_F, _LAW_S, _LAW_A = _NO_LAWS.force, _NO_LAWS.static, _NO_LAWS.advance
    _LAW_LA, _LAW_LB = _NO_LAWS.leak_a, _NO_LAWS.leak_b


def _block(k0, k1, h, pt, lst, lpar, rp, rzs, rbuf, il, ilzs, inp, rsc, rinit, csc, lsc,
           pports, pp, pst, prec, vports, vp, vst, dead, vrec, vin, tports, tp, tst, trec,
           cports, cst, cgeo, cterms, carea, cend, cbound, cflows, n_samples, n_sub, dt, crec,
           csa, csb, gports, gp, gst, gxs, gareas, gstrokes, gstages, gterms, gnone, g_samples,
           grec, gsa, xports, xp, xst, xrec, wports, wp, wst, wring, wrec, win, sp, sst, srec,
           sin, qp, qst, qrec, qin, fp, fst, frec, fin, ep, est, etm, erec, ein, recs, cmdout,
           ocol, ow, orow, lp, ls):
    """Steps ``k0 .. k1-1`` of one node (module docstring); records at ``k - k0``. Returns
    -1, or ``j * 2**40 + k`` for cylinder ``j`` whose state left the finite range at ``k``.

    ``rp`` rows: (half-line row in ``lst``, port row, remote index, column of e, column of
    f, whole delay n); ``il`` rows: (half-line row towards a, port a, port b) of the lines
    inside the node (the row towards b follows). Scalar inputs, as the node's Python loop
    sets them (one exchange step late): every input of a component is a slot of the board
    ``inp`` (``vin``, ``win``, ... the first slot of each component's inputs, in the order
    of its ``*_IN`` layout); at the start of step ``k`` a remote source's output of step
    ``j = k`` (``rsc`` rows: slot, remote index, column; ``rinit`` its initial output at
    ``k = 0``) and a local command source's (``csc`` rows: slot, row of ``cmdout``); at the
    end of step ``k`` the outputs it ends with of a local source (``lsc`` rows: slot, its
    record in ``recs``, its row there, column), read at step ``k + 1``. The rows the node
    sends, ``orow[o, k - k0]`` for component ``o``, are gathered per column ``c < ow[o]``
    from ``ocol[o, c]`` = (source, row, column): source 0 / 1 the effort / flow of
    port-table row ``row``, 2 the command sources' outputs ``cmdout[row, k + 1]``, ``3 + i``
    the output record ``recs[i]`` (``recs[i][row, k - k0, column]``: the pumps, valves,
    tanks, cylinders, telescopic cylinders, impacts, variable pumps, sampled sensors,
    pressure controllers, flow controllers, emulated cylinders)."""
    ring = rbuf.shape[1]
    for k in range(k0, k1):
        b = k - k0
        t = k * h
        for i in range(rp.shape[0]):
            row, port, ri, ie, jf, n = rp[i, 0], rp[i, 1], rp[i, 2], rp[i, 3], rp[i, 4], rp[i, 5]
            j = k - n + 1
            if j >= 1:
                slot = j % ring
                L.half_push(lst, lpar, row, k - n,
                            rbuf[ri, slot, ie] - rzs[i] * rbuf[ri, slot, jf])
            pt[port, P_C] = L.half_arrive(lst, lpar, row, k)
        for m in range(il.shape[0]):
            row = il[m, 0]
            pt[il[m, 1], P_C] = L.half_arrive(lst, lpar, row, k)
            pt[il[m, 2], P_C] = L.half_arrive(lst, lpar, row + 1, k)
        for q in range(rsc.shape[0]):
            inp[rsc[q, 0]] = rbuf[rsc[q, 1], k % ring, rsc[q, 2]] if k >= 1 else rinit[q]
        for q in range(csc.shape[0]):
            inp[csc[q, 0]] = cmdout[csc[q, 1], k]
        for j in range(pp.shape[0]):
            pump_step(pt, pports[j], pp[j], pst[j], prec[j, b], t, h)
        for j in range(vp.shape[0]):
            valve_step(pt, vports[j, 0], vports[j, 1], vports[j, 2], vports[j, 3], vp[j],
                       vst[j], dead[j], vrec[j, b], inp[vin[j]], h)
        for j in range(tp.shape[0]):
            tank_step(pt, tports[j], tp[j], tst[j], trec[j, b], h)
        for j in range(cports.shape[0]):
            ns = n_samples[j]
            if not cylinder_step(pt, cports[j, 0], cports[j, 1], cports[j, 2], cst[j], cgeo[j],
                                 cterms[j], carea[j], cend[j], cbound[j], ns, n_sub[j], dt[j],
                                 csa[j, b * ns:(b + 1) * ns], csb[j, b * ns:(b + 1) * ns],
                                 cflows[j], crec[j, b], _LAW_F, _LAW_S, _LAW_LA, _LAW_LB,
                                 _LAW_A, 0, 0, lp, ls):
                return j * (1 << 40) + k
        for j in range(gp.shape[0]):
            ns, n_st = g_samples[j], gstages[j]
            telescopic_step(pt, gports[j, 0], gports[j, 1], gp[j], gst[j], gxs[j, :n_st],
                            gareas[j, :n_st], gstrokes[j, :n_st], gterms[j], gnone, gnone, ns,
                            gsa[j, b * ns:(b + 1) * ns], grec[j, b], h)
        for j in range(xp.shape[0]):
            impact_step(pt, xports[j], xp[j], xst[j], xrec[j, b], t, h)
        for j in range(wp.shape[0]):
            variable_pump_step(pt, wports[j], wp[j], wst[j], wring[j], wrec[j, b],
                               inp[win[j]], h)
        for j in range(sp.shape[0]):
            sampled_sensor_step(sp[j], sst[j], srec[j, b], inp[sin[j]])
        for j in range(qp.shape[0]):
            i = qin[j]
            pressure_controller_step(qp[j], qst[j], qrec[j, b], inp[i], inp[i + 1], t, h)
        for j in range(fp.shape[0]):
            i = fin[j]
            flow_controller_step(fp[j], fst[j], frec[j, b], inp[i], inp[i + 1], inp[i + 2], h)
        for j in range(ep.shape[0]):
            i = ein[j]
            emulated_step(ep[j], est[j], etm[j], gnone, erec[j, b], inp[i], inp[i + 1], h)
        for m in range(il.shape[0]):
            row, ia, ib = il[m, 0], il[m, 1], il[m, 2]
            L.half_push(lst, lpar, row, k, pt[ib, P_E] - ilzs[m] * pt[ib, P_F])
            L.half_push(lst, lpar, row + 1, k, pt[ia, P_E] - ilzs[m] * pt[ia, P_F])
        for q in range(lsc.shape[0]):
            inp[lsc[q, 0]] = recs[lsc[q, 1]][lsc[q, 2], b, lsc[q, 3]]
        for o in range(ow.shape[0]):
            for c in range(ow[o]):
                src, r, col = ocol[o, c, 0], ocol[o, c, 1], ocol[o, c, 2]
                if src == 0:
                    val = pt[r, P_E]
                elif src == 1:
                    val = pt[r, P_F]
                elif src == 2:
                    val = cmdout[r, k + 1]
                else:
                    val = recs[src - 3][r, b, col]
                orow[o, b, c] = val
    return -1


#: called once before the block function compiles in a process (a cold disk cache: the
#: first start after an install or a change of the physics), e.g. a node's log line
compile_notice: Callable[[], None] | None = None


def _before_block_compile() -> None:
    if compile_notice is not None:
        compile_notice()
    _bind_null_laws()


if K.JIT:
    _block = K.jit(_block, network=True, before_compile=_before_block_compile)


def _rows(rows: list[np.ndarray], n: int) -> np.ndarray:
    return np.array(rows, dtype=float).reshape(n, -1) if n else np.zeros((0, 1))


def _ints(rows: list, width: int) -> np.ndarray:
    return np.array(rows, dtype=np.int64).reshape(-1, width)


def why_not(plan: Any) -> str | None:
    """None when :class:`NodeLoop` covers the node of ``plan`` (a ``nodes.plan.Plan``), else
    why not (the node then steps its Python components)."""
    if not K.JIT:
        return "numba is off (HYDRIG_JIT=0)"
    sinks = local_sinks(plan)
    for c in plan.local:
        if c in sinks:
            continue
        if c.kind not in KINDS:
            return f"{c.name} is a {c.kind} component"
        if (list(c.outputs) != list(OUT_FIELDS[c.kind])
                or list(c.inputs) != list(IN_FIELDS.get(c.kind, ()))):
            return f"{c.name}'s outputs or inputs are not its kernel's"
        if c.kind == "pump" and c.p.variable_displacement:
            return f"{c.name} has variable displacement"
        if c.kind == "cylinder" and (c._plugins or c.laws.count):
            return f"{c.name} has plug-in effects"
        if c.kind == "telescopic" and (c.coupling_area.size or c.coupling_end.size):
            return f"{c.name} has coupling stages"
        if c.input_samples:
            return f"{c.name} takes samples"
    for rs in plan.remote_scalars:
        if _input_of(plan, sinks, rs.dst, rs.dst_key) is None:
            return f"scalar input {rs.dst_key} from {rs.src_component}"
    for s in plan.internal_signals:
        if s.samples and any(s.dst is c.input_samples for c in sinks):
            continue
        if s.samples or _input_of(plan, sinks, s.dst, s.dst_key) is None:
            return f"internal signal {s.src_key} -> {s.dst_key}"
        if _output_of(plan, sinks, s.src, s.src_key) is None:
            return f"internal signal {s.src_key} from a component the block does not step"
    if plan.remote_samples or plan.sample_sources:
        return "it takes sample streams"
    for cname, sig in plan.sample_outputs:
        kind = plan.rig.components[cname].kind
        if (kind, sig) not in (("cylinder", "p_a"), ("cylinder", "p_b"), ("telescopic", "p_a")):
            return f"sample stream {cname}.{sig}"
    fed = [(id(s.dst), s.dst_key) for s in (*plan.remote_scalars, *plan.internal_signals)]
    if len(set(fed)) != len(fed):
        return "an input with two signals"
    return None


def _input_of(plan: Any, sinks: list, dst: dict, key: str) -> Component | None:
    """The component the block steps whose input ``key`` is ``dst[key]``, else None."""
    return next((c for c in plan.local if c not in sinks and c.inputs is dst
                 and key in IN_FIELDS.get(c.kind, ())), None)


def _output_of(plan: Any, sinks: list, src: dict, key: str) -> Component | None:
    """The component the block steps whose output ``key`` is ``src[key]``, else None."""
    return next((c for c in plan.local if c not in sinks and c.outputs is src
                 and c.kind in OUT_FIELDS and key in OUT_FIELDS[c.kind]), None)


def local_sinks(plan: Any) -> list[Component]:
    """The node's chunk-invariant sinks (the transducer, ``Component.deferrable``) fed only
    by local sample streams the compiled block makes (a cylinder's or a telescopic
    cylinder's ``p_a``, ``p_b``): the node steps them from Python once per block, with the
    block's samples (the same numbers as step by step)."""
    made = {("cylinder", "p_a"), ("cylinder", "p_b"), ("telescopic", "p_a")}
    out = []
    for c in plan.local:
        if not c.deferrable or any(p.connected for p in c.ports.values()):
            continue
        feeds = [s for s in plan.internal_signals if s.dst is c.input_samples]
        if any(s.dst is c.inputs for s in plan.internal_signals) or any(
                s.dst is c.inputs or s.dst is c.input_samples
                for s in (*plan.remote_scalars, *plan.remote_samples)):
            continue
        srcs = [next((d for d in plan.local if d.samples is s.src), None) for s in feeds]
        if feeds and all(d is not None and (d.kind, s.src_key) in made
                         for d, s in zip(srcs, feeds, strict=True)):
            out.append(c)
    return out


class NodeLoop:
    """The compiled block stepper of one node (module docstring).

    ``remote``: the remote components whose block rows the node receives, in the node's
    order; ``widths``: their row widths; ``ports``: the node's remote line ends as
    ``(local port, remote index, column of e, column of f, delay n, half-line state row,
    half-line params row, Zs)``; ``lines``: the lines inside the node as ``(port a, port b,
    state rows, params rows, Zs)``, as ``nodes.lockstep`` sets them up.
    """

    def __init__(self, plan: Any, h: float, n_steps: int, max_block: int,
                 widths: Sequence[int], ring: int, ports: Sequence[tuple],
                 lines: Sequence[tuple]) -> None:
        self.plan, self.h, self.n_steps, self.max_block = plan, h, n_steps, max_block
        self.sinks = local_sinks(plan)
        comps: list[Component] = [c for c in plan.local if c not in self.sinks]
        # a sink's feeds: (source component, its signal, the sink's input_samples, key)
        self.feeds = {c.name: [(next(d for d in comps if d.samples is s.src), s.src_key,
                                s.dst, s.dst_key) for s in plan.internal_signals
                               if s.dst is c.input_samples] for c in self.sinks}
        by = {kind: [c for c in comps if c.kind == kind] for kind in KINDS}
        self.by = by
        all_ports = [p for c in comps for p in c.ports.values()]
        self.index = index = {id(p): i for i, p in enumerate(all_ports)}
        self.pt = np.array([[p.c, p.zc, p.e, p.f, p.void, 1.0 if p.connected else 0.0]
                            for p in all_ports], dtype=float).reshape(len(all_ports), len(PORT))
        B = max_block
        # half lines: the remote ends' rows, then two per line inside the node
        halves = [(st[0], par[0]) for (_, _, _, _, _, st, par, _) in ports]
        for (_, _, st, par, _) in lines:
            halves += [(st[0], par[0]), (st[1], par[1])]
        width = max([s.size for s, _ in halves], default=L.S_RING + 1)
        self.lst = np.zeros((max(len(halves), 1), width))
        self.lpar = np.zeros((max(len(halves), 1), L.N_HPAR))
        for r, (s, par) in enumerate(halves):
            self.lst[r, :s.size] = s
            self.lpar[r] = par
        self.rp = _ints([(r, index[id(p)], ri, ie, jf, n)
                         for r, (p, ri, ie, jf, n, _, _, _) in enumerate(ports)], 6)
        self.rzs = np.array([p[7] for p in ports], dtype=float)
        self.rbuf = np.zeros((max(len(widths), 1), ring, max([*widths, 1])))
        self.il = _ints([(len(ports) + 2 * m, index[id(pa)], index[id(pb)])
                         for m, (pa, pb, _, _, _) in enumerate(lines)], 3)
        self.ilzs = np.array([ln[4] for ln in lines], dtype=float)

        # the command sources' outputs of the whole run, first (they have no inputs)
        self.cmd_rows: dict[str, np.ndarray] = {}
        for c in by["command"]:
            rows = np.empty(n_steps + 1)
            rows[0] = c.outputs["u"]
            rows[1:] = c.steps(n_steps, h)
            self.cmd_rows[c.name] = rows
        cmds = by["command"]
        self.cmdout = np.array([self.cmd_rows[c.name] for c in cmds]).reshape(
            len(cmds), n_steps + 1) if cmds else np.zeros((0, 1))

        # the input board: every input of every component, a slot each, as they hold them
        slot: dict[tuple[str, str], int] = {}
        board: list[float] = []
        for c in comps:
            for name in IN_FIELDS.get(c.kind, ()):
                slot[(c.name, name)] = len(board)
                board.append(float(c.inputs[name]))
        self.inp = np.array([*board, 0.0], dtype=float)  # one spare slot: never empty

        def slots(group: list) -> np.ndarray:
            """The first input slot of each component of ``group``."""
            return np.array([slot[(c.name, IN_FIELDS[c.kind][0])] for c in group],
                            dtype=np.int64)

        for kind in ("variable_pump", "sampled_sensor", "pressure_controller", "valve"):
            for c in by[kind]:
                c.prepare(h)
        pumps, valves, tanks = by["pump"], by["valve"], by["tank"]
        self.pports = np.array([index[id(p.port)] for p in pumps], dtype=np.int64)
        self.pp = _rows([p.param_row for p in pumps], len(pumps))
        self.pst = _rows([p.state_row for p in pumps], len(pumps))
        self.vports = _ints([[index[id(v.P)], index[id(v.T)], index[id(v.A)], index[id(v.B)]]
                             for v in valves], 4)
        self.vp = _rows([v.param_row for v in valves], len(valves))
        self.vst = _rows([v.state_row for v in valves], len(valves))
        self.dead = np.zeros((len(valves), max([v.dead_ring.size for v in valves], default=1)))
        for j, v in enumerate(valves):
            self.dead[j, :v.dead_ring.size] = v.dead_ring
        self.tports = np.array([index[id(t.port)] for t in tanks], dtype=np.int64)
        self.tp = _rows([t.param_row for t in tanks], len(tanks))
        self.tst = _rows([t.state_row for t in tanks], len(tanks))

        cyls = by["cylinder"]
        nc = len(cyls)
        self.cst = np.array([c._state for c in cyls]).reshape(nc, K.N_STATE)
        self.cgeo = np.array([c._geom for c in cyls]).reshape(nc, K.N_GEOM)
        self.cterms = np.array([c.terms for c in cyls]).reshape(nc, K.N_TERMS)
        n_tc = max([c.coupling_area.size for c in cyls], default=0)
        self.carea = np.zeros((nc, n_tc))
        self.cend = np.full((nc, n_tc), np.inf)
        for j, c in enumerate(cyls):
            self.carea[j, :c.coupling_area.size] = c.coupling_area
            self.cend[j, :c.coupling_end.size] = c.coupling_end
        self.cbound = np.array([c._bound for c in cyls]).reshape(nc, K.N_BOUND)
        self.cflows = np.array([c._flows for c in cyls]).reshape(nc, 2)
        self.cports = _ints([[index[id(c.A)], index[id(c.B)], index[id(c.rod)]] for c in cyls],
                            3)
        self.n_samples = np.array([max(1, round(h * c.p.sample_rate)) for c in cyls],
                                  dtype=np.int64)
        self.n_sub = np.array([int(c.p.substeps) for c in cyls], dtype=np.int64)
        self.dt = np.array([h / (self.n_samples[j] * self.n_sub[j]) for j in range(nc)],
                           dtype=float)
        n_smax = int(max(self.n_samples, default=1))
        self.csa = np.zeros((nc, B * n_smax))
        self.csb = np.zeros((nc, B * n_smax))

        teles = by["telescopic"]
        ng = len(teles)
        self.gports = _ints([[index[id(c.A)], index[id(c.rod)]] for c in teles], 2)
        self.gp = _rows([c.param_row for c in teles], ng)
        self.gst = _rows([c.state_row for c in teles], ng)
        self.gstages = np.array([c.stages.x.size for c in teles], dtype=np.int64)
        n_gst = int(max(self.gstages, default=1))
        self.gxs, self.gareas, self.gstrokes = (np.zeros((ng, n_gst)) for _ in range(3))
        for j, c in enumerate(teles):
            n = c.stages.x.size
            self.gxs[j, :n], self.gareas[j, :n], self.gstrokes[j, :n] = (
                c.stages.x, c.stages.area_row, c.stages.stroke_row)
        self.gterms = np.array([c.terms for c in teles]).reshape(ng, K.N_TERMS)
        self.g_samples = np.array([c.samples_per_step(h) for c in teles], dtype=np.int64)
        self.gsa = np.zeros((ng, B * int(max(self.g_samples, default=1))))

        impacts = by["impact"]
        self.xports = np.array([index[id(c.rod)] for c in impacts], dtype=np.int64)
        self.xp = _rows([c.param_row for c in impacts], len(impacts))
        self.xst = _rows([c.state_row for c in impacts], len(impacts))

        # the seed 004 parts
        vpumps = by["variable_pump"]
        self.wports = np.array([index[id(c.port)] for c in vpumps], dtype=np.int64)
        self.wp = _rows([c.param_row for c in vpumps], len(vpumps))
        self.wst = _rows([c.state_row for c in vpumps], len(vpumps))
        self.wring = np.zeros((len(vpumps), max([c.ring.size for c in vpumps], default=1)))
        for j, c in enumerate(vpumps):
            self.wring[j, :c.ring.size] = c.ring
        rows = {kind: (_rows([c.param_row for c in by[kind]], len(by[kind])),
                       _rows([c.state_row for c in by[kind]], len(by[kind])))
                for kind in ("sampled_sensor", "pressure_controller", "flow_controller",
                             "emulated_cylinder")}
        (self.sp, self.sst), (self.qp, self.qst) = rows["sampled_sensor"], rows[
            "pressure_controller"]
        (self.fp, self.fst), (self.ep, self.est) = rows["flow_controller"], rows[
            "emulated_cylinder"]
        emus = by["emulated_cylinder"]
        self.etm = np.array([c.terms for c in emus]).reshape(len(emus), K.N_TERMS)

        # every kind's output record of the block (``_block``'s ``recs``)
        self.recs = tuple(np.zeros((len(by[kind]), B, len(OUT_FIELDS[kind])))
                          for kind in KINDS[1:])
        (self.prec, self.vrec, self.trec, self.crec, self.grec, self.xrec, self.wrec,
         self.srec, self.qrec, self.frec, self.erec) = self.recs

        # the scalar signals onto the board: remote sources (step k's row at step k), the
        # local command sources (their outputs of the run), the other local sources (the
        # outputs a step ends with, at its end; their present outputs before the first)
        self.rsc = _ints([(slot[(_input_of(plan, self.sinks, rs.dst, rs.dst_key).name,
                                 rs.dst_key)], 0, 0) for rs in plan.remote_scalars], 3)
        self.rinit = np.array([rs.initial for rs in plan.remote_scalars], dtype=float)
        csc, lsc = [], []
        for s in plan.internal_signals:
            if s.samples:
                continue
            dst = slot[(_input_of(plan, self.sinks, s.dst, s.dst_key).name, s.dst_key)]
            src = _output_of(plan, self.sinks, s.src, s.src_key)
            if src.kind == "command":
                csc.append((dst, cmds.index(src)))
            else:
                lsc.append((dst, KINDS.index(src.kind) - 1, by[src.kind].index(src),
                            OUT_FIELDS[src.kind].index(s.src_key)))
                self.inp[dst] = float(s.src[s.src_key])
        self.csc, self.lsc = _ints(csc, 2), _ints(lsc, 4)

        # the rows of every component, gathered in the loop (see _block)
        self.row_index = {c.name: o for o, c in enumerate(comps)}
        widths_out = [2 * sum(p.connected for p in c.ports.values()) + len(c.outputs)
                      for c in comps]
        self.ow = np.array(widths_out, dtype=np.int64)
        self.ocol = np.zeros((len(comps), max([*widths_out, 1]), 3), dtype=np.int64)
        for o, c in enumerate(comps):
            cols = [(side, index[id(p)], 0) for p in c.ports.values() if p.connected
                    for side in (0, 1)]
            j = by[c.kind].index(c)
            cols += [(2 + KINDS.index(c.kind), j, i) for i in range(len(c.outputs))]
            self.ocol[o, :len(cols)] = cols
        self.orow = np.zeros((len(comps), B, max([*widths_out, 1])))
        self.args = (h, self.pt, self.lst, self.lpar, self.rp, self.rzs, self.rbuf, self.il,
                     self.ilzs, self.inp, self.rsc, self.rinit, self.csc, self.lsc,
                     self.pports, self.pp, self.pst, self.prec, self.vports, self.vp, self.vst,
                     self.dead, self.vrec, slots(valves), self.tports, self.tp, self.tst,
                     self.trec, self.cports, self.cst, self.cgeo, self.cterms, self.carea,
                     self.cend, self.cbound, self.cflows, self.n_samples, self.n_sub, self.dt,
                     self.crec, self.csa, self.csb, self.gports, self.gp, self.gst, self.gxs,
                     self.gareas, self.gstrokes, self.gstages, self.gterms, np.zeros(0),
                     self.g_samples, self.grec, self.gsa, self.xports, self.xp, self.xst,
                     self.xrec, self.wports, self.wp, self.wst, self.wring, self.wrec,
                     slots(vpumps), self.sp, self.sst, self.srec, slots(by["sampled_sensor"]),
                     self.qp, self.qst, self.qrec, slots(by["pressure_controller"]), self.fp,
                     self.fst, self.frec, slots(by["flow_controller"]), self.ep, self.est,
                     self.etm, self.erec, slots(emus), self.recs, self.cmdout, self.ocol,
                     self.ow, self.orow, _NO_LAWS.params, _NO_LAWS.state)

    def set_remote_scalar_columns(self, columns: Sequence[tuple[int, int]]) -> None:
        """(remote index, column) of each remote scalar input, in ``plan.remote_scalars``
        order (the node knows the remote components' columns)."""
        for q, (ri, col) in enumerate(columns):
            self.rsc[q, 1:] = (ri, col)

    def step(self, k0: int, k1: int) -> None:
        """Steps ``k0 .. k1-1`` (at most ``max_block``); the records then hold them."""
        code = _block(k0, k1, *self.args)
        if code >= 0:
            from ..errors import SimulationError

            j, k = divmod(int(code), 1 << 40)
            st = self.cst[j]
            raise SimulationError(
                f"{self.by['cylinder'][j].name}: state left the finite range at t = "
                f"{k * self.h:.6g} s (p_a={st[K.S_PA]}, p_b={st[K.S_PB]}, v={st[K.S_V]})")

    def rows(self, comp: Component, k0: int, k1: int) -> np.ndarray:
        """``comp``'s rows of steps ``k0+1 .. k1`` (its connected ports' e, f, then its
        outputs; ``nodes.blocks``' columns), after :meth:`step` of that block (a view,
        valid until the next block)."""
        o = self.row_index[comp.name]
        return self.orow[o, :k1 - k0, :self.ow[o]]

    def step_sinks(self, k0: int, k1: int) -> None:
        """The local sinks over steps ``k0 .. k1-1``, fed the block's samples."""
        for c in self.sinks:
            for src, key, dst, dkey in self.feeds[c.name]:
                dst[dkey] = self.samples(src, key, k0, k1)
            c.step(k0 * self.h, (k1 - k0) * self.h)

    def samples(self, comp: Component, sig: str, k0: int, k1: int) -> np.ndarray:
        """``comp``'s samples ``sig`` over steps ``k0 .. k1-1`` (a copy)."""
        n = k1 - k0
        if comp.kind == "cylinder":
            j = self.by["cylinder"].index(comp)
            ns = int(self.n_samples[j])
            return (self.csa if sig == "p_a" else self.csb)[j, :n * ns].copy()
        j = self.by["telescopic"].index(comp)
        ns = int(self.g_samples[j])
        return self.gsa[j, :n * ns].copy()

    def warm_up(self) -> None:
        """Load (or compile) the block function: zero steps."""
        _block(0, 0, *self.args)


def warm() -> float:
    """Load the compiled block function from numba's disk cache, compiling it first when the
    cache is cold (a minute on a busy machine): the launcher calls this before it starts
    the nodes, so that they load it instead of each compiling it at once. Returns the
    seconds it took."""
    import time
    from types import SimpleNamespace

    t0 = time.perf_counter()
    if K.JIT:
        empty = SimpleNamespace(local=[], remote_scalars=[], internal_signals=[], rig=None)
        NodeLoop(empty, 1e-3, 0, 1, [], 16, [], []).warm_up()
    return time.perf_counter() - t0


def inner_lines(plan: Any) -> list[tuple]:
    """The lines inside the node of ``plan`` as ``(port a, port b, state rows, params rows,
    Zs)``: quiescent, each direction holding the far end's initial wave (as ``sim.runner``
    starts them)."""
    rig = plan.rig
    line_of = {id(rig.port(end)): con for con in rig.connections for end in (con.a, con.b)}
    out = []
    for il in plan.internal_lines:
        con = line_of[id(il.a)]
        line = con.line
        pa, pb = (il.a, il.b) if rig.port(con.a) is il.a else (il.b, il.a)
        st, par = line.state(pb.e - line.zs * pb.f, pa.e - line.zs * pa.f)
        out.append((pa, pb, st, par, line.zs))
    return out


def ring_size(max_delay: int, window: int, block: int) -> int:
    """Slots of the ring of received rows: the oldest still read (``k - n``) to the newest a
    neighbour may have sent: a source held only by the window runs up to ``window`` steps
    ahead of the progress it reads, which lags by up to ``topics.STEP_EVERY``; twice the
    window, with this node's block and margin on top."""
    return L.ring_length(max_delay + 2 * window + 2 * block + 16)


__all__ = ["NodeLoop", "inner_lines", "local_sinks", "ring_size", "warm", "why_not"]
