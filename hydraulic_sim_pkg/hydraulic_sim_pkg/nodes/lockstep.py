"""The lockstep node: wraps any component(s) of a rig config and steps them as sim.runner does.

    lockstep_node --ros-args -p config:=thesis_rig.yaml -p component:=cylinder
    valve_node    --ros-args -p config:=thesis_rig.yaml -p components:=valve,tank

Every node builds the whole rig from the same config with ``build_rig`` (so all agree on
lines, delays and the initial state), keeps its own component(s) and reads the rest of the
topology off ``rig.connections`` / ``rig.signals`` (``nodes.plan``). Per exchange step it
publishes one ``sensor_msgs/JointState`` per component on ``<component>/ports`` (plus the
high-rate batches a remote node consumes, the transducer's FluidPressure, the valve command
and ``/clock`` if it is the clock master) and takes its neighbours' messages raw from an
rclpy wait set, no executor in the loop. The node owns no equation: each line end's incoming
direction is stepped by ``physics.line``'s kernels from the far port's (e, f) (fractional
delay, wall friction), and each component by its own compiled kernel, as in the in-process
loops. Where ``sim.node_loop`` covers the node's components (the pump, valve, tank, cylinder,
telescopic cylinder, impact and command source, and a transducer fed inside the node; no
plug-in effects), a whole block of steps is one compiled call that takes the neighbours'
rows and gives the block's rows back; otherwise (``compiled:=false``, or a component it does
not cover: the start-up line says which) the node calls ``Component.step`` step by step.

Start: a node that has built its rig, warmed up its kernels, made its publishers (and, with
``recorder`` set, been matched by the recorder on every one of them) makes a publisher on
``lockstep/ready``; the clock master (the command node) starts the run when every node of
``wait_for_nodes`` has one, and publishes the wall time of sim time 0 on ``lockstep/start``.

Modes: as fast as possible (default), or ``realtime:=true``: every node publishes step ``j``
not before ``start + j h``; its lag (publish time minus that target) is measured and
published on ``diagnostics`` (p50, p99, max). A step published more than ``overrun_ms``
(default: one exchange step) after its target is an *overrun*: each is counted, a warning
says how many there were (at most one line a second, with the worst lag), the
``diagnostics`` status turns WARN with ``overruns`` (in all) and ``overruns_window`` (since
the last status), and the summary at exit has ``overruns``; with a recorder the bag's
``custom_data`` has them too (``hydrig.overruns``). With a recorder, no node runs more than
``record_window`` steps ahead of the recorder's ``recorder/progress`` (back-pressure).

Lookahead: as fast as possible, a node waits for its neighbours once per block of
``lookahead`` steps (the smallest whole delay of its lines to other nodes,
``plan.lookahead``), steps the block and sends it in one message per component
(``<component>/ports_block``, ``nodes.blocks``): the same inputs as step by step, so the
same numbers, with the lines' own delay hiding the transport's latency. A neighbour it only
waits on (a window: the command source's valve, a transducer and its cylinder) it follows
on ``<component>/step`` (a Clock every ``topics.STEP_EVERY`` steps), not on every block.
In real time the nodes go step by step unless ``lookahead`` is set (a block goes out when
its last step is due, which would hold back a consumer with a shorter block or line, or a
sink).

Failures: a neighbour that disappears (no publisher left on the topic it was waiting on) or
sends nothing within ``step_timeout`` ends the node with a :class:`GraphError` naming it.
"""

from __future__ import annotations

import gc
import math
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, Float64MultiArray

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import GraphError
from ..physics.line import half_arrive, half_push, line_arrive, line_push
from ..sim import node_loop
from ..sim.config import load_config
from ..sim.node_loop import NodeLoop, inner_lines, ring_size, why_not
from ..sim.rig import Rig, build_rig
from .blocks import BlockCodec, block_columns, block_topic
from .plan import (
    Plan,
    block_read_remotely,
    is_pure_sink,
    is_pure_source,
    lookahead,
    make_plan,
    port_names,
    progress_topic,
    read_remotely,
    waited_on_remotely,
)
from .rosutil import (
    Interrupted,
    RawWaitSet,
    ReportingNode,
    ServiceThread,
    Stop,
    declare_all,
    declare_component_values,
    print_summary,
    publisher_nodes,
    run_main,
    wait_until,
)
from .signals import killable

NAN = math.nan
POLL_S = 0.1  # wait-set timeout: how often a waiting node checks its neighbours are alive
#: at start, a node still waiting for its neighbours says so after this many seconds, then
#: every ``3 *`` as long, until its ``start_timeout`` ends the wait
WAIT_NOTICE_S = 5.0


def split_list(text: str, sep: str = ",") -> list[str]:
    return [s.strip() for s in text.split(sep) if s.strip()]


PARAMETERS = (
    ("config", "", "rig YAML (required)"),
    ("overrides", "", "config overrides KEY=VALUE, ';' separated"),
    ("component", "", "the one component this node steps"),
    ("components", "", "the components this node steps (comma separated)"),
    ("absent", "", "components not run (comma separated)"),
    ("duration", 0.0, "s; 0: the config's"),
    ("realtime", False, "pace to the wall clock"),
    ("window", qos.LOCKSTEP_WINDOW, "steps a producer may run ahead of a consumer"),
    ("step_timeout", 5.0, "s without a neighbour's step before a GraphError"),
    ("start_timeout", 60.0, "s to wait for the other nodes at start"),
    ("publish_raw", False, "publish the transducer's raw sample batches"),
    ("publish_clock", "auto", "publish /clock: auto (the command node) | true | false (the "
                              "command node still starts the run)"),
    ("clock_every", 10, "publish /clock every n exchange steps"),
    ("publish_hosted", False, "also publish hosted components no other node reads (their "
                              "ports per step and blocks while anyone subscribes; the "
                              "launcher's coupled layout sets it)"),
    ("wait_for_nodes", "", "the clock master starts once these nodes are ready "
                           "(comma separated; rig_params fills it)"),
    ("lookahead", 0, "steps stepped between two waits for the neighbours; 0: the smallest "
                     "whole delay of the node's lines (plan.lookahead) as fast as possible, 1 "
                     "(step by step) in real time; capped at that delay"),
    ("overrun_ms", 0.0, "real time: ms after its target past which a step counts as an "
                        "overrun; 0: one exchange step"),
    ("input_delay", 0.2, "real time: a missing input of step j is waited for from its "
                         "due time start + j h plus this many exchange steps (the node "
                         "sleeps till then, then takes: its producers publish first, no "
                         "wait-set wake-up per message); 0: wait at once"),
    ("rt_priority", 0, "real time: run the step loop under SCHED_FIFO at this priority "
                       "(1-99, as ros2_control does; logged when refused); 0: the normal "
                       "scheduler"),
    ("sink_batch", 0, "exchange steps per sink block; 0: 10 fast, 1 real time"),
    ("compiled", True, "step the block in one compiled call (sim.node_loop) when it covers "
                       "the node's components; false: the Python components, step by step"),
    ("recorder", "", "node name of a bag recorder: match it first, then stay within "
                     "record_window steps of its progress"),
    ("record_window", qos.RECORD_WINDOW, "steps this node may run ahead of the recorder"),
)


class LockstepNode(ReportingNode):
    """One process of the graph: steps ``components`` of the rig in lockstep."""

    def __init__(self, node_name: str = "lockstep", kinds: Sequence[str] = ()) -> None:
        super().__init__(node_name)
        # read once, here: read-only, so that ros2 param set on a running node is refused
        declare_all(self, PARAMETERS)
        p = self.get_parameter
        config = str(p("config").value)
        if not config:
            raise GraphError(f"node {self.get_name()}: parameter 'config' (a rig YAML) is "
                             "required")
        overrides = split_list(str(p("overrides").value), ";")
        comps = split_list(str(p("components").value)) or split_list(str(p("component").value))
        cfg = load_config(config, overrides)
        self.rig: Rig = build_rig(cfg)
        self.me = self.get_fully_qualified_name()
        if not comps:
            comps = [default_component(self.rig, kinds, self.me)]
        self.absent = frozenset(split_list(str(p("absent").value)))
        self.window = int(p("window").value)
        self.plan: Plan = make_plan(self.rig, comps, window=self.window, absent=self.absent,
                                    node=self.me)
        # the components' values, read-only: ros2 param list/get show them
        declare_component_values(self, cfg, comps)
        self.block = lookahead(self.plan, self.window)
        if int(p("lookahead").value) > 0:
            self.block = min(self.block, int(p("lookahead").value))
        elif bool(p("realtime").value):
            # in real time a block goes out when its last step is due, up to B - 1 steps
            # after its first: a consumer whose own block or whose line is shorter would
            # wait for it (and a sink for its source's whole block), so step by step
            self.block = 1
        # sample streams feed sinks, which wait on windows only: as fast as possible they go
        # out in blocks of at least 10 steps (fewer wake-ups of the sink), within the window's
        # margin (plan.lookahead); in real time with the ports, so the sink is not held back
        self.sample_block = self.block if bool(p("realtime").value) else min(
            max(self.block, 10), max(1, self.window // 2 - 1))
        duration = float(p("duration").value) or self.rig.duration
        self.h = self.rig.exchange_step
        self.h_ns = round(self.h * 1e9)
        self.n_steps = round(duration / self.h)
        self.realtime = bool(p("realtime").value)
        self.overrun_s = (float(p("overrun_ms").value) * 1e-3) or self.h
        self.overruns = 0  # steps published later than overrun_s after their target
        self._over_window = 0  # since the last diagnostics status
        self._over_log = [0, 0.0, 0, 0.0]  # since the last warning: count, worst lag, step, t
        self._diag_step = 0  # the step of the last diagnostics status
        self.input_delay_s = (max(0.0, float(p("input_delay").value)) * self.h
                              if self.realtime else 0.0)
        self.t0 = 0.0  # the wall time of sim time 0 (real time)
        self.rt_priority = int(p("rt_priority").value) if self.realtime else 0
        self.step_timeout = float(p("step_timeout").value)
        self.start_timeout = float(p("start_timeout").value)
        clock = str(p("publish_clock").value).lower()
        # the clock master starts the run (barrier, lockstep/start): the command node, or
        # the node told publish_clock:=true; /clock itself only unless publish_clock:=false
        # (a second rig on the domain still needs its start)
        has_command = any(c.kind == "command" for c in self.plan.local)
        self.is_clock_master = has_command if clock in ("auto", "false", "0", "no") else (
            clock in ("true", "1", "yes"))
        self.publishes_clock = self.is_clock_master and clock not in ("false", "0", "no")
        self.publish_raw = bool(p("publish_raw").value)
        self.publish_hosted = bool(p("publish_hosted").value)
        self.clock_every = max(1, int(p("clock_every").value))
        self.wait_for_nodes = split_list(str(p("wait_for_nodes").value))
        batch = int(p("sink_batch").value)
        self.sink_batch = batch if batch > 0 else (1 if self.realtime else 10)
        self.recorder = str(p("recorder").value)
        self.record_window = max(1, int(p("record_window").value))
        self._make_io()
        self.fast: NodeLoop | None = None
        self.rbuf: np.ndarray | None = None
        why = why_not(self.plan) if bool(p("compiled").value) else "parameter compiled:=false"
        # real time: a node of pure sources (the command profile: no inputs, so it knows
        # its future) sends each block half a step before the block's first step begins
        # (start + (k0 - 1/2) h; not at k0 h, when every other node wakes to publish)
        # instead of step by step when each is due: its consumer never waits for it, and
        # gets one message per block; /clock still goes out on time (blocks of clock_every)
        self.ahead = (self.realtime and why is None and int(p("lookahead").value) <= 0
                      and all(is_pure_source(self.rig, c.name) for c in self.plan.local))
        if self.ahead:
            self.block = lookahead(self.plan, self.window)
            if self.publishes_clock:
                self.block = min(self.block, self.clock_every)
                while self.clock_every % self.block:  # each block starts on a /clock step
                    self.block -= 1
        with killable():  # a compile on a cold cache: a stop ends the process at once
            if why is None:
                self._make_fast()
            else:  # (the compiled blocks step no component's own kernels: nothing to load)
                self._warm_up(cfg)
        self.get_logger().info(
            f"stepping {', '.join(c.name for c in self.plan.local)}: {self.n_steps} steps of "
            f"{self.h * 1e3:g} ms, {'real time' if self.realtime else 'as fast as possible'}, "
            f"waiting once per {self.block} step(s) (lookahead), "
            + ("in compiled blocks (sim.node_loop)" if self.fast is not None else
               f"by the Python components ({why})")
            + (f", recorded by {self.recorder}" if self.recorder else ""))

    def _warm_up(self, cfg: Any) -> None:
        """Step a throw-away copy of our components once, so that compiled kernels (numba)
        are loaded before the run and the first real step is not seconds late."""
        spare = build_rig(cfg)
        for comp in self.plan.local:
            twin = spare.components[comp.name]
            for key, values in comp.input_samples.items():
                twin.input_samples[key] = np.full(10, self.rig.initial_pressure)
                del values
            twin.step(0.0, self.rig.exchange_step)
        for con in spare.connections[:1]:  # the line kernels (physics.line)
            st, par = con.line.state(0.0, 0.0)
            line_push(st, par, 0, 0.0, 0.0, 0.0, 0.0, con.line.zs)
            line_arrive(st, par, 0)
            half_push(st, par, 0, 0, 0.0)
            half_arrive(st, par, 0, 0)

    # -- set-up -------------------------------------------------------------------------------
    def _make_io(self) -> None:
        plan, rig = self.plan, self.rig
        self.ws = RawWaitSet(self)
        # remote ports messages we read
        self.remote = sorted(plan.ports_offsets)
        self.r_index = {c: i for i, c in enumerate(self.remote)}
        self.r_sink = [is_pure_sink(rig, c) for c in self.remote]
        # a component we only wait on (a window, no data read): its step topic, sent every
        # few steps, instead of every block (each reader of a block costs its publisher)
        # (a pure sink's is always one: no data is read from it)
        self.r_step = [plan.ports_offsets[c] <= -self.window for c in self.remote]
        self.r_topic = [progress_topic(rig, c) if step else block_topic(c)
                        for c, step in zip(self.remote, self.r_step, strict=True)]
        self.r_codec = [None if step else BlockCodec(columns_of(rig.components[c]))
                        for c, step in zip(self.remote, self.r_step, strict=True)]
        self.r_sub = [self.ws.add(Clock, t, qos.PROGRESS) if step
                      else self.ws.add(Float64MultiArray, t, qos.EXCHANGE)
                      for t, step in zip(self.r_topic, self.r_step, strict=True)]
        self.r_store: list[dict[int, tuple]] = [{} for _ in self.remote]
        self.latest = [0 for _ in self.remote]
        self.needs = [(self.r_index[c], off) for c, off in plan.ports_offsets.items()]
        self.seen_publisher: dict[str, str] = {}  # topic -> node that published it
        # what each remote port / scalar reads out of those messages
        # lines (physics.line): a remote end's direction towards us is stepped here, from
        # the far port's (e, f); a line inside the node is stepped whole, as sim.runner does
        line_of = {id(rig.port(end)): con for con in rig.connections for end in (con.a, con.b)}
        self.in_ports = []
        for rp in plan.remote_ports:
            ri = self.r_index[rp.remote_component]
            cols = self.r_codec[ri].columns
            ie, jf = cols.index(f"{rp.remote_port}.e"), cols.index(f"{rp.remote_port}.f")
            line = line_of[id(rp.local)].line
            far = rig.port((rp.remote_component, rp.remote_port))
            st = line.half_state(far.e - line.zs * far.f)
            self.in_ports.append((rp.local, ri, ie, jf, line.zs, rp.delay, st,
                                  line.half_params()))
        self.in_lines = inner_lines(plan)
        self.in_scalars = []
        for rs in plan.remote_scalars:
            ri = self.r_index[rs.src_component]
            idx = self.r_codec[ri].columns.index(rs.src_output)
            self.in_scalars.append((rs.dst, rs.dst_key, ri, idx, rs.initial))
        # remote sample streams
        self.s_sources = list(plan.sample_sources)
        self.s_sub = [self.ws.add(Float64MultiArray, topics.samples_topic(c, s), qos.EXCHANGE)
                      for c, s in self.s_sources]
        self.s_codec = [cdr.SampleBatchCodec(sig) for _, sig in self.s_sources]
        self.s_store: list[dict[int, np.ndarray]] = [{} for _ in self.s_sources]
        self.s_latest = [0 for _ in self.s_sources]
        self.in_samples = [(rs.dst, rs.dst_key, self.s_sources.index((rs.src_component,
                                                                       rs.src_signal)))
                           for rs in plan.remote_samples]
        # the master's start (both modes: in real time it paces, in any mode it says that
        # every node was ready, so a silent neighbour is stalled, not starting up)
        self.start_sub = (self.ws.add(Float64, topics.LOCKSTEP_START, qos.EXCHANGE)
                          if not self.is_clock_master else None)
        self.started = False
        # publishers
        self.out_ports = []
        self.quiet_blocks: set[int] = set()  # block publishers no lockstep node reads
        self.blocks_observed = False  # has any of them a subscriber
        self.step_pubs: list[Any] = []  # <component>/step of each of out_ports
        self.step_sent = 0  # the step last sent on them
        local_names = {c.name for c in plan.local}
        for i, comp in enumerate(plan.local):
            if is_pure_sink(rig, comp.name):
                self.step_pubs.append(self.create_publisher(
                    Clock, topics.step_topic(comp.name), qos.PROGRESS))
                continue
            hosted = i > 0 and not read_remotely(rig, comp.name, local_names)
            if hosted and not self.publish_hosted:
                # a hosted component (the tank) nobody else reads: no ports, no blocks; its
                # step topic still when a remote node waits on it (a group's cylinder and
                # the transducer node it feeds)
                if waited_on_remotely(rig, comp.name, local_names):
                    self.step_pubs.append(self.create_publisher(
                        Clock, topics.step_topic(comp.name), qos.PROGRESS))
                continue
            names = port_names(comp)
            ports = [comp.ports[n] for n in names if n in comp.ports]
            codec = cdr.JointStateCodec(names, comp.name)
            pub = self.create_publisher(JointState, topics.ports_topic(comp.name), qos.EXCHANGE)
            bpub = self.create_publisher(Float64MultiArray, block_topic(comp.name),
                                         qos.EXCHANGE)
            self.out_ports.append((comp, ports, len(comp.outputs), codec, pub,
                                   BlockCodec(columns_of(comp)), bpub, []))
            if hosted or not block_read_remotely(rig, comp.name, local_names):
                # no node of the graph reads its blocks (a group's pump, whose lines are
                # inside it): sent only while an observer subscribes
                self.quiet_blocks.add(id(bpub))
            self.step_pubs.append(self.create_publisher(Clock, topics.step_topic(comp.name),
                                                        qos.PROGRESS))
        self.out_samples = []
        for cname, sig in plan.sample_outputs:
            comp = rig.components[cname]
            pub = self.create_publisher(Float64MultiArray, topics.samples_topic(cname, sig),
                                        qos.EXCHANGE)
            self.out_samples.append((comp, sig, comp.sample_rate[sig],
                                     cdr.SampleBatchCodec(sig), [], pub))
        self.out_scalars = []
        for cname, out, dst, dkey in plan.scalar_outputs:
            pub = self.create_publisher(Float64, f"{dst}/{dkey}", qos.SENSOR_PUBLISH)
            self.out_scalars.append((rig.components[cname].outputs, out, pub))
        self.out_pressure = []
        for comp in plan.local:
            if comp.kind != "sensor" or "out" not in comp.sample_rate:
                continue
            src = next((f"{s.src[0]}.{s.src[1]}" for s in rig.signals
                        if s.dst[0] == comp.name), comp.name)
            noise = float(getattr(getattr(comp, "p", None), "noise_std", 0.0))
            pub = self.create_publisher(FluidPressure, topics.pressure_topic(comp.name),
                                        qos.SENSOR_PUBLISH)
            raw = None
            if self.publish_raw and "raw" in comp.sample_rate:
                raw = (self.create_publisher(Float64MultiArray,
                                             topics.samples_topic(comp.name, "raw"),
                                             qos.EXCHANGE), cdr.SampleBatchCodec("raw"),
                       comp.sample_rate["raw"])
            self.out_pressure.append([comp, src, noise * noise, comp.sample_rate["out"], 0,
                                      pub, raw])
        self.clock_pub = (self.create_publisher(Clock, topics.CLOCK, qos.CLOCK)
                          if self.publishes_clock else None)
        self.start_pub = (self.create_publisher(Float64, topics.LOCKSTEP_START, qos.EXCHANGE)
                          if self.is_clock_master else None)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                              qos.DIAGNOSTICS)
        self.stream_pubs = ([e[4] for e in self.out_ports] + [e[-1] for e in self.out_samples]
                            + [e[-1] for e in self.out_scalars]
                            + [e[5] for e in self.out_pressure]
                            + [e[6][0] for e in self.out_pressure if e[6] is not None]
                            + ([self.clock_pub] if self.clock_pub is not None else []))
        self.rec_sub = (self.ws.add(Clock, topics.RECORDER_PROGRESS, qos.PROGRESS)
                        if self.recorder else None)
        self.rec_step = 0
        self.recorder_wait_s = 0.0  # time held back by the recorder (back-pressure)
        self.observed = self.pressure_observed = True  # until run() checks
        self._next_observed = 0.0

    def _make_fast(self) -> None:
        """The compiled block stepper (``sim.node_loop``) over this node's components, the
        remote rows kept in its ring ``rbuf``; loaded (or compiled) here, before ready."""
        widths = [codec.width if codec is not None else 1 for codec in self.r_codec]
        n_max = max([e[5] for e in self.in_ports], default=1)
        ring = ring_size(n_max, self.window, self.block)
        ports = [(port, ri, ie, jf, n, st, par, zs)
                 for port, ri, ie, jf, zs, n, st, par in self.in_ports]
        fast = NodeLoop(self.plan, self.h, self.n_steps, self.block, widths, ring, ports,
                        self.in_lines)
        fast.set_remote_scalar_columns([(ri, idx) for _, _, ri, idx, _ in self.in_scalars])
        node_loop.compile_notice = lambda: self.get_logger().info(
            "compiling the node's block stepper (sim.node_loop; the disk cache is cold: the "
            "first start after an install or a change of the physics, about a minute, more "
            "with several nodes compiling at once; rig_launch compiles it once before it "
            "starts the nodes)")
        fast.warm_up()
        node_loop.compile_notice = None
        # the per-step scalar topics read the source's column of its rows
        self._scalar_source, self._scalar_col = {}, {}
        for outputs, key, _ in self.out_scalars:
            comp = next(c for c in self.plan.local if c.outputs is outputs)
            self._scalar_source[id(outputs)] = comp.name
            self._scalar_col[(id(outputs), key)] = columns_of(comp).index(key)
        self.k_now = 0
        self.fast, self.rbuf, self.ring = fast, fast.rbuf, ring
        self.ring_margin = ring - n_max - 2  # a row this far ahead would overwrite one in use

    # -- taking messages ------------------------------------------------------------------
    def _take_ports(self, ri: int) -> bool:
        data = self.ws.take(self.r_sub[ri])
        if data is None:
            return False
        if self.r_step[ri]:
            j = cdr.decode_clock(data) // self.h_ns
        elif self.rbuf is not None:
            j0, rows = self.r_codec[ri].decode_array(data)
            steps = rows.shape[0]
            j = j0 + steps - 1
            if j - self.k_now >= self.ring_margin:
                raise GraphError(f"node {self.me}: {self.remote[ri]} sent step {j}, "
                                 f"{j - self.k_now} steps ahead of step {self.k_now + 1}: "
                                 f"more than the {self.ring}-row ring holds (is another "
                                 f"graph running on ROS_DOMAIN_ID "
                                 f"{os.environ.get('ROS_DOMAIN_ID', '0')}? within one graph a "
                                 "neighbour stays within its lookahead)")
            s0 = j0 % self.ring
            if s0 + steps <= self.ring:
                self.rbuf[ri, s0:s0 + steps, :rows.shape[1]] = rows
            else:
                self.rbuf[ri, np.arange(j0, j0 + steps) % self.ring, :rows.shape[1]] = rows
        else:
            j0, steps, values = self.r_codec[ri].decode(data)
            m = self.r_codec[ri].width
            store = self.r_store[ri]
            for i in range(steps):
                store[j0 + i] = values[i * m:(i + 1) * m]
            j = j0 + steps - 1
        if j > self.latest[ri]:
            self.latest[ri] = j
        return True

    def _take_samples(self, si: int) -> bool:
        data = self.ws.take(self.s_sub[si])
        if data is None:
            return False
        t_start, rate, values = self.s_codec[si].decode_array(data)
        j = round(t_start / self.h) + 1
        steps = max(1, round(len(values) / (rate * self.h)))  # a block of steps
        store = self.s_store[si]
        if steps == 1:
            store[j] = values
        else:
            per = len(values) // steps
            for i in range(steps):
                store[j + i] = values[i * per:(i + 1) * per]
            j += steps - 1
        if j > self.s_latest[si]:
            self.s_latest[si] = j
        return True

    def _drain(self) -> None:
        for ri in range(len(self.r_sub)):
            while self._take_ports(ri):
                pass
        for si in range(len(self.s_sub)):
            while self._take_samples(si):
                pass

    def _wait_inputs(self, k: int) -> None:
        """Take, from each input in turn, until loop ``k`` has what it needs.

        Only the subscription being waited on is in the wait set, so messages left queued on
        the others (a producer that runs ahead) do not wake the wait.
        """
        for ri, off in self.needs:
            need = k + off
            if self.latest[ri] >= need:
                continue
            start = 0.0
            while self.latest[ri] < need:
                if self._take_ports(ri):
                    continue
                if not start:
                    start = time.monotonic()
                    if not self.r_step[ri] and self._sleep_till_due(need):
                        continue
                self.ws.wait_one(self.r_sub[ri], POLL_S)
                self._after_wait(start, self.remote[ri], self.r_topic[ri], need, k)
        for si, (c, sig) in enumerate(self.s_sources):
            start = 0.0
            while self.s_latest[si] < k + 1:
                if self._take_samples(si):
                    continue
                if not start:
                    start = time.monotonic()
                    # (its producer sends them as soon as computed, about half a step
                    # before they are due: _run_fast)
                    if self._sleep_till_due(k + 1, ahead=0.5):
                        continue
                self.ws.wait_one(self.s_sub[si], POLL_S)
                self._after_wait(start, c, topics.samples_topic(c, sig), k + 1, k)

    def _sleep_till_due(self, j: int, ahead: float = 0.0) -> bool:
        """Real time, ``input_delay`` > 0: sleep until step ``j``'s target (``ahead`` steps
        before it, for an input sent early) plus the delay, when that is less than a step
        away; True if it slept (take again, then wait).
        A message due now is on its way: its producer woke at the same target, and a
        wait-set wake-up per message costs more than one sleep (and every node waking at
        once on 2 cores holds the producers back)."""
        if not self.input_delay_s or not self.started:
            return False
        delay = self.t0 + (j - ahead) * self.h + self.input_delay_s - time.time()
        if 0.0 < delay < self.h:
            time.sleep(delay)
            return True
        return False

    def _after_wait(self, start: float, comp: str, topic: str, j: int, k: int) -> None:
        if Stop.requested:
            raise Interrupted
        waited = time.monotonic() - start
        if waited > POLL_S * 0.9:
            self._check_alive((comp, topic, j), k, waited)

    def _check_alive(self, missing: tuple[str, str, int], k: int, waited: float) -> None:
        comp, topic, j = missing
        ri = self.r_index.get(comp)
        if self.count_publishers(topic) == 0 and topic in self.seen_publisher:
            self._drain()  # it may have sent its last steps and left
            if ri is not None and self.latest[ri] >= j:
                return
        pubs = self.count_publishers(topic)
        if pubs and topic not in self.seen_publisher:
            names = publisher_nodes(self, topic)
            self.seen_publisher[topic] = names[0] if names else "?"
        node = self.seen_publisher.get(topic, "")
        who = comp + (f" (node {node})" if node and node != "?" else "")
        got_any = ri is not None and self.latest[ri] > 0
        if pubs == 0 and (topic in self.seen_publisher or got_any):
            raise GraphError(f"node {self.me}: {who} is gone: no publisher left on "
                             f"{self.resolve_topic_name(topic)}; waiting for its step {j} "
                             f"(at step {k + 1} of {self.n_steps})")
        # step_timeout once the run has started (every node was ready then); before, the
        # neighbour may be waiting for the start itself: start_timeout
        if not self.started and self.start_sub is not None and self.ws.take(self.start_sub):
            self.started = True
        got_any = got_any or any(self.s_latest[si] > 0 for si, (c, _) in
                                 enumerate(self.s_sources) if c == comp)
        limit = self.step_timeout if self.started else self.start_timeout
        if waited > limit:
            state = ("has no publisher" if pubs == 0 else
                     "sent nothing (stalled, or killed without leaving the graph)")
            raise GraphError(f"node {self.me}: {who} {state} on "
                             f"{self.resolve_topic_name(topic)} for {waited:.1f} s; waiting "
                             f"for its step {j} (at step {k + 1} of {self.n_steps})")

    # -- the recorder ------------------------------------------------------------------------
    def _wait_recorder_matched(self) -> None:
        """Before step 1: every stream this node publishes is matched by the recorder (so
        the volatile ones lose nothing at the start either)."""
        ns = self.get_namespace().rstrip("/")
        want = self.recorder if self.recorder.startswith("/") else f"{ns}/{self.recorder}"

        def unmatched() -> list[str]:
            out = []
            for pub in self.stream_pubs:
                subs = self.get_subscriptions_info_by_topic(pub.topic_name)
                names = {f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in subs}
                if want not in names or pub.get_subscription_count() < len(subs):
                    out.append(pub.topic_name)
            return out

        wait_until(lambda: not unmatched(), self.start_timeout,
                   f"the recorder {want} to subscribe to {', '.join(unmatched())}", self.me)

    def _wait_recorder(self, k: int) -> None:
        """Back-pressure: stay within ``record_window`` steps of the recorder's progress."""
        assert self.rec_sub is not None
        start = time.monotonic()
        try:
            self._wait_recorder_from(k, start)
        finally:
            self.recorder_wait_s += time.monotonic() - start

    def _wait_recorder_from(self, k: int, start: float) -> None:
        assert self.rec_sub is not None
        while k - self.rec_step > self.record_window:
            data = self.ws.take(self.rec_sub)
            if data is not None:
                self.rec_step = max(self.rec_step, cdr.decode_clock(data) // self.h_ns)
                continue
            if Stop.requested:
                raise Interrupted
            waited = time.monotonic() - start
            if waited > self.step_timeout:
                gone = self.count_publishers(topics.RECORDER_PROGRESS) == 0
                raise GraphError(f"node {self.me}: the recorder {self.recorder} "
                                 f"{'is gone' if gone else 'holds no new step'} for "
                                 f"{waited:.1f} s; it has step {self.rec_step}, this node is "
                                 f"at step {k + 1} of {self.n_steps}")
            self.ws.wait_one(self.rec_sub, POLL_S)

    def _wait_inputs_discovered(self) -> None:
        """Before this node says it is ready: a publisher is seen on every topic it reads.
        The master's barrier sees each node's ready publisher, not the pairs between the
        nodes; on a busy machine the discovery between two of them (a cylinder and its
        transducer) took over 5 s, both waited for each other's first step and the step
        timeout ended the run."""
        # (a pure sink's progress is left out: a real sensor driver in its place may start
        # after the graph)
        inputs = [t for t, sink in zip(self.r_topic, self.r_sink, strict=True) if not sink]
        inputs += [topics.samples_topic(c, sig) for c, sig in self.s_sources]

        def missing() -> list[str]:
            return [t for t in inputs if self.count_publishers(t) == 0]

        start = time.monotonic()
        notice = start + WAIT_NOTICE_S
        while gone := missing():
            if Stop.requested:
                raise Interrupted
            now = time.monotonic()
            if now > start + self.start_timeout:
                raise GraphError(f"node {self.me}: timed out after {self.start_timeout:g} s "
                                 f"waiting for a publisher on {', '.join(gone)} (its "
                                 f"neighbours not started; at step 1 of {self.n_steps})")
            if now > notice:
                notice = self._say_waiting(start, now, f"a publisher on {', '.join(gone)}")
            time.sleep(0.05)

    def _say_waiting(self, start: float, now: float, what: str) -> float:
        """Log that this node still waits for ``what`` at start (a node started alone, or
        beside a neighbour still loading or compiling its model); returns the next notice's
        time."""
        self.get_logger().info(
            f"waiting {now - start:.0f} s for {what}: start the rig's other nodes (rig_params "
            f"CONFIG lists them) or run the whole graph (run_rig.sh CONFIG); gives up after "
            f"{self.start_timeout:g} s (-p start_timeout:=...)")
        return now + 3.0 * (now - start)

    # -- start -------------------------------------------------------------------------------
    def _barrier(self) -> float:
        """The clock master waits until every lockstep component publishes; returns t0."""
        start = time.monotonic()
        deadline, notice = start + self.start_timeout, start + WAIT_NOTICE_S
        ready_topic = self.resolve_topic_name(topics.LOCKSTEP_READY)
        while True:
            # a node is ready once it has built its rig, compiled, made its publishers and
            # been matched by the recorder: then it makes its lockstep/ready publisher
            ready = {f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                     for i in self.get_publishers_info_by_topic(ready_topic)}
            ns = self.get_namespace().rstrip("/")
            missing = [n for n in self.wait_for_nodes
                       if (n if n.startswith("/") else f"{ns}/{n}") not in ready]
            missing += [t for t in self.r_topic if self.count_publishers(t) == 0]
            if not missing:
                break
            if Stop.requested:
                raise Interrupted
            now = time.monotonic()
            if now > deadline:
                raise GraphError(f"node {self.me}: timed out after {self.start_timeout:g} s "
                                 f"waiting for {', '.join(missing)} to start")
            if now > notice:
                notice = self._say_waiting(start, now, f"{', '.join(missing)} to start")
            time.sleep(0.05)
        # let the late joiners' subscriptions match (transient local covers the rest)
        time.sleep(0.3)
        t0 = time.time() + 0.2
        if self.start_pub is not None:
            self.start_pub.publish(cdr.float64_cdr(t0))
        self.started = True
        self.get_logger().info(f"every node ready ({', '.join(self.wait_for_nodes) or 'none '
                               'named'}): the run starts")
        return t0

    def _wait_start(self) -> float:
        assert self.start_sub is not None
        deadline = time.monotonic() + self.start_timeout
        while True:
            data = self.ws.take(self.start_sub)
            if data is not None:
                self.started = True
                return cdr.decode_float64(data)
            if Stop.requested:
                raise Interrupted
            if time.monotonic() > deadline:
                raise GraphError(f"node {self.me}: no {topics.LOCKSTEP_START} from the clock "
                                 f"master within {self.start_timeout:g} s (real-time mode)")
            self.ws.wait_one(self.start_sub, POLL_S)

    # -- the loop ------------------------------------------------------------------------------
    def _is_batchable_sink(self) -> bool:
        """A lone deferrable sink (the transducer) fed only by remote sample streams."""
        local = self.plan.local
        return (self.sink_batch >= 1 and len(local) == 1 and local[0].deferrable
                and not self.out_ports and not self.out_samples and not self.in_ports
                and not self.in_scalars and not self.is_clock_master and bool(self.in_samples))

    def _run_sink(self, t0: float, lags: np.ndarray | None, wall0: float) -> None:
        """Step a chunk-invariant sink once per block of ``sink_batch`` exchange steps.

        The transducer gives the same numbers fed step by step or in blocks (its docstring;
        ``sim.runner`` feeds it the whole run at once), so the node gathers its input
        batches and steps it per block: its per-call overhead is paid once per block. The
        FluidPressure stamps are the samples' own times either way; in real time the block is
        1 step (no added lag) unless set otherwise.
        """
        comp = self.plan.local[0]
        h, b = self.h, self.sink_batch
        chunks: list[list[np.ndarray]] = [[] for _ in self.in_samples]
        first = 0
        last_diag = time.monotonic()
        for k in range(self.n_steps):
            if Stop.requested:
                raise Interrupted
            self._wait_inputs(k)
            if self.rec_sub is not None and k - self.rec_step > self.record_window:
                self._wait_recorder(k)
            for i, (_, _, si) in enumerate(self.in_samples):
                chunks[i].append(self.s_store[si].pop(k + 1))
            if k + 1 - first < b and k + 1 < self.n_steps:
                continue
            for i, (dst, key, _) in enumerate(self.in_samples):
                part = chunks[i]
                dst[key] = part[0] if len(part) == 1 else np.concatenate(part)
                part.clear()
            comp.step(first * h, (k + 1 - first) * h)
            if self.realtime:
                delay = t0 + (k + 1) * h - time.time()
                if delay > 0:
                    time.sleep(delay)
            self._publish(first, first * h, (k + 1) * self.h_ns)
            self._publish_step(k + 1)
            if time.monotonic() >= self._next_observed:  # an observer joining late
                self._next_observed = time.monotonic() + 0.02
                self._check_observed()
            if lags is not None:
                self._lags(lags, first, k + 1, t0)
            first = k + 1
            if time.monotonic() - last_diag > 0.5:
                last_diag = time.monotonic()
                self._diagnostics(first, time.perf_counter() - wall0, lags, final=False)

    def _run_fast(self, t0: float, lags: np.ndarray | None, wall0: float) -> None:
        """The loop in compiled blocks (``sim.node_loop``): per block of ``lookahead`` steps,
        wait for what the block needs, step it in one call, publish its rows; the per-step
        topics (JointState and scalars to an observer, ``/clock``) from the same rows."""
        fast, h, n = self.fast, self.h, self.n_steps
        assert fast is not None
        realtime, block = self.realtime, self.block
        row_comps = [e[0] for e in self.out_ports]
        row_comps += [self.plan.rig.components[self._scalar_source[id(o)]]
                      for o, _, _ in self.out_scalars]
        row_comps = list({c.name: c for c in row_comps}.values())
        orow = fast.orow  # fast.rows(c, k0, k1) without the call
        row_slots = [(c.name, fast.row_index[c.name], int(fast.ow[fast.row_index[c.name]]))
                     for c in row_comps]
        last_diag = time.monotonic()
        pending = 0  # steps of samples not yet sent
        for k0 in range(0, n, block):
            if Stop.requested:
                raise Interrupted
            k1 = min(n, k0 + block)
            self.k_now = k0
            self._wait_inputs(k1 - 1)
            if self.rec_sub is not None and k1 - 1 - self.rec_step > self.record_window:
                self._wait_recorder(k1 - 1)
            fast.step(k0, k1)
            fast.step_sinks(k0, k1)
            nb = k1 - k0
            rows = {name: orow[o, :nb, :w] for name, o, w in row_slots}
            if realtime:
                # a sink's samples of this block are its input for the same interval: sent
                # as soon as they are computed, so that the sink can publish its own steps
                # when they are due instead of one DDS hop after (the sensor's lag)
                pending = self._send_samples_fast(k0, k1, pending, early=True)
                delay = t0 + (max(0.0, k0 - 0.5) if self.ahead else k1) * h - time.time()
                if delay > 0:
                    time.sleep(delay)
            self._publish_fast(k0, k1, rows)
            if not realtime:
                pending = self._send_samples_fast(k0, k1, pending, early=False)
            if lags is not None:
                self._lags(lags, k0, k1, t0)
            now = time.monotonic()
            if now - last_diag > 0.5:
                last_diag = now
                self._diagnostics(k1, time.perf_counter() - wall0, lags, final=False)
        if self.ahead and self.clock_pub is not None and n % self.clock_every == 0:
            delay = t0 + n * h - time.time()  # the last /clock, when its step is due
            if delay > 0:
                time.sleep(delay)
            self.clock_pub.publish(cdr.clock_cdr(n * self.h_ns))

    def _send_samples_fast(self, k0: int, k1: int, pending: int, early: bool) -> int:
        """Steps ``k0+1 .. k1`` of the sample streams (a remote sink's input) into their
        batches, sent once ``sample_block`` steps are pending (every block when ``early``,
        in real time); returns the steps still pending."""
        if not self.out_samples:
            return 0
        fast, h = self.fast, self.h
        assert fast is not None
        for comp, sig, _, _, chunks, _ in self.out_samples:
            chunks.append(fast.samples(comp, sig, k0, k1))
        pending += k1 - k0
        if early or pending >= self.sample_block or k1 == self.n_steps:
            for _, _, rate, codec, chunks, pub in self.out_samples:
                values = chunks[0] if len(chunks) == 1 else np.concatenate(chunks)
                pub.publish(codec.encode_array((k1 - pending) * h, rate, values))
                chunks.clear()
            pending = 0
        return pending

    def _lags(self, lags: np.ndarray, k0: int, k1: int, t0: float) -> None:
        """Steps ``k0+1 .. k1`` published now: their lags behind ``t0 + j h``, and the
        overruns among them (one step: scalars, no array arithmetic). A block sent ahead
        (``ahead``) is due half a step before its first step begins: each of its steps gets
        that lag."""
        now = time.time()
        if self.ahead:
            lag = now - (t0 + max(0.0, k0 - 0.5) * self.h)
            lags[k0:k1] = lag
            if lag > self.overrun_s:
                self._overrun(k0 + 1, lag, k1 - k0)
            return
        if k1 - k0 == 1:
            lag = lags[k0] = now - (t0 + k1 * self.h)
            if lag > self.overrun_s:
                self._overrun(k1, lag, 1)
            return
        done = lags[k0:k1] = now - (t0 + np.arange(k0 + 1, k1 + 1) * self.h)
        late = int(np.count_nonzero(done > self.overrun_s))
        if late:
            worst = int(np.argmax(done))
            self._overrun(k0 + worst + 1, float(done[worst]), late)

    def _publish_fast(self, k0: int, k1: int, rows: dict[str, np.ndarray]) -> None:
        """Steps ``k0+1 .. k1`` of the compiled loop: the block messages, and per step to
        whoever listens (``_publish``'s topics)."""
        observed = self.observed
        if observed or self.clock_pub is not None:
            for b, k in enumerate(range(k0, k1)):
                stamp = (k + 1) * self.h_ns
                if observed:
                    for comp, ports, n_out, codec, pub, _, _, _ in self.out_ports:
                        row = rows[comp.name][b].tolist()
                        np_ = len(ports)
                        pub.publish(codec.encode(stamp, [NAN] * np_ + row[2 * np_:],
                                                 row[1:2 * np_:2] + [NAN] * n_out,
                                                 row[0:2 * np_:2] + [NAN] * n_out))
                    for outputs, key, pub in self.out_scalars:
                        comp = self._scalar_source[id(outputs)]
                        col = self._scalar_col[(id(outputs), key)]
                        pub.publish(cdr.float64_cdr(float(rows[comp][b, col])))
                if (self.clock_pub is not None and (k + 1) % self.clock_every == 0
                        and not self.ahead):
                    self.clock_pub.publish(cdr.clock_cdr(stamp))
        if self.ahead and self.clock_pub is not None and k0 and k0 % self.clock_every == 0:
            self.clock_pub.publish(cdr.clock_cdr(k0 * self.h_ns))  # half a step early
        for comp, *_, bcodec, bpub, _ in self.out_ports:
            if self.blocks_observed or id(bpub) not in self.quiet_blocks:
                bpub.publish(bcodec.encode_array(k0 + 1, self.h, rows[comp.name]))
        self._publish_step(k1)
        if self.out_pressure:
            self._publish_pressure(k0 * self.h)
        now = time.monotonic()
        if now >= self._next_observed:  # an observer that joins late misses <= 20 ms
            self._next_observed = now + 0.02
            self._check_observed()

    def run(self) -> dict[str, Any]:
        """The run, with Python's cyclic garbage collector held off (the loop makes no
        cycles; a collection in the middle of a real-time step is a late step)."""
        gc.collect()
        gc.freeze()
        was = gc.isenabled()
        gc.disable()
        policy = self._set_priority()
        if self.realtime and policy is None:
            set_timer_slack(1000)
        try:
            return self._run()
        finally:
            if policy is not None:
                for tid in os.listdir("/proc/self/task"):
                    try:
                        os.sched_setscheduler(int(tid), *policy)
                    except OSError:
                        pass
            if was:
                gc.enable()
            gc.unfreeze()

    def _set_priority(self) -> tuple[int, os.sched_param] | None:
        """``rt_priority`` > 0: the process's threads (the step loop and the DDS threads
        that deliver its messages) under SCHED_FIFO at that priority; returns the policy to
        restore, None when unchanged (refused: logged)."""
        if self.rt_priority <= 0:
            return None
        old = (os.sched_getscheduler(0), os.sched_getparam(0))
        prio = min(self.rt_priority, os.sched_get_priority_max(os.SCHED_FIFO))
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            for tid in os.listdir("/proc/self/task"):
                try:
                    os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(prio))
                except OSError:
                    pass  # a thread that ended meanwhile
        except OSError as exc:
            self.get_logger().warning(f"rt_priority {prio}: SCHED_FIFO refused ({exc}); "
                                      "the normal scheduler")
            return None
        self.get_logger().info(f"step loop under SCHED_FIFO priority {prio}")
        return old

    def _run(self) -> dict[str, Any]:
        plan, h, h_ns = self.plan, self.h, self.h_ns
        t0 = 0.0
        if self.recorder:
            self._wait_recorder_matched()
        self._wait_inputs_discovered()
        self.ready_pub = self.create_publisher(Float64, topics.LOCKSTEP_READY, qos.EXCHANGE)
        if self.is_clock_master:
            t0 = self._barrier()
        elif self.realtime:
            t0 = self._wait_start()
        lags = np.zeros(self.n_steps) if self.realtime else None
        self.t0 = t0
        self._check_observed()
        local = plan.local
        steppers = [c.step for c in local]
        in_ports, in_scalars, in_samples = self.in_ports, self.in_scalars, self.in_samples
        r_store, s_store = self.r_store, self.s_store
        in_lines, internal_signals = self.in_lines, plan.internal_signals
        sample_feeds = [[(s.src, s.src_key, s.dst, s.dst_key) for s in internal_signals
                         if s.samples and s.dst is c.input_samples] for c in local]
        scalar_internal = [s for s in internal_signals if not s.samples]
        realtime = self.realtime
        wall0 = time.perf_counter()
        self.t_start = time.time()
        cpu0 = time.process_time()
        last_diag = time.monotonic()
        block, sblock, last = self.block, self.sample_block, self.n_steps - 1
        if self.fast is not None:
            self._run_fast(t0, lags, wall0)
        for k in range(0 if (self._is_batchable_sink() or self.fast is not None)
                       else self.n_steps):
            if Stop.requested:
                raise Interrupted
            if k % block == 0:  # what the whole block needs (plan.lookahead)
                self._wait_inputs(min(k + block - 1, last))
            if self.rec_sub is not None and k - self.rec_step > self.record_window:
                self._wait_recorder(k)
            t = k * h
            # inputs, by the runner's rules
            for port, ri, ie, jf, zs, n, lst, lpar in in_ports:
                j = k - n + 1  # the far end's step j = end of its loop k - n
                if j >= 1:
                    row = r_store[ri][j]
                    half_push(lst, lpar, 0, k - n, row[ie] - zs * row[jf])
                port.c = half_arrive(lst, lpar, 0, k)
            for dst, key, ri, idx, init in in_scalars:
                dst[key] = init if k == 0 else r_store[ri][k][idx]
            for dst, key, si in in_samples:
                dst[key] = s_store[si].pop(k + 1)
            for pa, pb, lst, lpar, _ in in_lines:
                pa.c, pb.c = line_arrive(lst, lpar, k)
            for s in scalar_internal:
                s.dst[s.dst_key] = s.src[s.src_key]
            for step, feeds in zip(steppers, sample_feeds, strict=True):
                for src, skey, dst, dkey in feeds:
                    dst[dkey] = src[skey]
                step(t, h)
            for pa, pb, lst, lpar, zs in in_lines:
                line_push(lst, lpar, k, pa.e, pa.f, pb.e, pb.f, zs)
            j = k + 1
            stamp = j * h_ns
            if realtime:
                # a sink's samples first, as soon as computed (``_run_fast``)
                self._collect_samples()
                if k % sblock == sblock - 1 or k == last:
                    self._publish_samples(k)
                target = t0 + j * h
                delay = target - time.time()
                if delay > 0:
                    time.sleep(delay)
            self._publish(k, t, stamp)
            if k % block == block - 1 or k == last:
                self._publish_block(k)
            if not realtime:
                self._collect_samples()
                if k % sblock == sblock - 1 or k == last:
                    self._publish_samples(k)
            if realtime:
                lag = lags[k] = time.time() - target
                if lag > self.overrun_s:
                    self._overrun(j, lag, 1)
            if k % 200 == 0:
                self._prune(k)
                now = time.monotonic()
                if now - last_diag > 0.5:
                    last_diag = now
                    self._diagnostics(j, time.perf_counter() - wall0, lags, final=False)
        if self._is_batchable_sink():
            self._run_sink(t0, lags, wall0)
        self._overrun_warning(final=True)
        wall = time.perf_counter() - wall0
        self.t_end = time.time()
        self.cpu_s = time.process_time() - cpu0
        self._diagnostics(self.n_steps, wall, lags, final=True)
        self._finish()
        return self._summary(wall, lags)

    def _publish(self, k: int, t: float, stamp: int) -> None:
        """Step ``k``: into the blocks, and per step to whoever listens (recorder, CLI)."""
        observed = self.observed
        for comp, ports, n_out, codec, pub, _, _, rows in self.out_ports:
            outs = list(comp.outputs.values())
            for p in ports:
                rows += (p.e, p.f)
            rows += outs
            if observed:
                pub.publish(codec.encode(stamp, [NAN] * len(ports) + outs,
                                         [p.f for p in ports] + [NAN] * n_out,
                                         [p.e for p in ports] + [NAN] * n_out))
        if self.clock_pub is not None and (k + 1) % self.clock_every == 0:
            self.clock_pub.publish(cdr.clock_cdr(stamp))
        if observed:
            for outputs, key, pub in self.out_scalars:
                pub.publish(cdr.float64_cdr(outputs[key]))
        self._publish_pressure(t)

    def _collect_samples(self) -> None:
        """The last step's samples of each stream a remote node reads, into its batch."""
        for comp, sig, _, _, chunks, _ in self.out_samples:
            chunks.append(comp.samples[sig])

    def _publish_pressure(self, t: float) -> None:
        """The transducers' output samples of the last step (or block) starting at ``t``:
        one FluidPressure each, stamped at its own time; the raw batch with publish_raw."""
        for entry in self.out_pressure:
            comp, frame, var, rate, count, pub, raw = entry
            if not self.pressure_observed:  # (the stamps count on)
                entry[4] = count + len(comp.samples["out"])
                continue
            for value in comp.samples["out"]:
                count += 1
                pub.publish(cdr.fluid_pressure_cdr(round(count * 1e9 / rate), float(value),
                                                   frame, var))
            entry[4] = count
            if raw is not None:
                rpub, rcodec, rrate = raw
                rpub.publish(rcodec.encode(t, rrate, comp.samples["raw"]))

    def _publish_block(self, k: int) -> None:
        """The block that ends with step ``k``: one message per component (its port
        variables and outputs, ``nodes.blocks``); then whether anyone listens to the
        per-step topics (checked once per block)."""
        for *_, bcodec, bpub, rows in self.out_ports:
            if not rows:
                continue
            if not self.blocks_observed and id(bpub) in self.quiet_blocks:
                rows.clear()
                continue
            steps = len(rows) // bcodec.width
            bpub.publish(bcodec.encode(k + 2 - steps, self.h, rows))
            rows.clear()
        self._publish_step(k + 1)
        now = time.monotonic()
        if now >= self._next_observed:  # an observer that joins late misses <= 20 ms
            self._next_observed = now + 0.02
            self._check_observed()

    def _publish_step(self, j: int) -> None:
        """``<component>/step`` = step ``j``, once ``STEP_EVERY`` steps have passed since
        the last, and at the last step."""
        if j - self.step_sent >= topics.STEP_EVERY or j == self.n_steps:
            stamp = cdr.clock_cdr(j * self.h_ns)
            for pub in self.step_pubs:
                pub.publish(stamp)
            self.step_sent = j

    def _publish_samples(self, k: int) -> None:
        """The sample batches of the steps up to ``k`` (one per stream)."""
        for _, _, rate, codec, chunks, pub in self.out_samples:
            if chunks:
                t = (k + 1 - len(chunks)) * self.h
                values = chunks[0] if len(chunks) == 1 else np.concatenate(chunks)
                pub.publish(codec.encode_array(t, rate, np.asarray(values, dtype=float)))
                chunks.clear()

    def _check_observed(self) -> None:
        self.observed = any(e[4].get_subscription_count() for e in self.out_ports) or any(
            e[2].get_subscription_count() for e in self.out_scalars)
        # the transducer's streams are volatile: a reader gets what is sent once it has
        # matched, so with none there is nothing to send (the graph itself reads them not)
        self.pressure_observed = any(
            e[5].get_subscription_count() or (e[6] is not None and
                                              e[6][0].get_subscription_count())
            for e in self.out_pressure)
        self.blocks_observed = any(e[6].get_subscription_count() for e in self.out_ports
                                   if id(e[6]) in self.quiet_blocks)

    def _prune(self, k: int) -> None:
        horizon = k - 2 * self.window - 10
        for store in self.r_store:
            for j in [j for j in store if j < horizon]:
                del store[j]

    # -- overruns (real time) ---------------------------------------------------------------
    def _overrun(self, j: int, lag: float, count: int) -> None:
        """``count`` steps (the worst of them ``j``, ``lag`` s late) missed their slot."""
        self.overruns += count
        self._over_window += count
        log = self._over_log
        if log[0] == 0 or lag > log[1]:
            log[1], log[2] = lag, j
        log[0] += count
        if time.monotonic() - log[3] >= 1.0:
            self._overrun_warning()

    def _overrun_warning(self, final: bool = False) -> None:
        """The overruns since the last warning, in one line (at most one a second)."""
        count, worst, j, _ = self._over_log
        if count:
            self.get_logger().warning(
                f"overrun: {count} step(s) published more than "
                f"{self.overrun_s * 1e3:.3g} ms after their wall-clock target (worst "
                f"{worst * 1e3:.3g} ms, step {j}, sim time {j * self.h:.4f} s); "
                f"{self.overruns} of {self.n_steps} steps in all"
                + (" at the end of the run" if final else ""))
        self._over_log = [0, 0.0, 0, time.monotonic()]

    def _stats(self, lags: np.ndarray | None, n: int, since: int = 0) -> dict[str, float]:
        if lags is None or n <= since:
            return {}
        done = lags[since:n] * 1e3
        return {"lag_p50_ms": float(np.percentile(done, 50)),
                "lag_p99_ms": float(np.percentile(done, 99)),
                "lag_max_ms": float(done.max())}

    def _diagnostics(self, j: int, wall: float, lags: np.ndarray | None, final: bool) -> None:
        """The lockstep status on ``diagnostics``: speed, and in real time the lag
        percentiles (since the last status while running; over the whole run at the end)
        and the overruns (WARN when there were any in the window, or at the end in all)."""
        stats: dict[str, Any] = {
            "step": j, "steps": self.n_steps, "sim_time_s": j * self.h,
            "real_time_factor": (j * self.h / wall) if wall > 0 else 0.0,
            "mode": "realtime" if self.realtime else "fast", "lookahead": self.block,
            **self._stats(lags, j, 0 if final else self._diag_step)}
        late = self.overruns if final else self._over_window
        if self.realtime:
            stats.update(overruns=self.overruns, overruns_window=self._over_window,
                         overrun_threshold_ms=self.overrun_s * 1e3)
        self._diag_step, self._over_window = j, 0
        message = "done" if final else "running"
        if late:
            message += (f": {self.overruns} overrun(s) in all" if final else
                        f": {late} overrun(s) since the last status, {self.overruns} in all")
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if late else DiagnosticStatus.OK,
            name=f"{self.me}: lockstep",
            hardware_id=",".join(c.name for c in self.plan.local), message=message,
            values=[KeyValue(key=key, value=f"{v:.6g}" if isinstance(v, float) else str(v))
                    for key, v in stats.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(j * self.h_ns, 1_000_000_000)
        self.diag_pub.publish(msg)

    def _finish(self) -> None:
        """Stay until every neighbour has its last step, and our data is acknowledged."""
        end = time.monotonic() + self.step_timeout
        while True:
            self._drain()
            behind = [self.remote[i] for i, j in enumerate(self.latest) if j < self.n_steps]
            if not behind or time.monotonic() > end or Stop.requested:
                break
            if any(self.count_publishers(self.r_topic[self.r_index[c]]) == 0 for c in behind):
                break  # it finished and left (its last step reached us) or died
            self.ws.wait(POLL_S)
        for pub in self.publishers:
            pub.wait_for_all_acked(Duration(seconds=2.0))

    def _summary(self, wall: float, lags: np.ndarray | None) -> dict[str, Any]:
        return {"node": self.me, "components": [c.name for c in self.plan.local],
                "steps": self.n_steps, "exchange_step": self.h, "wall_s": wall,
                "real_time_factor": self.n_steps * self.h / wall if wall > 0 else 0.0,
                "realtime": self.realtime, "clock_master": self.is_clock_master,
                "t_start": self.t_start, "t_end": self.t_end, "cpu_s": self.cpu_s,
                "lag_std_ms": float(np.std(lags) * 1e3) if lags is not None else None,
                "qos_events": self.qos_report.events,
                "recorder_wait_s": self.recorder_wait_s, "lookahead": self.block,
                **({"overruns": self.overruns, "overrun_threshold_ms": self.overrun_s * 1e3}
                   if self.realtime else {}),
                **self._stats(lags, self.n_steps)}


def set_timer_slack(ns: int) -> bool:
    """The calling thread's timer slack (``prctl(PR_SET_TIMERSLACK)``): under the normal
    scheduler Linux may wake a sleep up to 50 us late to merge wake-ups; a real-time step
    loop wants its deadline (``time.sleep`` already sleeps to an absolute
    ``CLOCK_MONOTONIC`` deadline; SCHED_FIFO threads have no slack). False where refused."""
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl(29, ns, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def columns_of(comp: Any) -> list[str]:
    """The block columns of ``comp``: its connected ports' (e, f), then its outputs."""
    return block_columns([n for n, p in comp.ports.items() if p.connected], list(comp.outputs))


def default_component(rig: Rig, kinds: Sequence[str], node: str) -> str:
    """The one component of ``kinds`` in the rig (when parameter ``component`` is unset)."""
    found = [n for n, c in rig.components.items() if c.kind in kinds]
    if len(found) != 1 or not kinds:
        what = f"of kind {'/'.join(kinds)} " if kinds else ""
        raise GraphError(f"node {node}: set parameter 'component' (the rig has "
                         f"{len(found) if kinds else 'no default'} component(s) {what}"
                         f"{'(' + ', '.join(found) + ')' if found else ''})")
    return found[0]


def main_for(node_name: str, kinds: Sequence[str], args: Sequence[str] | None = None) -> int:
    """The body of every lockstep executable (``pump_node``, ``valve_node``, ...)."""
    def body(_argv: Sequence[str]) -> int:
        node = LockstepNode(node_name, kinds)
        try:
            with ServiceThread(node):  # ros2 param list/get are answered meanwhile
                prof_dir = os.environ.get("HYDRIG_PROFILE_DIR")
                if prof_dir:  # developer aid: a cProfile of the step loop per node
                    import cProfile

                    # HYDRIG_PROFILE_CPU=1: CPU time of the process (a wall-clock profile
                    # counts the time a publish or wait spends descheduled)
                    prof = (cProfile.Profile(time.process_time)
                            if os.environ.get("HYDRIG_PROFILE_CPU") == "1" else cProfile.Profile())
                    summary = prof.runcall(node.run)
                    prof.dump_stats(os.path.join(prof_dir, node.get_name() + ".prof"))
                else:
                    summary = node.run()
            print_summary(summary)
        finally:
            node.destroy_node()
        return 0

    return run_main(f"{node_name}_node", body, args, doc=__doc__, table=PARAMETERS)


def main(args: Sequence[str] | None = None) -> int:
    return main_for("lockstep", (), args)
