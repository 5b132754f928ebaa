"""QoS profiles of the contract (after REP-2003).

- Sensor drivers (the transducer emulator, a real driver, the bag player) publish with the
  system default policies: reliable, volatile (``SENSOR_PUBLISH``), with a depth of 1000
  instead of 10 so that a recorder taking 1 kHz streams loses nothing.
- Consumers of sensor data (the residual monitor, plots) subscribe with the sensor-data
  profile: best effort, volatile (``SENSOR_SUBSCRIBE``; depth raised to 5000 so a 1 kHz stream
  survives a consumer's stall, or a driver's burst, of up to 5 s: with 100, the residual
  monitor beside a real-time graph on a busy 2-core machine lost 5-40 % of the samples of a
  driver that caught up on a 1-2 s backlog; 1000 still lost some). Best effort matches both
  reliable and best-effort publishers, so a consumer never blocks or loses the match.
- The co-simulation exchange (``<component>/ports``, ``<component>/samples/<signal>``,
  ``lockstep/start``) is reliable, transient local, keep last 1000 (``EXCHANGE``): no message
  may be lost in lockstep, a node that joins late still gets every step it missed (a node
  runs at most ``LOCKSTEP_WINDOW`` steps ahead of its slowest consumer, far below the depth),
  and an observer (recorder) that starts a little late still sees the run from step 1.
- ``/clock`` is reliable, volatile, keep last 1000 (``CLOCK``), what ``use_sim_time`` nodes
  subscribe with.
- ``diagnostics`` uses the system default profile (``DIAGNOSTICS``).
- ``recorder/progress`` is reliable, transient local, keep last 1 (``PROGRESS``); the
  recorder subscribes to everything with KEEP_ALL history (``keep_all``).
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

EXCHANGE_DEPTH = 1000
LOCKSTEP_WINDOW = 100  # steps a producer may run ahead of a consumer that does not feed back

EXCHANGE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=EXCHANGE_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

SENSOR_PUBLISH = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

SENSOR_SUBSCRIBE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

DIAGNOSTICS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# the recorder's progress (``recorder/progress``): the latest step it holds on every stream;
# keep last 1, transient local, so a node that looks late still sees where it is
PROGRESS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# steps a lockstep node may run ahead of the recorder's progress (back-pressure): with the
# producer-consumer window on top still below the publishers' depth of 1000 (at most one
# message per step on every recorded stream), and as much slack as that leaves for a
# recorder that a loaded machine holds up for a moment
RECORD_WINDOW = EXCHANGE_DEPTH - 2 * LOCKSTEP_WINDOW


def keep_all(profile: QoSProfile) -> QoSProfile:
    """``profile`` with KEEP_ALL history: what the recorder subscribes with, so its reader
    queue never drops (with back-pressure on the lockstep the writers' depth is never
    reached either)."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=profile.depth,
                      reliability=profile.reliability, durability=profile.durability)


PROFILES: dict[str, QoSProfile] = {
    "exchange": EXCHANGE,
    "sensor_publish": SENSOR_PUBLISH,
    "sensor_subscribe": SENSOR_SUBSCRIBE,
    "clock": CLOCK,
    "diagnostics": DIAGNOSTICS,
    "progress": PROGRESS,
}
