"""bag_recorder: record the graph's topics to a rosbag2 (version 9, MCAP), losing nothing.

    bag_recorder --ros-args -p bag:=run1 -p all:=true -p exchange_step:=0.001
    bag_recorder --ros-args -p bag:=run1 \
        -p topics:=cylinder/ports:sensor_msgs/msg/JointState:exchange,...

``topics`` lists ``topic:type:qos`` (qos one of ``hydraulic_msgs_py.qos.PROFILES``; the
launcher builds the list from the rig); ``all:=true`` records every topic of the node's
namespace as it appears (``/rosout`` and ``/parameter_events`` aside). Messages are taken raw
from a wait set and written as received, CDR bytes unchanged.

Nothing is lost: every subscription keeps all (KEEP_ALL history) with the publishers'
reliability and durability; the lockstep nodes wait, before their first step, until the
recorder has matched each of their publishers (parameter ``recorder`` of the lockstep node),
and never run more than ``qos.RECORD_WINDOW`` steps ahead of what the recorder holds, which
it publishes on ``recorder/progress`` (back-pressure). A publisher offering an incompatible
QoS (a best-effort driver) is reported by topic name and recorded best effort. Gaps in the
per-step streams and messages DDS reports lost are listed in the summary.

Time: the bag's **log time** of a message is ``origin + sim time``, ``origin`` being the
wall-clock start of the run (``lockstep/start``, also in the bag's ``custom_data`` as
``hydrig.sim_time_origin_ns``), and the sim time that of the message: its ``header.stamp``
(the graph stamps sim time; a real driver's wall-clock stamp is mapped with ``origin``, so
its log time is its stamp), the clock of ``/clock``, the end of the step for sample batches,
``n * exchange_step`` for the n-th message of a headerless per-step topic (``step_topics``:
the valve command), and the latest sim time seen for other headerless topics. So the bag
starts at the run's wall-clock start, and log time - origin = the stamps' sim time.
Ctrl-C / SIGTERM drain what has arrived and close the bag; a real driver's samples acquired
before the stop that are still on their way (a driver that started late and is catching up,
a busy machine) are waited for: up to ``stop_drain_s``, until each wall-clock-stamped stream
has reached the stop or been silent for ``stop_quiet_s``. ``HYDRIG_READY`` is printed once
subscribed.

Overruns: the lockstep nodes' real-time overrun counts, read off their ``diagnostics``
statuses (key ``overruns``, the latest of each node), go into ``custom_data`` as
``hydrig.overruns`` (JSON, node -> count) when the bag is closed, and into the summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import GraphError
from ..io.bagfile import BagWriter
from .rosutil import RawWaitSet, Stop, declare_all, msg_class, print_summary, run_main, serve_node
from .timebase import NEITHER, PENDING, StampClock

if TYPE_CHECKING:
    from rclpy.node import Node

STAMPED = {topics.JOINT_STATE, topics.FLUID_PRESSURE, topics.DIAGNOSTIC_ARRAY}
SKIP = {"/rosout", "/parameter_events"}

PARAMETERS = (
    ("bag", "", "the new bag directory (required)"),
    ("topics", "", "topic:type:qos entries, comma separated (qos: " + ", ".join(qos.PROFILES)
     + ")"),
    ("all", False, "record every topic of the node's namespace, as it appears"),
    ("exchange_step", 0.0, "s: the graph's exchange step (log times of step_topics)"),
    ("step_topics", "", "headerless topics published once per exchange step (comma sep.)"),
    ("wall_tolerance_s", 10.0, "s: a stamp this close to the wall clock is a wall stamp"),
    ("discover_period_s", 0.1, "s between graph scans in all mode"),
    ("stop_drain_s", 5.0, "s at most, after a stop, to keep taking a wall-clock-stamped stream "
                          "(a real driver) that is still behind the stop"),
    ("stop_quiet_s", 1.0, "s of silence after which a stream behind the stop is over"),
    ("origin_timeout_s", 60.0, "s to hold messages for lockstep/start (the run's origin); "
                               "then, or at a stop, the recorder's start is the origin"),
)


def parse_topics(text: str) -> list[tuple[str, str, str]]:
    out = []
    for item in [s for s in text.split(",") if s.strip()]:
        parts = item.strip().split(":")
        if len(parts) != 3 or parts[2] not in qos.PROFILES:
            raise GraphError(f"bag_recorder: topics entry {item!r}: expected "
                             f"topic:type:qos with qos one of {', '.join(qos.PROFILES)}")
        out.append((parts[0], parts[1], parts[2]))
    return out


def bag_qos(profile: Any) -> Any:
    """An rclpy QoS profile (a publisher's, from the graph) as rosbags writes it."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    def t(d: Any) -> QosTime:
        return QosTime(*divmod(int(d.nanoseconds), 1_000_000_000))

    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               t(profile.deadline), t(profile.lifespan), QosLiveliness(int(profile.liveliness)),
               t(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


@dataclass
class Stream:
    """One recorded topic: its subscription, how its log time is found, what it holds."""

    resolved: str
    msgtype: str
    profile: Any
    index: int
    clock: StampClock
    per_step: bool = False  # headerless, one message per exchange step
    count: int = 0
    latest_ns: int = 0  # sim time of the latest message [ns]
    progress: bool = False  # a sim-stamped stream of the lockstep (back-pressure)
    registered: bool = False
    next_step: int = 0  # the step expected next (ports, samples): gap detection
    gaps: list[tuple[int, int]] = field(default_factory=list)


def body(_argv: Sequence[str]) -> int:
    return serve_node("bag_recorder", record)


def offered_profile(infos: Sequence[Any]) -> Any:
    """What to subscribe a discovered topic with: best effort if a publisher offers only
    that, transient local if every publisher keeps history."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    best = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
    local = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=1000,
                      reliability=(ReliabilityPolicy.BEST_EFFORT if best
                                   else ReliabilityPolicy.RELIABLE),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if local
                                  else DurabilityPolicy.VOLATILE))


class Recorder:
    """The recorder's state: its streams, the run's origin, the messages held for it."""

    def __init__(self, node: Node, par: dict[str, Any], writer: BagWriter) -> None:
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64

        self.node, self.par, self.writer = node, par, writer
        self.log = node.get_logger()
        self.h_ns = round(float(par["exchange_step"]) * 1e9)
        self.step_topics = {node.resolve_topic_name(t) for t in
                            str(par["step_topics"]).split(",") if t.strip()}
        if self.step_topics and self.h_ns <= 0:
            raise GraphError("bag_recorder: step_topics need exchange_step (s) > 0")
        self.ws = RawWaitSet(node)
        self.start_sub = self.ws.add(Float64, topics.LOCKSTEP_START, qos.EXCHANGE)
        self.progress_pub = node.create_publisher(Clock, topics.RECORDER_PROGRESS,
                                                  qos.PROGRESS)
        self.skip = SKIP | {node.resolve_topic_name(topics.RECORDER_PROGRESS)}
        self.ns = node.get_namespace().rstrip("/")
        self.streams: list[Stream] = []
        self.by_name: dict[str, Stream] = {}
        self.resubscribe: set[str] = set()
        self.origin_ns: int | None = None
        self.held: list[tuple[Stream, bytes]] = []
        self.held_since = 0.0
        self.latest_sim = 0
        self.neither = 0
        self.last_progress = -1
        self.t_ready = time.time()
        self.overruns: dict[str, int] = {}  # lockstep node -> its latest overrun count
        node.qos_report.on_incompatible = self._on_incompatible

    # -- subscriptions --------------------------------------------------------------------
    def subscribe(self, name: str, msgtype: str, profile: Any) -> None:
        resolved = self.node.resolve_topic_name(name)
        idx = self.ws.add(msg_class(msgtype), name, qos.keep_all(profile))
        if resolved in self.by_name:  # re-subscribed with another QoS: same stream
            old = self.by_name[resolved]
            old.index, old.profile = idx, profile
            return
        st = Stream(resolved, msgtype, profile, idx,
                    StampClock(resolved, self.log.info, self.log.warning,
                               wall_tolerance_s=self.par["wall_tolerance_s"]),
                    per_step=resolved in self.step_topics)
        st.progress = resolved.endswith("/ports") or "/samples/" in resolved or st.per_step
        self.streams.append(st)
        self.by_name[resolved] = st

    def _on_incompatible(self, topic: str, policy: str) -> None:
        if policy == "RELIABILITY":  # called from the service thread: the loop acts on it
            self.resubscribe.add(self.node.resolve_topic_name(topic))

    def best_effort_where_offered(self) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        for name in list(self.resubscribe):
            self.resubscribe.discard(name)
            st = self.by_name.get(name)
            if st is not None and st.profile.reliability == ReliabilityPolicy.RELIABLE:
                self.log.warning(f"topic {name}: recording it best effort from now on (a "
                                 "publisher offers best effort)")
                self.subscribe(name, st.msgtype, QoSProfile(
                    depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=st.profile.durability))

    def discover(self) -> None:
        """all mode: subscribe to every new topic of the namespace that has a publisher."""
        for name, types in self.node.get_topic_names_and_types():
            if name in self.by_name or name in self.skip or not types:
                continue
            if self.ns and not name.startswith(self.ns + "/") and name != topics.CLOCK:
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue
            profile = offered_profile(infos)
            try:
                self.subscribe(name, types[0], profile)
            except (ImportError, AttributeError, ValueError):
                self.log.warning(f"topic {name}: type {types[0]} not installed: not recorded")
                self.skip.add(name)
            else:
                self.log.info(f"recording {name} [{types[0]}] "
                              f"({profile.reliability.name.lower()}, "
                              f"{profile.durability.name.lower()})")

    # -- time ---------------------------------------------------------------------------------
    def set_origin(self, value_ns: int) -> None:
        self.origin_ns = value_ns
        self.writer.set_custom_data("hydrig.sim_time_origin_ns", str(value_ns))
        for st in self.streams:
            st.clock.t0_ns = value_ns

    def sim_time(self, st: Stream, data: bytes) -> int | None:
        """Sim time [ns] of one message (module docstring); None: wait for the origin."""
        mt = st.msgtype
        if mt in STAMPED:
            kind, sim = st.clock.classify(cdr.decode_header_stamp(data), time.time(),
                                          self.latest_sim * 1e-9)
            if kind == PENDING:
                return None
            if kind == NEITHER:
                self.neither += 1
                sim = self.latest_sim
        elif mt == topics.CLOCK_TYPE:
            sim = cdr.decode_clock(data)
        elif mt == topics.FLOAT64_MULTI_ARRAY:
            try:
                b = cdr.SampleBatchCodec.decode(data)
                sim = round((b.t_start + len(b.values) / b.rate) * 1e9)
            except Exception:  # not a sample batch of the contract
                sim = self.latest_sim
        elif st.per_step:
            sim = (st.count + 1) * self.h_ns
        elif st.resolved.endswith(topics.LOCKSTEP_START):
            sim = 0
        else:
            sim = self.latest_sim
        return sim

    def _check_step(self, st: Stream, sim: int, data: bytes) -> None:
        """Gaps in a per-step stream (ports, sample batches: a batch may hold a block of
        steps, from its start time to ``sim``, its end)."""
        if self.h_ns <= 0 or not (st.msgtype == topics.JOINT_STATE
                                  or "/samples/" in st.resolved):
            return
        step = first = round(sim / self.h_ns)
        if st.msgtype == topics.FLOAT64_MULTI_ARRAY:
            try:
                first = round(cdr.SampleBatchCodec.decode(data).t_start * 1e9 / self.h_ns) + 1
            except Exception:
                pass
        if st.next_step and first > st.next_step:
            st.gaps.append((st.next_step, first - 1))
        st.next_step = step + 1

    # -- writing ------------------------------------------------------------------------------
    def write(self, st: Stream, data: bytes) -> bool:
        if self.origin_ns is None:
            return False
        sim = self.sim_time(st, data)
        if sim is None:
            return False
        self._check_step(st, sim, data)
        self.latest_sim = max(self.latest_sim, sim)
        st.latest_ns = max(st.latest_ns, sim)
        if not st.registered:
            try:
                offered = [bag_qos(i.qos_profile)
                           for i in self.node.get_publishers_info_by_topic(st.resolved)]
            except Exception:
                offered = []
            self.writer.add_connection(st.resolved, st.msgtype, offered_qos_profiles=offered)
            st.registered = True
        self.writer.write_raw(st.resolved, self.origin_ns + sim, data)
        st.count += 1
        if st.msgtype == topics.DIAGNOSTIC_ARRAY:
            self._read_overruns(data)
        return True

    def _read_overruns(self, data: bytes) -> None:
        """The ``overruns`` of every lockstep status in a DiagnosticArray."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.serialization import deserialize_message

        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception:  # not ours to judge: it is recorded as it came
            return
        for status in msg.status:
            if not status.name.endswith(": lockstep"):
                continue
            for kv in status.values:
                if kv.key == "overruns":
                    try:
                        self.overruns[status.name.rsplit(":", 1)[0]] = int(kv.value)
                    except ValueError:
                        pass

    def write_overruns(self) -> None:
        if self.overruns:
            import json

            self.writer.set_custom_data("hydrig.overruns", json.dumps(self.overruns,
                                                                      sort_keys=True))

    def drain(self) -> int:
        """Take and write what has arrived; returns how many messages were taken."""
        if self.origin_ns is None:
            if (data := self.ws.take(self.start_sub)) is not None:
                t0 = cdr.decode_float64(data)
                self.log.info(f"run started at {t0:.6f} s (wall clock): bag log time = that "
                              "+ sim time")
                self.set_origin(round(t0 * 1e9))
            elif self.held and time.monotonic() - self.held_since > self.par[
                    "origin_timeout_s"]:
                self.log.warning(f"no {topics.LOCKSTEP_START} within "
                                 f"{self.par['origin_timeout_s']:g} s of the first message: "
                                 "log time = the recorder's start + sim time")
                self.set_origin(round(self.t_ready * 1e9))
        if self.origin_ns is not None and self.held:
            self.held[:] = [(st, d) for st, d in self.held if not self.write(st, d)]
        got = 0
        for st in self.streams:
            while (data := self.ws.take(st.index)) is not None:
                got += 1
                if not self.write(st, bytes(data)):
                    if not self.held:
                        self.held_since = time.monotonic()
                    self.held.append((st, bytes(data)))
        return got

    def behind(self, stop_ns: int) -> list[Stream]:
        """The wall-clock-stamped streams (real drivers) whose latest sample was acquired
        before ``stop_ns`` [wall clock, ns since the epoch]."""
        if self.origin_ns is None:
            return []
        return [st for st in self.streams if st.clock.counts["wall"] > 0
                and self.origin_ns + st.latest_ns < stop_ns]

    def finish(self, stop_ns: int) -> None:
        """After a stop: take what has arrived, and what real drivers acquired before the stop
        and is still on its way (module docstring)."""
        start = now = time.monotonic()
        quiet_since = start
        counts = {st.resolved: st.count for st in self.streams}
        while now - start < self.par["stop_drain_s"]:
            if self.drain():
                quiet_since = now
            elif not self.behind(stop_ns) or now - quiet_since > self.par["stop_quiet_s"]:
                break
            else:
                self.ws.wait(0.05)
            now = time.monotonic()
        late = {st.resolved: st.count - counts[st.resolved] for st in self.streams
                if st.clock.counts["wall"] > 0 and st.count > counts[st.resolved]}
        if late:
            self.log.info("after the stop, kept " + ", ".join(
                f"{n} message(s) of {t}" for t, n in late.items())
                + " acquired before it (a driver behind the graph)")
        if now - start >= self.par["stop_drain_s"] and (left := self.behind(stop_ns)):
            self.log.warning(f"closed {self.par['stop_drain_s']:g} s after the stop with "
                             + ", ".join(f"{st.resolved} still "
                                         f"{(stop_ns - self.origin_ns - st.latest_ns) * 1e-9:.3f}"
                                         " s behind it" for st in left))

    def publish_progress(self) -> None:
        # the lockstep's own streams; a FluidPressure stream once it proved sim-stamped
        # (the emulator; a real driver is not held back by the graph)
        prog = [st.latest_ns for st in self.streams if st.progress or (
            st.msgtype == topics.FLUID_PRESSURE and st.clock.counts["sim"] > 0)]
        if prog and min(prog) > self.last_progress:
            self.last_progress = min(prog)
            self.progress_pub.publish(cdr.clock_cdr(self.last_progress))

    def summary(self, bag: str, wall: float) -> dict[str, Any]:
        return {"node": "bag_recorder", "bag": bag,
                "messages": {st.resolved: st.count for st in self.streams},
                "origin_ns": self.origin_ns, "wall_s": wall,
                "gaps": {st.resolved: st.gaps for st in self.streams if st.gaps},
                "lost_in_transit": dict(self.node.qos_report.lost),
                "unmatched_stamps": self.neither, "not_written": len(self.held),
                "stamps": {st.resolved: dict(st.clock.counts) for st in self.streams
                           if st.msgtype in STAMPED},
                **({"node_overruns": dict(self.overruns)} if self.overruns else {}),
                "qos_events": self.node.qos_report.events}


def record(node: Node, serve: Callable[[], None]) -> int:
    par = declare_all(node, PARAMETERS)
    serve()  # every parameter declared
    bag = str(par["bag"])
    spec = parse_topics(str(par["topics"]))
    record_all = bool(par["all"])
    if not bag or not (spec or record_all):
        raise GraphError("bag_recorder: parameters 'bag' (a new directory) and 'topics' (or "
                         "all:=true) are required")
    with BagWriter(bag) as writer:
        rec = Recorder(node, par, writer)
        for name, msgtype, profile in spec:
            rec.subscribe(name, msgtype, qos.PROFILES[profile])
        writer.set_custom_data("hydrig.time_base", "log time = hydrig.sim_time_origin_ns "
                               "(wall clock, ns since the epoch) + sim time; header stamps: "
                               "sim time (graph nodes) or wall clock (real drivers)")
        if record_all:
            rec.discover()
        print("HYDRIG_READY", flush=True)
        t0 = time.perf_counter()
        last_scan = time.monotonic()
        while not Stop.requested:
            got = rec.drain()
            rec.best_effort_where_offered()
            rec.publish_progress()
            if record_all and time.monotonic() - last_scan > par["discover_period_s"]:
                last_scan = time.monotonic()
                rec.discover()
            if got == 0:
                rec.ws.wait(0.05)
        # stopped: take what has arrived and what a late driver acquired before the stop
        rec.finish(time.time_ns())
        if rec.origin_ns is None and rec.held:
            rec.set_origin(round(rec.t_ready * 1e9))
            rec.drain()
        rec.write_overruns()
    print_summary(rec.summary(bag, time.perf_counter() - t0))
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("bag_recorder", body, args, doc=__doc__, table=PARAMETERS)
