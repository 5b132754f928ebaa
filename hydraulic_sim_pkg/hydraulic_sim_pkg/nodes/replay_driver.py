"""pressure_replay_driver: a stand-in for a real transducer driver, replaying a logger file.

    pressure_replay_driver --ros-args -p file:=run.mcap [-p source_topic:=/sensor/pressure]
    pressure_replay_driver --ros-args -p file:=run.csv -p channel:=p1     (HYDAC export)

Publishes ``sensor_msgs/FluidPressure`` [Pa absolute] on ``topic`` (default
``sensor/pressure``, the transducer emulator's topic) with the system-default (reliable)
QoS, like a real driver, in real time. With ``align:=true`` (default) it waits for the
graph's ``lockstep/start`` (real-time mode) so that the file's time 0 is the rig's sim time 0
and its stamps are sim time; otherwise it starts at once and stamps from 0. The lockstep
graph runs with the emulator absent (``run_rig.sh --realtime --absent sensor``), nothing
else changes, and the residual monitor reports the live error.

A HYDAC export is read with ``io.hydac.read_hydac`` (channel values converted to Pa
absolute by that reader's units; a gauge channel gets ``gauge_offset_pa`` added).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import GraphError
from .rosutil import (
    Interrupted,
    RawWaitSet,
    Stop,
    declare_all,
    print_summary,
    run_main,
    serve_node,
)

if TYPE_CHECKING:
    from rclpy.node import Node


def load_series(path: Path, source_topic: str, channel: str, gauge_offset: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """(t [s] from 0, p [Pa absolute]) from a bag's FluidPressure topic or a HYDAC export."""
    if path.is_dir() or path.suffix in (".mcap", ".db3"):
        from ..io.bagfile import read_fluid_pressure

        series = read_fluid_pressure(path.parent if path.suffix == ".mcap" else path,
                                     [source_topic] if source_topic else None)
        if not series:
            raise GraphError(f"pressure_replay_driver: {path} has no FluidPressure topic")
        t, p = next(iter(series.values()))
        return t - t[0] + (t[1] - t[0] if len(t) > 1 else 0.0), p
    from ..io.hydac import read_hydac

    m = read_hydac(path)
    chans = m.channels
    pick = [c for c in chans if channel in (c.info.name, c.info.label)] if channel else chans
    if not pick:
        raise GraphError(f"pressure_replay_driver: {path}: no channel {channel!r} (has "
                         f"{', '.join(c.info.name for c in chans)})")
    return np.asarray(m.time, dtype=float), np.asarray(pick[0].values, dtype=float) + gauge_offset


PARAMETERS = (
    ("file", "", "a bag (FluidPressure topic) or a HYDAC export (required)"),
    ("topic", "sensor/pressure", "the topic published (the emulator's)"),
    ("source_topic", "", "the bag's FluidPressure topic; empty: the first"),
    ("channel", "", "the HYDAC channel (name or label); empty: the first"),
    ("frame_id", "cylinder.p_a", "header.frame_id of the messages"),
    ("align", True, "wait for lockstep/start: the file's t = 0 is sim time 0"),
    ("start_timeout", 60.0, "s to wait for lockstep/start"),
    ("gauge_offset_pa", 0.0, "Pa added to the values (a gauge channel to absolute)"),
)


def body(_argv: Sequence[str]) -> int:
    return serve_node("pressure_replay_driver", replay)


def replay(node: Node, serve: Callable[[], None]) -> int:
    from sensor_msgs.msg import FluidPressure
    from std_msgs.msg import Float64

    par = declare_all(node, PARAMETERS)
    path = Path(str(par["file"]))
    topic = str(par["topic"])
    source_topic = str(par["source_topic"])
    channel = str(par["channel"])
    frame = str(par["frame_id"])
    align = bool(par["align"])
    timeout = float(par["start_timeout"])
    gauge = float(par["gauge_offset_pa"])
    serve()  # every parameter declared
    if not path.exists():
        raise GraphError(f"pressure_replay_driver: no file {path} (parameter 'file')")
    t, p = load_series(path, source_topic, channel, gauge)
    pub = node.create_publisher(FluidPressure, topic, qos.SENSOR_PUBLISH)
    t0 = time.time()
    if align:
        ws = RawWaitSet(node)
        sub = ws.add(Float64, topics.LOCKSTEP_START, qos.EXCHANGE)
        end = time.monotonic() + timeout
        while (data := ws.take(sub)) is None:
            if Stop.requested:
                raise Interrupted
            if time.monotonic() > end:
                raise GraphError(f"pressure_replay_driver: no {topics.LOCKSTEP_START} within "
                                 f"{timeout:g} s (start the graph with --realtime)")
            ws.wait_one(sub, 0.1)
        t0 = cdr.decode_float64(data)
    sent = 0
    lags = []
    for ti, pi in zip(t, p, strict=True):
        if Stop.requested:
            break
        delay = t0 + ti - time.time()
        if delay > 0:
            time.sleep(delay)
        pub.publish(cdr.fluid_pressure_cdr(round(ti * 1e9), float(pi), frame))
        lags.append(time.time() - t0 - ti)
        sent += 1
    print_summary({"node": "pressure_replay_driver", "file": str(path), "sent": sent,
                   "lag_p99_ms": float(np.percentile(lags, 99) * 1e3) if lags else None})
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("pressure_replay_driver", body, args, doc=__doc__, table=PARAMETERS)
