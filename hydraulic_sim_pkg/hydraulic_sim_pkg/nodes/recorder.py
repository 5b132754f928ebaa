"""bag_recorder: record topics to a rosbag2 (version 9, MCAP) through ``io.bagfile``.

    bag_recorder --ros-args -p bag:=run1 \
        -p topics:=cylinder/ports:sensor_msgs/msg/JointState:exchange,...

``topics`` lists ``topic:type:qos`` (qos one of ``hydraulic_msgs_py.qos.PROFILES``; the
launcher builds the list from the rig). Messages are taken raw from a wait set and written as
received, CDR bytes unchanged. The bag's time stamp of a message is its sim time: the
``header.stamp`` of stamped messages, the clock of ``/clock``, and for unstamped messages
(``Float64``, sample batches) the latest sim time seen so far — rosbag2's receive time under
``use_sim_time``. Ctrl-C / SIGTERM drain what has arrived and close the bag, so it is
readable whenever the recorder stops; it prints ``HYDRIG_READY`` once subscribed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import GraphError
from ..io.bagfile import BagWriter
from .rosutil import (
    RawWaitSet,
    Stop,
    fixed_declarer,
    msg_class,
    print_summary,
    run_main,
    serve_node,
)

STAMPED = {topics.JOINT_STATE, topics.FLUID_PRESSURE, topics.DIAGNOSTIC_ARRAY}

if TYPE_CHECKING:
    from rclpy.node import Node


def parse_topics(text: str) -> list[tuple[str, str, str]]:
    out = []
    for item in [s for s in text.split(",") if s.strip()]:
        parts = item.strip().split(":")
        if len(parts) != 3 or parts[2] not in qos.PROFILES:
            raise GraphError(f"bag_recorder: topics entry {item!r}: expected "
                             f"topic:type:qos with qos one of {', '.join(qos.PROFILES)}")
        out.append((parts[0], parts[1], parts[2]))
    return out


def body(_argv: Sequence[str]) -> int:
    return serve_node("bag_recorder", record)


def record(node: Node, serve: Callable[[], None]) -> int:
    par = fixed_declarer(node)
    bag = str(par("bag", "", "the new bag directory").value)
    spec = parse_topics(str(par("topics", "", "name:type:qos profile, comma separated").value))
    serve()  # every parameter declared
    if not bag or not spec:
        raise GraphError("bag_recorder: parameters 'bag' (a new directory) and 'topics' are "
                         "required")
    ws = RawWaitSet(node)
    subs = []
    for name, msgtype, profile in spec:
        idx = ws.add(msg_class(msgtype), name, qos.PROFILES[profile])
        subs.append((idx, node.resolve_topic_name(name), msgtype))
    counts = dict.fromkeys((s[1] for s in subs), 0)
    latest = 0
    with BagWriter(bag) as writer:
        for _, resolved, msgtype in subs:
            writer.add_connection(resolved, msgtype)
        print("HYDRIG_READY", flush=True)
        t0 = time.perf_counter()

        def drain() -> int:
            nonlocal latest
            got = 0
            for idx, resolved, msgtype in subs:
                while (data := ws.take(idx)) is not None:
                    if msgtype in STAMPED:
                        stamp = cdr.decode_header_stamp(data)
                    elif msgtype == topics.CLOCK_TYPE:
                        stamp = cdr.decode_clock(data)
                    else:
                        stamp = latest
                    latest = max(latest, stamp)
                    writer.write_raw(resolved, stamp, data)
                    counts[resolved] += 1
                    got += 1
            return got

        while not Stop.requested:
            if drain() == 0:
                ws.wait(0.1)
        # stopped: take what has already arrived, then close the bag
        end = time.monotonic() + 1.0
        while time.monotonic() < end and drain():
            pass
    print_summary({"node": "bag_recorder", "bag": bag, "messages": counts,
                   "wall_s": time.perf_counter() - t0})
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("bag_recorder", body, args)
