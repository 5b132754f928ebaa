"""Convert a HYDAC measurement to a rosbag2 (MCAP) that ``ros2 bag play`` reads.

Each mapped pressure channel becomes ``sensor_msgs/msg/FluidPressure`` on
``/<signal>/pressure``: ``fluid_pressure`` in Pa **absolute** (a gauge reading, i.e. any
pressure unit not marked absolute such as bar or psi from an HSI transducer, gets
``units.P_ATM`` = 101325 Pa added), ``variance`` 0 (unknown), ``header.frame_id`` the signal
name, ``header.stamp`` the logger time. Every other mapped channel becomes
``std_msgs/msg/Float64`` (SI value) on ``/<signal>``, stamped in the bag only.

Logger time: the header's start time (taken as UTC, since the logger's clock has no zone)
plus the sample's time; a file without a start time starts at 0 ns.
"""

from __future__ import annotations

import calendar
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import units
from ..errors import BagError
from .bagfile import FLOAT64, FLUID_PRESSURE, BagWriter, float64_cdr, fluid_pressure_cdr
from .channel_map import ChannelMap, map_channels
from .hydac_model import Measurement

__all__ = ["BagTopic", "measurement_to_bag", "stamps_ns"]


@dataclass(frozen=True)
class BagTopic:
    """A topic written: its name, message type, logger channel and message count."""

    topic: str
    msgtype: str
    channel: str
    signal: str
    count: int


def stamps_ns(measurement: Measurement) -> np.ndarray:
    """Logger time of every sample as int64 nanoseconds since the Unix epoch (start as UTC)."""
    base = 0
    if measurement.start_time is not None:
        st = measurement.start_time
        base = calendar.timegm(st.timetuple()) * 1_000_000_000 + st.microsecond * 1000
    stamps = base + np.round(measurement.time * 1e9).astype(np.int64)
    if stamps.size and stamps[0] < 0:
        raise BagError(f"{measurement.path}: time stamps before 1970 cannot go into a bag")
    return stamps


def measurement_to_bag(
    measurement: Measurement, bag_path: str | Path, channel_map: ChannelMap
) -> list[BagTopic]:
    """Write the mapped channels of ``measurement`` to a new bag at ``bag_path``."""
    mapped = map_channels(channel_map, measurement)
    stamps = stamps_ns(measurement)
    series: list[tuple[str, list[bytes]]] = []
    topics: list[BagTopic] = []
    for m in mapped:
        info = m.channel.info
        if info.is_pressure:
            topic = f"/{m.signal}/pressure"
            p_abs = m.channel.values + units.P_ATM if info.is_gauge else m.channel.values
            series.append((topic, fluid_pressure_cdr(stamps, p_abs, m.signal)))
            msgtype = FLUID_PRESSURE
        else:
            topic = f"/{m.signal}"
            series.append((topic, float64_cdr(m.channel.values)))
            msgtype = FLOAT64
        topics.append(BagTopic(topic, msgtype, info.label, m.signal, int(stamps.size)))
    with BagWriter(bag_path) as bag:
        for t in topics:
            bag.add_connection(t.topic, t.msgtype)
        stamp_list = stamps.tolist()
        for i, stamp in enumerate(stamp_list):  # time order across topics, as recorded
            for topic, msgs in series:
                bag.write_raw(topic, stamp, msgs[i])
    return topics
