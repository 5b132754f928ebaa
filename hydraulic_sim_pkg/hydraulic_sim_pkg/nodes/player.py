"""bag_player: republish a rosbag2 with its recorded stamps and drive /clock from them.

    bag_player --ros-args -p bag:=run1 [-p rate:=1.0] [-p topics:=a,b] [-p publish_clock:=true]

Messages go out as recorded (CDR bytes unchanged, so their header stamps are the recorded
ones), each at wall time ``start + (bag stamp - first stamp) / rate``; ``rate:=0`` plays as
fast as possible. ``/clock`` carries the sim time of each message played: its log time
minus the bag's ``hydrig.sim_time_origin_ns`` (``custom_data``; 0 for other bags). The
recorded ``/clock`` itself is not replayed. Exchange topics (``.../ports``, ``.../samples/...``) are
published with the exchange QoS, the rest with the sensor-driver QoS. Ends after the last
message (or on Ctrl-C) and prints a summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rosbags.rosbag2 import Reader

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import BagError, GraphError
from ..io.bagfile import bag_custom_data
from .rosutil import (
    Interrupted,
    Stop,
    declare_all,
    msg_class,
    print_summary,
    run_main,
    serve_node,
)

if TYPE_CHECKING:
    from rclpy.node import Node


def qos_for(topic: str) -> object:
    if topic.endswith("/ports") or "/samples/" in topic or topic.endswith(topics.LOCKSTEP_START):
        return qos.EXCHANGE
    if topic.endswith(topics.DIAGNOSTICS):
        return qos.DIAGNOSTICS
    return qos.SENSOR_PUBLISH


PARAMETERS = (
    ("bag", "", "the bag to play (required)"),
    ("rate", 1.0, "playback rate; 0: as fast as possible"),
    ("topics", "", "topics played (comma separated); empty: all"),
    ("publish_clock", True, "publish /clock (sim time) from the bag's log times"),
    ("wait_for_subscribers_s", 1.0, "s to let subscribers match"),
)


def body(_argv: Sequence[str]) -> int:
    return serve_node("bag_player", play)


def play(node: Node, serve: Callable[[], None]) -> int:
    from rosgraph_msgs.msg import Clock

    par = declare_all(node, PARAMETERS)
    bag = Path(str(par["bag"]))
    rate = float(par["rate"])
    wanted = {t for t in str(par["topics"]).split(",") if t}
    drive_clock = bool(par["publish_clock"])
    wait_s = float(par["wait_for_subscribers_s"])
    serve()  # every parameter declared
    if not str(bag) or not bag.exists():
        raise GraphError(f"bag_player: no bag at {bag!s} (parameter 'bag')")
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:
        raise BagError(f"{bag}: unreadable bag: {exc}") from exc
    try:
        origin = int(bag_custom_data(bag).get("hydrig.sim_time_origin_ns", 0) or 0)
        conns = [c for c in reader.connections if c.topic != topics.CLOCK
                 and (not wanted or c.topic in wanted)]
        pubs = {c.id: node.create_publisher(msg_class(c.msgtype), c.topic, qos_for(c.topic))
                for c in conns}
        clock = node.create_publisher(Clock, topics.CLOCK, qos.CLOCK) if drive_clock else None
        time.sleep(wait_s)  # let subscribers match
        counts: dict[str, int] = {}
        first: int | None = None
        start = time.monotonic()
        last_clock = -1
        for conn, stamp, data in reader.messages(connections=conns):
            if Stop.requested:
                raise Interrupted
            if first is None:
                first = stamp
            if rate > 0:
                delay = start + (stamp - first) * 1e-9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if clock is not None and stamp != last_clock:
                clock.publish(cdr.clock_cdr(max(stamp - origin, 0)))
                last_clock = stamp
            pubs[conn.id].publish(bytes(data))
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    finally:
        reader.close()
    for pub in node.publishers:
        from rclpy.duration import Duration

        pub.wait_for_all_acked(Duration(seconds=2.0))
    print_summary({"node": "bag_player", "bag": str(bag), "messages": counts,
                   "wall_s": time.monotonic() - start, "rate": rate})
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("bag_player", body, args, doc=__doc__, table=PARAMETERS)
