"""residual_monitor_node: live measured-vs-model pressure error, alarm on diagnostics.

    residual_monitor_node --ros-args -p config:=thesis_rig.yaml [-p sensor:=sensor]
        [-p measured_topic:=sensor/pressure] [-p warn_floors:=4.0 -p error_floors:=10.0]

Measured: ``sensor_msgs/FluidPressure`` on ``<sensor>/pressure``, from the transducer
emulator or from a real driver in its place, subscribed best effort (matches any driver).
Model: the high-rate batches of the signal that feeds the transducer in the config
(``cylinder/samples/p_a``, 10 kHz), run through the config's own transducer
(``physics.transducer.PressureTransducer``: the same lag, sensor effects, anti-alias FIR and
output rate) with its noise off and a 24-bit converter: what the modelled transducer would
read. The error ``measured - modelled reading`` [Pa] at each measured sample (linear between
the model's output samples) is published on ``residual/pressure_error``.

Stamps: the emulator's are sim time; a real driver's are wall-clock time, mapped to sim time
with the graph's ``lockstep/start`` (real-time mode; ``nodes.timebase``); the node logs which
it found, and warns loudly about stamps that match neither clock (they are set aside).

Alarm: the noise floor is the RMS difference between the configured transducer (noise,
quantisation) and the noise-free one on a steady input (computed by running both). Over the
last ``window_s`` the RMS error gives level OK, WARN above ``warn_floors`` noise floors, ERROR
above ``error_floors`` (or the absolute ``warn_pa`` / ``error_pa`` when set > 0), published
on ``diagnostics`` about twice a second and at the end; the summary holds the worst level.
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import GraphError
from .rosutil import RawWaitSet, Stop, declare_all, print_summary, run_main, serve_node
from .timebase import NEITHER, PENDING, StampClock

if TYPE_CHECKING:
    from rclpy.node import Node

    from ..physics.transducer import PressureTransducer

PARAMETERS = (
    ("config", "", "rig YAML (required): the transducer and the signal that feeds it"),
    ("overrides", "", "config overrides KEY=VALUE, ';' separated (as the graph's)"),
    ("sensor", "", "the pressure_transducer component; empty: the config's only one"),
    ("measured_topic", "", "FluidPressure topic; empty: <sensor>/pressure"),
    ("model_topic", "", "model sample batches; empty: the samples topic feeding <sensor>"),
    ("warn_floors", 4.0, "WARN above this many noise floors (window RMS)"),
    ("error_floors", 10.0, "ERROR above this many noise floors (window RMS)"),
    ("warn_pa", 0.0, "Pa; > 0: absolute WARN level instead of warn_floors"),
    ("error_pa", 0.0, "Pa; > 0: absolute ERROR level instead of error_floors"),
    ("window_s", 1.0, "s of sim time the RMS is taken over"),
    ("wall_tolerance_s", 10.0, "s: a stamp this close to the wall clock is a wall stamp"),
    ("stop_drain_s", 5.0, "s at most, after a stop, to wait for a driver still behind the "
                          "model's last sample"),
    ("stop_quiet_s", 1.0, "s of silence after which that driver is over"),
)

LEVEL_TEXT = ("ok", "pressure error high", "pressure error alarm")


def modelled_transducer(config: str, overrides: Sequence[str], sensor: str
                        ) -> tuple[PressureTransducer, PressureTransducer, str, str]:
    """(noise-free transducer, configured transducer, its name, the samples topic feeding
    it), both built from the config by ``build_rig``."""
    from ..sim.config import load_config
    from ..sim.rig import build_rig

    rig = build_rig(load_config(config, list(overrides)))
    sensors = [n for n, c in rig.components.items() if c.kind == "sensor"]
    if not sensor:
        if len(sensors) != 1:
            raise GraphError(f"residual_monitor: {config} has {len(sensors)} pressure "
                             f"transducers ({', '.join(sensors)}); set parameter 'sensor'")
        sensor = sensors[0]
    if sensor not in sensors:
        raise GraphError(f"residual_monitor: {config} has no pressure transducer {sensor!r} "
                         f"(has {', '.join(sensors) or 'none'})")
    feed = [s for s in rig.signals if s.samples and s.dst[0] == sensor]
    if not feed:
        raise GraphError(f"residual_monitor: {config}: transducer {sensor!r} is fed by no "
                         "model signal")
    clean = build_rig(load_config(config, [*overrides, f"{sensor}.noise_std=0",
                                           f"{sensor}.bits=24"])).components[sensor]
    clean.initialize(0.0)
    noisy = rig.components[sensor]
    return clean, noisy, sensor, topics.samples_topic(*feed[0].src)


def output_noise_floor(noisy: PressureTransducer, clean: PressureTransducer,
                       level_pa: float, seconds: float = 2.0) -> float:
    """RMS of (configured - noise-free) transducer output on a steady input at ``level_pa``:
    the noise floor of the reading, from the physics (noise, quantisation, FIR)."""
    noisy.initialize(0.0)
    clean.initialize(0.0)
    x = np.full(round(seconds * noisy.p.sample_rate), level_pa)
    _, a = noisy.process(x)
    _, b = clean.process(x)
    clean.initialize(0.0)
    skip = min(len(a) // 10, 20)
    return float(np.sqrt(np.mean((a[skip:] - b[skip:]) ** 2)))


def body(_argv: Sequence[str]) -> int:
    return serve_node("residual_monitor", monitor)


class Window:
    """Running RMS of the error over the last ``span`` seconds of sim time."""

    def __init__(self, span: float) -> None:
        self.span = span
        self.items: deque[tuple[float, float]] = deque()
        self.sq = 0.0

    def add(self, t: float, err: float) -> None:
        self.items.append((t, err))
        self.sq += err * err
        while self.items and self.items[0][0] < t - self.span:
            _, old = self.items.popleft()
            self.sq -= old * old

    @property
    def rms(self) -> float:
        return math.sqrt(max(self.sq, 0.0) / len(self.items)) if self.items else 0.0

    @property
    def peak(self) -> float:
        return max((abs(e) for _, e in self.items), default=0.0)


class ResidualCore:
    """The monitor's comparison, ROS-free: model batches in, measured samples (sim time)
    in, errors and alarm levels out. ``clean`` is the noise-free transducer that turns the
    model's high-rate samples into the reading at the output rate."""

    def __init__(self, clean: PressureTransducer, floor: float, warn: float, error: float,
                 window_s: float) -> None:
        self.clean = clean
        self.floor, self.warn, self.error = floor, warn, error
        self.out_rate = clean.p.output_rate
        self.model_t: list[float] = []
        self.model_p: list[float] = []
        self.model_count = 0
        self.model_origin: float | None = None
        self.model_next = 0.0
        self.model_gaps = 0
        self.pending: deque[tuple[float, float]] = deque()  # (sim time, p)
        self.win = Window(window_s)
        self.min_items = max(2, round(0.1 * window_s * self.out_rate))
        self.n = 0
        self.sq = 0.0
        self.max = 0.0
        self.worst = 0
        self.worst_rms = 0.0
        self.latest_t = 0.0

    def add_model(self, t_start: float, rate: float, values: np.ndarray) -> None:
        """One batch of the model's samples (``rate`` Hz, the step from ``t_start``)."""
        if self.model_origin is None:
            self.model_origin = t_start
        elif abs(t_start - self.model_next) > 0.5 / rate:
            # batches lost (the monitor fell more than the publisher's depth behind): the
            # modelled reading is discontinuous from here; counted and reported
            self.model_gaps += 1
        self.model_next = t_start + len(values) / rate
        clean = self.clean
        clean.input_samples["pressure"] = np.asarray(values, dtype=float)
        clean.step(t_start, len(values) / rate)
        for value in clean.samples["out"]:
            self.model_count += 1
            self.model_t.append(self.model_origin + self.model_count / self.out_rate)
            self.model_p.append(float(value))
        if len(self.model_t) > 200_000:  # keep memory bounded on long runs
            del self.model_t[:100_000], self.model_p[:100_000]

    def add_measured(self, t: float, p: float) -> None:
        self.pending.append((t, p))

    def level_of(self, rms: float) -> int:
        return 2 if rms > self.error else 1 if rms > self.warn else 0

    def model_at(self, t: float) -> float | None:
        mt, mp = self.model_t, self.model_p
        i = bisect.bisect_left(mt, t)
        if i >= len(mt):
            return None
        if mt[i] == t or i == 0:
            return mp[i]
        return mp[i - 1] + (mp[i] - mp[i - 1]) * (t - mt[i - 1]) / (mt[i] - mt[i - 1])

    def compare(self) -> list[float]:
        """Errors of the measured samples the model has reached, in order."""
        out = []
        while self.pending:
            t, p = self.pending[0]
            m = self.model_at(t)
            if m is None:
                if self.model_t and t < self.model_t[0]:
                    self.pending.popleft()  # before the model's first output
                    continue
                break
            self.pending.popleft()
            err = p - m
            out.append(err)
            self.win.add(t, err)
            self.latest_t = t
            self.n += 1
            self.sq += err * err
            self.max = max(self.max, abs(err))
            if len(self.win.items) >= self.min_items:
                rms = self.win.rms
                self.worst_rms = max(self.worst_rms, rms)
                self.worst = max(self.worst, self.level_of(rms))
        return out

    @property
    def rms(self) -> float | None:
        return math.sqrt(self.sq / self.n) if self.n else None


def residual_core(config: str, overrides: Sequence[str] = (), sensor: str = "", *,
                  warn_floors: float = 4.0, error_floors: float = 10.0, warn_pa: float = 0.0,
                  error_pa: float = 0.0, window_s: float = 1.0
                  ) -> tuple[ResidualCore, str, str]:
    """(the comparison, the transducer's name, the samples topic feeding it) from a config;
    levels from the noise floor unless ``warn_pa`` / ``error_pa`` > 0."""
    clean, noisy, sensor, model_topic = modelled_transducer(config, overrides, sensor)
    floor = output_noise_floor(noisy, clean, clean.p.reference_pressure
                               + 0.5 * clean.p.range_max)
    floor = max(floor, 1.0)  # Pa: a noise-free config still gets finite levels
    warn = warn_pa if warn_pa > 0 else warn_floors * floor
    error = error_pa if error_pa > 0 else error_floors * floor
    return ResidualCore(clean, floor, warn, error, window_s), sensor, model_topic


def monitor(node: Node, serve: Callable[[], None]) -> int:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import FluidPressure
    from std_msgs.msg import Float64, Float64MultiArray

    par = declare_all(node, PARAMETERS)
    serve()  # every parameter declared
    if not par["config"]:
        raise GraphError("residual_monitor: parameter 'config' (the rig YAML) is required")
    overrides = [s.strip() for s in str(par["overrides"]).split(";") if s.strip()]
    core, sensor, model_topic = residual_core(
        par["config"], overrides, par["sensor"], warn_floors=par["warn_floors"],
        error_floors=par["error_floors"], warn_pa=par["warn_pa"], error_pa=par["error_pa"],
        window_s=par["window_s"])
    measured = par["measured_topic"] or topics.pressure_topic(sensor)
    model_topic = par["model_topic"] or model_topic
    log = node.get_logger()
    log.info(f"comparing {node.resolve_topic_name(measured)} with the modelled {sensor} "
             f"reading of {node.resolve_topic_name(model_topic)}; noise floor "
             f"{core.floor:.1f} Pa, WARN above {core.warn:.1f} Pa, ERROR above "
             f"{core.error:.1f} Pa (window RMS)")
    ws = RawWaitSet(node)
    s_meas = ws.add(FluidPressure, measured, qos.SENSOR_SUBSCRIBE)
    s_model = ws.add(Float64MultiArray, model_topic, qos.EXCHANGE)
    s_start = ws.add(Float64, topics.LOCKSTEP_START, qos.EXCHANGE)
    pub = node.create_publisher(Float64, topics.RESIDUAL, qos.SENSOR_PUBLISH)
    diag = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
    print("HYDRIG_READY", flush=True)  # subscribed: the launcher starts the graph after this
    clock = StampClock(node.resolve_topic_name(measured), log.info, log.warning,
                       wall_tolerance_s=par["wall_tolerance_s"])
    held: list[tuple[int, float]] = []  # wall stamps waiting for lockstep/start
    last = time.monotonic()
    held_since = 0.0

    def report(final: bool = False) -> None:
        win = core.win
        level = core.level_of(win.rms)
        values = {"rms_pa": win.rms, "max_abs_pa": win.peak, "samples_in_window": len(win.items),
                  "samples_total": core.n, "window_s": win.span, "noise_floor_pa": core.floor,
                  "warn_pa": core.warn, "error_pa": core.error, "worst_level": core.worst,
                  "worst_window_rms_pa": core.worst_rms,
                  "stamps_sim": clock.counts["sim"], "stamps_wall": clock.counts["wall"],
                  "stamps_neither": clock.counts[NEITHER]}
        st = DiagnosticStatus(level=bytes([level]), name=f"{node.get_fully_qualified_name()}: "
                              "pressure", message=LEVEL_TEXT[level] + (" (final)" if final
                                                                       else ""),
                              hardware_id=f"{measured} vs modelled {sensor} ({model_topic})",
                              values=[KeyValue(key=k, value=f"{v:.6g}") for k, v in
                                      values.items()])
        msg = DiagnosticArray(status=[st])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(core.latest_t * 1e9),
                                                                1_000_000_000)
        diag.publish(msg)

    def take_measured(stamp_ns: int, p: float) -> None:
        horizon = core.model_t[-1] if core.model_t else 0.0
        kind, sim_ns = clock.classify(stamp_ns, time.time(), horizon)
        if kind == PENDING:
            held.append((stamp_ns, p))
        elif kind != NEITHER:
            core.add_measured(sim_ns * 1e-9, p)

    def poll() -> bool:
        """Take what has arrived, compare; True if anything came."""
        nonlocal held_since
        got = False
        while (data := ws.take(s_start)) is not None:
            clock.set_start(cdr.decode_float64(data))
            for stamp_ns, p in held:
                take_measured(stamp_ns, p)
            held.clear()
        while (data := ws.take(s_model)) is not None:
            got = True
            batch = cdr.SampleBatchCodec.decode(data)
            core.add_model(batch.t_start, batch.rate, batch.values)
        while (data := ws.take(s_meas)) is not None:
            got = True
            stamp, _, p, _ = cdr.decode_fluid_pressure(data)
            take_measured(stamp, p)
        if held and not held_since:
            held_since = time.monotonic()
        elif held and time.monotonic() - held_since > 5.0:
            log.warning(f"{len(held)} wall-clock-stamped message(s) on {measured} and no "
                        f"{topics.LOCKSTEP_START} yet: start the graph in real time "
                        "(--realtime) so wall time can be mapped to sim time")
            held_since = time.monotonic()
        for err in core.compare():
            pub.publish(cdr.float64_cdr(err))
        return got

    while not Stop.requested:
        got = poll()
        now = time.monotonic()
        if now - last > 0.5:
            last = now
            report()
        if not got:
            ws.wait(0.1)
    # stopped: take what has arrived, and wait (bounded) for a driver still behind the
    # model's last sample (one that started late and catches up on its backlog)
    start = quiet = time.monotonic()
    while time.monotonic() - start < par["stop_drain_s"]:
        if poll():
            quiet = time.monotonic()
        elif (not core.model_t or time.monotonic() - quiet > par["stop_quiet_s"]
              or (core.pending[-1][0] if core.pending else core.latest_t)
              >= core.model_t[-1] - 1.5 / core.out_rate):
            break
        else:
            ws.wait(0.05)
    report(final=True)
    print_summary({"node": "residual_monitor", "samples": core.n, "rms_pa": core.rms,
                   "max_abs_pa": core.max, "noise_floor_pa": core.floor, "warn_pa": core.warn,
                   "error_pa": core.error, "worst_level": LEVEL_TEXT[core.worst],
                   "worst_window_rms_pa": core.worst_rms, "stamps": dict(clock.counts),
                   "model_gaps": core.model_gaps,
                   "measured": node.resolve_topic_name(measured),
                   "model": node.resolve_topic_name(model_topic),
                   "qos_events": node.qos_report.events if hasattr(node, "qos_report") else []})
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("residual_monitor_node", body, args, doc=__doc__, table=PARAMETERS)
