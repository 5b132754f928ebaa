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
Ctrl-C / SIGTERM drain what has arrived and close the bag; ``HYDRIG_READY`` is printed once
subscribed.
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


def record(node: Node, serve: Callable[[], None]) -> int:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    par = declare_all(node, PARAMETERS)
    serve()  # every parameter declared
    bag = str(par["bag"])
    spec = parse_topics(str(par["topics"]))
    record_all = bool(par["all"])
    if not bag or not (spec or record_all):
        raise GraphError("bag_recorder: parameters 'bag' (a new directory) and 'topics' (or "
                         "all:=true) are required")
    h_ns = round(float(par["exchange_step"]) * 1e9)
    step_topics = {node.resolve_topic_name(t) for t in str(par["step_topics"]).split(",")
                   if t.strip()}
    if step_topics and h_ns <= 0:
        raise GraphError("bag_recorder: step_topics need exchange_step (s) > 0")
    log = node.get_logger()
    ws = RawWaitSet(node)
    start_sub = ws.add(Float64, topics.LOCKSTEP_START, qos.EXCHANGE)
    progress_pub = node.create_publisher(Clock, topics.RECORDER_PROGRESS, qos.PROGRESS)
    own = {node.resolve_topic_name(topics.RECORDER_PROGRESS)}
    streams: list[Stream] = []
    by_name: dict[str, Stream] = {}
    resubscribe: set[str] = set()
    ns = node.get_namespace().rstrip("/")

    def subscribe(name: str, msgtype: str, profile: Any) -> None:
        resolved = node.resolve_topic_name(name)
        idx = ws.add(msg_class(msgtype), name, qos.keep_all(profile))
        st = Stream(resolved, msgtype, profile, idx,
                    StampClock(resolved, log.info, log.warning,
                               wall_tolerance_s=par["wall_tolerance_s"]),
                    per_step=resolved in step_topics)
        st.progress = (resolved.endswith("/ports") or "/samples/" in resolved
                       or st.per_step)
        if resolved in by_name:  # re-subscribed with another QoS: same stream, new reader
            old = by_name[resolved]
            old.index, old.profile = idx, profile
            return
        streams.append(st)
        by_name[resolved] = st

    def on_incompatible(topic: str, policy: str) -> None:
        if policy == "RELIABILITY":
            resubscribe.add(node.resolve_topic_name(topic))

    node.qos_report.on_incompatible = on_incompatible
    for name, msgtype, profile in spec:
        subscribe(name, msgtype, qos.PROFILES[profile])

    def discover() -> None:
        for name, types in node.get_topic_names_and_types():
            if name in by_name or name in SKIP or name in own or not types:
                continue
            if ns and not name.startswith(ns + "/") and name != topics.CLOCK:
                continue
            infos = node.get_publishers_info_by_topic(name)
            if not infos:
                continue
            best = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
            local = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                        for i in infos)
            profile = QoSProfile(depth=1000, reliability=(ReliabilityPolicy.BEST_EFFORT if best
                                                          else ReliabilityPolicy.RELIABLE),
                                 durability=(DurabilityPolicy.TRANSIENT_LOCAL if local
                                             else DurabilityPolicy.VOLATILE))
            try:
                subscribe(name, types[0], profile)
            except (ImportError, AttributeError, ValueError):
                log.warning(f"topic {name}: type {types[0]} not installed: not recorded")
                own.add(name)
            else:
                log.info(f"recording {name} [{types[0]}] "
                         f"({profile.reliability.name.lower()}, "
                         f"{profile.durability.name.lower()})")

    origin_ns: int | None = None
    held: list[tuple[Stream, bytes]] = []
    held_since = 0.0
    latest_sim = 0
    neither = 0
    last_progress = -1
    t_ready = time.time()
    with BagWriter(bag) as writer:
        def register(st: Stream) -> None:
            try:
                offered = [bag_qos(i.qos_profile)
                           for i in node.get_publishers_info_by_topic(st.resolved)]
            except Exception:
                offered = []
            writer.add_connection(st.resolved, st.msgtype, offered_qos_profiles=offered)
            st.registered = True

        def log_time(st: Stream, data: bytes) -> int | None:
            """Log time [ns] of one message, None while it must wait for the origin."""
            nonlocal latest_sim, neither
            mt = st.msgtype
            if mt in STAMPED:
                kind, sim = st.clock.classify(cdr.decode_header_stamp(data), time.time(),
                                              latest_sim * 1e-9)
                if kind == PENDING:
                    return None
                if kind == NEITHER:
                    neither += 1
                    sim = latest_sim
            elif mt == topics.CLOCK_TYPE:
                sim = cdr.decode_clock(data)
            elif mt == topics.FLOAT64_MULTI_ARRAY:
                try:
                    b = cdr.SampleBatchCodec.decode(data)
                    sim = round((b.t_start + len(b.values) / b.rate) * 1e9)
                except Exception:  # not a sample batch of the contract
                    sim = latest_sim
            elif st.per_step:
                sim = (st.count + 1) * h_ns
            elif st.resolved.endswith(topics.LOCKSTEP_START):
                sim = 0
            else:
                sim = latest_sim
            if st.msgtype == topics.JOINT_STATE or "/samples/" in st.resolved:
                step = round(sim / h_ns) if h_ns > 0 else 0
                if h_ns > 0 and st.next_step and step > st.next_step:
                    st.gaps.append((st.next_step, step - 1))
                st.next_step = step + 1
            latest_sim = max(latest_sim, sim)
            st.latest_ns = max(st.latest_ns, sim)
            return origin_ns + sim

        def write(st: Stream, data: bytes) -> bool:
            if origin_ns is None:
                return False
            stamp = log_time(st, data)
            if stamp is None:
                return False
            if not st.registered:
                register(st)
            writer.write_raw(st.resolved, stamp, data)
            st.count += 1
            return True

        def set_origin(value_ns: int) -> None:
            nonlocal origin_ns
            origin_ns = value_ns
            writer.set_custom_data("hydrig.sim_time_origin_ns", str(origin_ns))
            for st in streams:
                st.clock.t0_ns = origin_ns

        def drain() -> int:
            nonlocal held_since
            got = 0
            if origin_ns is None:
                if (data := ws.take(start_sub)) is not None:
                    t0 = cdr.decode_float64(data)
                    log.info(f"run started at {t0:.6f} s (wall clock): bag log time = that "
                             "+ sim time")
                    set_origin(round(t0 * 1e9))
                elif held and time.monotonic() - held_since > par["origin_timeout_s"]:
                    log.warning(f"no {topics.LOCKSTEP_START} within "
                                f"{par['origin_timeout_s']:g} s of the first message: log "
                                "time = the recorder's start + sim time")
                    set_origin(round(t_ready * 1e9))
            if origin_ns is not None and held:
                still = [(st, d) for st, d in held if not write(st, d)]
                held[:] = still
            for st in streams:
                while (data := ws.take(st.index)) is not None:
                    got += 1
                    if not write(st, bytes(data)):
                        if not held:
                            held_since = time.monotonic()
                        held.append((st, bytes(data)))
            return got

        def publish_progress(force: bool = False) -> None:
            nonlocal last_progress
            # the lockstep's own streams; a FluidPressure stream once it proved sim-stamped
            # (the emulator; a real driver is not held back by the graph)
            prog = [st.latest_ns for st in streams if st.progress or (
                st.msgtype == topics.FLUID_PRESSURE and st.clock.counts["sim"] > 0)]
            if not prog:
                return
            p = min(prog)
            if p > last_progress or force:
                last_progress = p
                progress_pub.publish(cdr.clock_cdr(p))

        writer.set_custom_data("hydrig.time_base", "log time = hydrig.sim_time_origin_ns "
                               "(wall clock, ns since the epoch) + sim time; header stamps: "
                               "sim time (graph nodes) or wall clock (real drivers)")
        if record_all:
            discover()
        print("HYDRIG_READY", flush=True)
        t0 = time.perf_counter()
        last_scan = time.monotonic()
        while not Stop.requested:
            got = drain()
            for name in list(resubscribe):
                resubscribe.discard(name)
                st = by_name.get(name)
                if st is not None and st.profile.reliability.name == "RELIABLE":
                    log.warning(f"topic {name}: recording it best effort from now on (a "
                                "publisher offers best effort)")
                    subscribe(name, st.msgtype, QoSProfile(
                        depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=st.profile.durability))
            publish_progress()
            if record_all and time.monotonic() - last_scan > par["discover_period_s"]:
                last_scan = time.monotonic()
                discover()
            if got == 0:
                ws.wait(0.05)
        # stopped: take what has already arrived, then close the bag
        end = time.monotonic() + 1.0
        while time.monotonic() < end and drain():
            pass
        if origin_ns is None and held:
            set_origin(round(t_ready * 1e9))
            drain()
    counts = {st.resolved: st.count for st in streams}
    print_summary({"node": "bag_recorder", "bag": bag, "messages": counts,
                   "origin_ns": origin_ns, "wall_s": time.perf_counter() - t0,
                   "gaps": {st.resolved: st.gaps for st in streams if st.gaps},
                   "lost_in_transit": dict(node.qos_report.lost),
                   "unmatched_stamps": neither, "not_written": len(held),
                   "stamps": {st.resolved: dict(st.clock.counts) for st in streams
                              if st.msgtype in STAMPED},
                   "qos_events": node.qos_report.events})
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("bag_recorder", body, args, doc=__doc__, table=PARAMETERS)
