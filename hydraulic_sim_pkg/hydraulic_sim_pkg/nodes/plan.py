"""The lockstep plan of one node: which components it steps and what it needs from whom.

ROS-free. A node hosts one component (or a small group, e.g. the valve and its tank); the
plan is read off the rig that ``build_rig`` makes from the same config every node loads, so
every node agrees on the topology, the line impedances and delays, and the initial state.

The rules are those of ``sim.runner`` (its docstring): at loop ``k`` (interval
``[k h, (k+1) h]``, published as step ``j = k + 1``)

- a port whose line of delay ``n`` leads to a remote component gets the wave
  ``c = e - Zc f`` of the far port from the remote's step ``j = k - n + 1`` (the quiescent
  initial wave while ``k < n``);
- a scalar signal from a remote component takes its output from step ``j = k`` (the initial
  output at ``k = 0``);
- a high-rate signal from a remote component takes its samples of step ``j = k + 1`` (the
  same interval);
- a producer whose consumer does not feed back (the command source, the cylinder feeding the
  transducer) waits until that consumer has reached ``j >= k - LOCKSTEP_WINDOW``, so no
  queue can overflow.

Each dependency is one ``Need``: "the latest step seen on topic T must be >= k + offset".

Lookahead (:func:`lookahead`): a line of ``n`` whole delay steps lets each end run ``n``
steps before it needs the far end's later waves (the interpolation of a fractional delay
reads ring entries ``k - n`` and ``k - n - 1``, both there by loop ``k``), so a node waits
once per block of ``B`` steps, ``B`` the smallest ``n`` of its lines to other nodes, for
what the whole block needs, and then steps the block: the same inputs at every step as step
by step, so the same numbers. No deadlock: the node furthest behind, at step ``P``, needs
its neighbours at ``P + B - n <= P``, which they have (and blocks within half the window
keep the producer-consumer windows clear, :func:`lookahead`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from hydraulic_msgs_py import topics

from ..errors import GraphError
from ..physics.component import Component, Port
from ..sim.rig import Rig


@dataclass
class RemotePort:
    """A local port fed by a remote port through a line."""

    local: Port
    remote_component: str
    remote_port: str
    zc: float
    delay: int
    initial_wave: float


@dataclass
class RemoteScalar:
    dst: dict[str, float]  # the local component's inputs
    dst_key: str
    src_component: str
    src_output: str
    initial: float


@dataclass
class RemoteSamples:
    dst: dict  # the local component's input_samples
    dst_key: str
    src_component: str
    src_signal: str


@dataclass
class InternalLine:
    a: Port
    b: Port
    to_a: deque
    to_b: deque


@dataclass
class InternalSignal:
    src: dict
    src_key: str
    dst: dict
    dst_key: str
    samples: bool


@dataclass
class Plan:
    """Everything one lockstep node needs to know about its place in the rig."""

    node: str
    rig: Rig
    local: list[Component]  # in stepping order
    remote_ports: list[RemotePort] = field(default_factory=list)
    remote_scalars: list[RemoteScalar] = field(default_factory=list)
    remote_samples: list[RemoteSamples] = field(default_factory=list)
    internal_lines: list[InternalLine] = field(default_factory=list)
    internal_signals: list[InternalSignal] = field(default_factory=list)
    # remote components whose ports message we read, with the step offset we need:
    # latest(j) >= k + offset at loop k (offset <= 0 for lines, 0 for scalars, -W for windows)
    ports_offsets: dict[str, int] = field(default_factory=dict)
    # remote (component, signal) sample streams we read: need j = k + 1
    sample_sources: list[tuple[str, str]] = field(default_factory=list)
    # local (component, signal) sample streams a remote node consumes: publish each step
    sample_outputs: list[tuple[str, str]] = field(default_factory=list)
    # local scalar outputs that feed a remote input: also published as Float64 on dst/input
    scalar_outputs: list[tuple[str, str, str, str]] = field(default_factory=list)
    neighbours: set[str] = field(default_factory=set)  # every remote lockstep component

    def ports_names(self, comp: Component) -> list[str]:
        """The JointState names of ``comp``: connected ports, then scalar outputs."""
        return port_names(comp)


def is_pure_source(rig: Rig, name: str) -> bool:
    """A component with no lines and no input signals (the command source): it never waits
    for anyone but the window, so a consumer may run ahead of it by any block."""
    return (not any(name in (c.a[0], c.b[0]) for c in rig.connections)
            and not any(s.dst[0] == name for s in rig.signals))


def lookahead(plan: Plan, window: int) -> int:
    """Steps the node of ``plan`` may step between two waits (module docstring): the
    smallest whole delay of its lines to other nodes; 1 with a scalar or same-step sample
    input from a component that depends on it in turn; at most half of what the ``window``
    leaves beyond ``topics.STEP_EVERY`` (a producer held by the window waits for its
    consumer at ``k + B - window``, which tells its progress only every ``STEP_EVERY``
    steps, and the consumer for it at up to ``k + B - 1``: with both blocks within that
    half, the one behind can always go on)."""
    rig = plan.rig
    block = max(1, (window - topics.STEP_EVERY) // 2)
    for comp, off in plan.ports_offsets.items():
        if off <= -window or (off == 0 and is_pure_source(rig, comp)):
            continue  # a window, or a source that runs ahead by itself
        block = min(block, 1 - off)
    for src, _ in plan.sample_sources:
        if plan.ports_offsets.get(src, -window) > -window and not is_pure_source(rig, src):
            block = 1
    return max(1, block)


def is_pure_sink(rig: Rig, name: str) -> bool:
    """A transducer with no lines and no outputs read by anyone: it publishes no JointState
    and no blocks, only its FluidPressure stream (a real driver may take its place, marked
    absent) and its step topic."""
    comp = rig.components[name]
    return (comp.kind == "sensor"
            and not any(name in (c.a[0], c.b[0]) for c in rig.connections)
            and not any(s.src[0] == name for s in rig.signals))


def progress_topic(rig: Rig, name: str) -> str:
    """The topic that tells a node which only waits on component ``name`` (a window) how
    far it has got: its step topic, which its lockstep node sends every
    ``topics.STEP_EVERY`` steps (a pure sink's too: reading its FluidPressure instead would
    take one message per output sample). ``rig`` is not read; kept for the callers."""
    del rig
    return topics.step_topic(name)


def read_remotely(rig: Rig, name: str, local: set[str]) -> bool:
    """Does a component outside ``local`` read ``name``'s ports message?"""
    for c in rig.connections:
        if name in (c.a[0], c.b[0]) and not {c.a[0], c.b[0]} <= local:
            return True
    return any(s.src[0] == name and s.dst[0] not in local and not s.samples
               for s in rig.signals) or any(
        s.dst[0] == name and s.src[0] not in local for s in rig.signals)


def block_read_remotely(rig: Rig, name: str, local: set[str]) -> bool:
    """Does a node outside ``local`` read the rows of ``name``'s ``ports_block`` (the far
    end of a line to it, or a scalar output it takes)? A node that only waits on ``name``
    (a window: the command on its valve, a transducer on its cylinder) reads its step topic
    instead."""
    return any(name in (c.a[0], c.b[0]) and not {c.a[0], c.b[0]} <= local
               for c in rig.connections) or any(
        s.src[0] == name and s.dst[0] not in local and not s.samples for s in rig.signals)


def waited_on_remotely(rig: Rig, name: str, local: set[str]) -> bool:
    """Does a component outside ``local`` wait on ``name`` (a line or any signal between
    them, sample streams included)? Such a node follows ``name``'s step topic (a window)
    even when it reads no ports message of it: the transducer of a cylinder hosted, not
    first, in a group of other components."""
    return any(name in (c.a[0], c.b[0]) and not {c.a[0], c.b[0]} <= local
               for c in rig.connections) or any(
        name in (s.src[0], s.dst[0]) and not {s.src[0], s.dst[0]} <= local
        for s in rig.signals)


def port_names(comp: Component) -> list[str]:
    names = [p for p, port in comp.ports.items() if port.connected]
    names += list(comp.outputs)
    if len(set(names)) != len(names):
        raise GraphError(f"component {comp.name}: a port and an output share a name "
                         f"({', '.join(names)}); the JointState names must be unique")
    return names


def _order(rig: Rig, names: list[str]) -> list[str]:
    """``names`` with consumers of same-step samples after their sources."""
    after = {n: {s.src[0] for s in rig.signals if s.samples and s.dst[0] == n
                 and s.src[0] in names} for n in names}
    out: list[str] = []

    def visit(n: str, stack: tuple[str, ...]) -> None:
        if n in out:
            return
        if n in stack:
            raise GraphError(f"high-rate signals form a loop through {n}")
        for m in sorted(after[n]):
            visit(m, (*stack, n))
        out.append(n)

    for n in names:
        visit(n, ())
    return out


def make_plan(rig: Rig, components: list[str], *, window: int,
              absent: frozenset[str] = frozenset(), node: str | None = None) -> Plan:
    """The plan of the node that hosts ``components`` of ``rig``.

    ``absent`` names components of the config that do not run in this graph (a sensor
    replaced by a real driver): a node that needs one of them cannot run (GraphError); a
    node they would have consumed from simply does not wait for them.
    """
    node = node or components[0]
    for name in components:
        if name not in rig.components:
            raise GraphError(f"node {node}: the rig has no component {name!r} "
                             f"(components: {', '.join(rig.components)})")
    local_set = set(components)
    plan = Plan(node, rig, [rig.components[n] for n in _order(rig, components)])

    def need(comp: str, offset: int) -> None:
        if comp in absent:
            raise GraphError(f"node {node}: needs component {comp!r}, which is marked absent "
                             "from the graph")
        plan.ports_offsets[comp] = max(plan.ports_offsets.get(comp, offset), offset)
        plan.neighbours.add(comp)

    for con in rig.connections:
        (ca, pa_name), (cb, pb_name) = con.a, con.b
        pa, pb = rig.port(con.a), rig.port(con.b)
        n = con.line.delay_steps
        if ca in local_set and cb in local_set:
            plan.internal_lines.append(InternalLine(pa, pb, deque([pb.wave_out()] * n, maxlen=n),
                                                    deque([pa.wave_out()] * n, maxlen=n)))
            continue
        for (lc, _lp), (rc, rp), lport, rport in (((ca, pa_name), (cb, pb_name), pa, pb),
                                                 ((cb, pb_name), (ca, pa_name), pb, pa)):
            if lc in local_set:
                plan.remote_ports.append(RemotePort(lport, rc, rp, con.line.zc, n,
                                                    rport.wave_out()))
                need(rc, 1 - n)

    for sig in rig.signals:
        src, dst = rig.components[sig.src[0]], rig.components[sig.dst[0]]
        s_local, d_local = sig.src[0] in local_set, sig.dst[0] in local_set
        if s_local and d_local:
            store = src.samples if sig.samples else src.outputs
            dstore = dst.input_samples if sig.samples else dst.inputs
            plan.internal_signals.append(InternalSignal(store, sig.src[1], dstore, sig.dst[1],
                                                        sig.samples))
        elif d_local:
            if sig.samples:
                plan.remote_samples.append(RemoteSamples(dst.input_samples, sig.dst[1],
                                                         sig.src[0], sig.src[1]))
                if sig.src[0] in absent:
                    need(sig.src[0], 0)  # raises
                plan.sample_sources.append((sig.src[0], sig.src[1]))
                plan.neighbours.add(sig.src[0])
                # the ports message of the source is read too (progress, end of run)
                plan.ports_offsets.setdefault(sig.src[0], -window)
            else:
                plan.remote_scalars.append(RemoteScalar(dst.inputs, sig.dst[1], sig.src[0],
                                                        sig.src[1], src.outputs[sig.src[1]]))
                need(sig.src[0], 0)
        elif s_local:
            if not sig.samples:
                plan.scalar_outputs.append((sig.src[0], sig.src[1], sig.dst[0], sig.dst[1]))
            # published even for an absent consumer: a real transducer's driver stands in
            # for it, and the residual monitor models the transducer from these samples
            if sig.samples and (sig.src[0], sig.src[1]) not in plan.sample_outputs:
                plan.sample_outputs.append((sig.src[0], sig.src[1]))
            if sig.dst[0] not in absent:
                plan.neighbours.add(sig.dst[0])
                plan.ports_offsets.setdefault(sig.dst[0], -window)
    return plan
