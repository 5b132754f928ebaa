#!/usr/bin/env python3
"""A minimal pressure transducer driver, as a real one would be written: rclpy,
``sensor_msgs/FluidPressure`` [Pa absolute] on ``sensor/pressure``, stamped with the wall
clock at acquisition. Use it as the template for a driver of a real DAQ (replace
``Source.read``), or to try the real-driver path of the node suite without hardware:

    bringup_scripts/run_rig.sh CONFIG --realtime --absent sensor --monitor --record out/run
    python bringup_scripts/example_driver.py --constant-bar 8.2 --offset-bar 3 --noise-bar 0.05
    python bringup_scripts/example_driver.py --follow run.csv --sync --offset-bar 3 \
        --wait-subscribers 2

``--follow CSV`` reads ``t [s], p [Pa absolute]`` rows (a recorded run) and plays them as
the "hardware": with ``--sync`` it waits for the graph's ``lockstep/start`` (the wall time
of sim time 0, published by the clock master in real-time mode) so that row ``t`` is read at
wall time ``start + t``, as a rig driven by the graph's valve command would respond.
``--offset-bar`` / ``--noise-bar`` inject a zero offset and white noise; ``--qos
best_effort`` publishes like many vendor drivers do (the recorder reports it by topic and
records best effort). ``--wait-subscribers N`` holds the first sample until N subscriptions
have matched (a live DAQ does not wait: what is published before discovery has matched a
subscriber never reaches it). It imports nothing from this project.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64

BAR = 1.0e5
P_ATM = 101_325.0


def read_rows(path: str) -> tuple[np.ndarray, np.ndarray]:
    """``t [s], p [Pa absolute]`` rows of a CSV file; a header line (any line before the
    first numeric one) is skipped. A bad row ends in an error naming the file and line."""
    t: list[float] = []
    p: list[float] = []
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            cells = [c.strip() for c in line.split(",")]
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            try:
                t.append(float(cells[0]))
                p.append(float(cells[1]))
            except (ValueError, IndexError):
                if not t:
                    continue  # a header
                sys.exit(f"example_driver: {path}, line {n}: expected 't, p' numbers, "
                         f"got {line.strip()!r}")
    if len(t) < 2:
        sys.exit(f"example_driver: {path}: fewer than two 't, p' rows")
    return np.asarray(t), np.asarray(p)


class Source:
    """The hardware: a pressure [Pa absolute] at sample time ``t`` [s from the start]."""

    def __init__(self, constant_pa: float, follow: str | None) -> None:
        self.constant = constant_pa
        self.t = self.p = None
        if follow:
            self.t, self.p = read_rows(follow)

    def read(self, t: float) -> float:
        if self.t is None:
            return self.constant
        return float(np.interp(t, self.t, self.p))

    def end(self) -> float | None:
        return None if self.t is None else float(self.t[-1])


def wait_start(node: Node, timeout: float) -> float:
    """Wall time of sim time 0 from the graph's ``lockstep/start`` (transient local)."""
    got: list[float] = []
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Float64, "lockstep/start", lambda m: got.append(m.data), qos)
    node.get_logger().info(f"waiting for {node.resolve_topic_name('lockstep/start')} "
                           f"(at most {timeout:g} s)")
    end = time.monotonic() + timeout
    while not got:
        if time.monotonic() > end:
            raise SystemExit(f"example_driver: no lockstep/start within {timeout:g} s "
                             "(start the graph with --realtime)")
        rclpy.spin_once(node, timeout_sec=0.1)
    return got[0]


def wait_subscribers(node: Node, pub: Any, n: int, timeout: float) -> None:
    """Until ``pub`` has matched ``n`` subscriptions (a volatile publisher's earlier samples
    never reach a subscription that matches later)."""
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < n:
        if time.monotonic() > end:
            raise SystemExit(f"example_driver: {pub.get_subscription_count()} of {n} "
                             f"subscriber(s) on {pub.topic_name} within {timeout:g} s")
        rclpy.spin_once(node, timeout_sec=0.05)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="example_driver.py", description=__doc__.splitlines()[0])
    ap.add_argument("--topic", default="sensor/pressure")
    ap.add_argument("--frame-id", default="cylinder.p_a")
    ap.add_argument("--rate", type=float, default=1000.0, help="Hz")
    ap.add_argument("--duration", type=float, default=0.0,
                    help="s (0: the file's length, or until Ctrl-C)")
    ap.add_argument("--constant-bar", type=float, default=0.0,
                    help="bar gauge read when not following a file")
    ap.add_argument("--follow", metavar="CSV", help="t [s], p [Pa absolute] rows to play")
    ap.add_argument("--sync", action="store_true", help="wait for the graph's lockstep/start")
    ap.add_argument("--offset-bar", type=float, default=0.0, help="injected zero offset")
    ap.add_argument("--noise-bar", type=float, default=0.0, help="injected noise (std)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--qos", choices=("reliable", "best_effort"), default="reliable")
    ap.add_argument("--start-timeout", type=float, default=60.0, help="s")
    ap.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                    help="before the first sample, wait (up to --start-timeout) until N "
                    "subscriptions have matched (0: publish at once, as a live DAQ does: what "
                    "is published before DDS discovery has matched a subscriber is not "
                    "delivered to it, 0.2-1 s of samples on a busy machine)")
    a, ros_args = ap.parse_known_args(argv)
    rclpy.init(args=[sys.argv[0], *ros_args])
    node = Node("example_driver")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=(ReliabilityPolicy.RELIABLE if a.qos == "reliable"
                                  else ReliabilityPolicy.BEST_EFFORT),
                     durability=DurabilityPolicy.VOLATILE)
    pub = node.create_publisher(FluidPressure, a.topic, qos)
    source = Source(P_ATM + a.constant_bar * BAR, a.follow)
    rng = np.random.default_rng(a.seed)
    t0 = wait_start(node, a.start_timeout) if a.sync else None
    wait_subscribers(node, pub, a.wait_subscribers, a.start_timeout)
    t0 = time.time() if t0 is None else t0
    duration = a.duration or source.end() or float("inf")
    node.get_logger().info(f"publishing {node.resolve_topic_name(a.topic)} at {a.rate:g} Hz "
                           f"({a.qos}), wall-clock stamps, offset {a.offset_bar:g} bar, "
                           f"noise {a.noise_bar:g} bar")
    sent = 0
    try:
        while True:
            t = (sent + 1) / a.rate
            if t > duration:
                break
            delay = t0 + t - time.time()
            if delay > 0:
                time.sleep(delay)
            msg = FluidPressure()
            stamp = t0 + t if a.sync else time.time()  # acquisition time, wall clock
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(stamp * 1e9),
                                                                    1_000_000_000)
            msg.header.frame_id = a.frame_id
            msg.fluid_pressure = (source.read(t) + a.offset_bar * BAR
                                  + a.noise_bar * BAR * float(rng.standard_normal()))
            msg.variance = (a.noise_bar * BAR) ** 2
            pub.publish(msg)
            sent += 1
    except KeyboardInterrupt:
        pass
    finally:
        pub.wait_for_all_acked(Duration(seconds=2.0))
        print(f"example_driver: sent {sent}", file=sys.stderr, flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
