"""Which clock a message's stamp is on, and the sim time it stands for (ROS-free).

The graph's own messages carry **sim time** in ``header.stamp`` (``k * exchange_step``, from
0). A real sensor driver stamps with the **wall clock** (Unix epoch) at acquisition. In
real-time mode the clock master publishes ``lockstep/start``: the wall time ``t0`` of sim
time 0, so a wall stamp ``s`` stands for sim time ``s - t0``. :class:`StampClock` tells the
two apart per topic:

- wall: ``|s - now| <= wall_tolerance_s`` (a driver's clock within seconds of this machine's);
  mapped with ``t0`` once it is known (until then: ``PENDING``);
- sim: ``-sim_slack_s <= s <= horizon + sim_slack_s``, the horizon being the latest sim time
  the caller has seen (or, in real time, ``now - t0``);
- anything else matches neither clock (a driver stamping with the monotonic clock, a clock
  hours off, a zero stamp long after the start): ``NEITHER``, and the caller warns loudly.

Each topic's clock is logged once, when first seen, with the mapping used.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

SIM = "sim"
WALL = "wall"
PENDING = "pending"
NEITHER = "neither"


@dataclass
class StampClock:
    """Classifies and maps the stamps of one topic; ``log(text)`` reports what it decided."""

    topic: str
    log: Callable[[str], None]
    warn: Callable[[str], None]
    wall_tolerance_s: float = 10.0
    sim_slack_s: float = 10.0
    warn_every_s: float = 5.0
    t0_ns: int | None = None  # wall time of sim time 0 [ns since the epoch]
    counts: dict[str, int] = field(default_factory=lambda: {SIM: 0, WALL: 0, NEITHER: 0})
    _seen: set[str] = field(default_factory=set)
    _last_warn: float = -1e18

    def set_start(self, t0_s: float) -> None:
        self.t0_ns = round(t0_s * 1e9)

    def classify(self, stamp_ns: int, now_s: float, sim_horizon_s: float) -> tuple[str, int]:
        """(clock, sim time [ns]) of a stamp; the sim time is 0 for PENDING and NEITHER."""
        s = stamp_ns * 1e-9
        if abs(s - now_s) <= self.wall_tolerance_s:
            if self.t0_ns is None:
                return PENDING, 0
            self._first(WALL, f"stamps on {self.topic} are wall-clock time: mapped to sim time "
                              f"as stamp - lockstep/start (t0 = {self.t0_ns * 1e-9:.6f} s "
                              "since the epoch)")
            self.counts[WALL] += 1
            return WALL, stamp_ns - self.t0_ns
        horizon = sim_horizon_s
        if self.t0_ns is not None:
            horizon = max(horizon, now_s - self.t0_ns * 1e-9)
        if -self.sim_slack_s <= s <= horizon + self.sim_slack_s:
            self._first(SIM, f"stamps on {self.topic} are sim time (used as they are)")
            self.counts[SIM] += 1
            return SIM, stamp_ns
        self.counts[NEITHER] += 1
        if now_s - self._last_warn >= self.warn_every_s:
            self._last_warn = now_s
            self.warn(f"stamps on {self.topic} match neither clock: stamp {s:.6f} s is not "
                      f"within {self.wall_tolerance_s:g} s of the wall clock ({now_s:.6f} s) "
                      f"nor within the run's sim time (0 .. {horizon:.3f} s); "
                      f"{self.counts[NEITHER]} message(s) so far set aside (is the driver "
                      "stamping with the wall clock, and this machine's clock right?)")
        return NEITHER, 0

    def _first(self, kind: str, text: str) -> None:
        if kind not in self._seen:
            self._seen.add(kind)
            self.log(text)
