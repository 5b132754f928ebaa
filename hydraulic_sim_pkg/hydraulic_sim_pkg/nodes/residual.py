"""residual_monitor_node: live model-vs-measured pressure error, alarm on /diagnostics.

    residual_monitor_node --ros-args -p config:=thesis_rig.yaml
        [-p measured_topic:=sensor/pressure -p model_topic:=cylinder/ports -p model_name:=p_a]
        [-p warn_pa:=5e5 -p error_pa:=2e6 -p window_s:=1.0]

Measured: ``sensor_msgs/FluidPressure`` (the transducer emulator or a real driver), model: the
``JointState`` entry ``model_name`` (a scalar output, in ``position``) of ``model_topic``;
both subscribed with sensor-data QoS. With ``config`` the defaults come from the rig (the
transducer and the signal that feeds it). Each measured sample is paired with the model at
its stamp (linear between exchange steps; held until the model has got there), and the error
``measured - model`` [Pa] is published on ``residual/pressure_error``. About twice a second a
DiagnosticStatus reports the RMS and max |error| over the last ``window_s`` seconds, level
OK / WARN (RMS > warn_pa) / ERROR (RMS > error_pa).
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64

from hydraulic_msgs_py import cdr, qos, topics

from ..errors import GraphError
from .rosutil import RawWaitSet, Stop, fixed_declarer, print_summary, run_main, serve_node

if TYPE_CHECKING:
    from rclpy.node import Node


def defaults_from_config(path: str) -> tuple[str, str, str]:
    from ..sim.config import load_config
    from ..sim.rig import build_rig

    rig = build_rig(load_config(path))
    for s in rig.signals:
        if s.samples and rig.components[s.dst[0]].kind == "sensor":
            return topics.pressure_topic(s.dst[0]), topics.ports_topic(s.src[0]), s.src[1]
    raise GraphError(f"residual_monitor: {path} has no pressure transducer fed by a model "
                     "signal; set measured_topic, model_topic and model_name")


def body(_argv: Sequence[str]) -> int:
    return serve_node("residual_monitor", monitor)


def monitor(node: Node, serve: Callable[[], None]) -> int:
    par = fixed_declarer(node)
    config = str(par("config", "").value)
    measured, model, name = (defaults_from_config(config) if config
                             else ("sensor/pressure", "cylinder/ports", "p_a"))
    measured = str(par("measured_topic", measured).value)
    model = str(par("model_topic", model).value)
    name = str(par("model_name", name).value)
    warn = float(par("warn_pa", 5.0e5).value)
    error = float(par("error_pa", 2.0e6).value)
    window = float(par("window_s", 1.0).value)
    serve()  # every parameter declared
    ws = RawWaitSet(node)
    s_meas = ws.add(FluidPressure, measured, qos.SENSOR_SUBSCRIBE)
    s_model = ws.add(JointState, model, qos.SENSOR_SUBSCRIBE)
    pub = node.create_publisher(Float64, topics.RESIDUAL, qos.SENSOR_PUBLISH)
    diag = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
    model_t: list[float] = []
    model_p: list[float] = []
    pending: deque[tuple[float, float]] = deque()
    recent: deque[tuple[float, float]] = deque()  # (t, error)
    total = {"n": 0, "sq": 0.0, "max": 0.0}
    index: int | None = None
    last = time.monotonic()

    def model_at(t: float) -> float | None:
        i = bisect.bisect_left(model_t, t)
        if i >= len(model_t):
            return None
        if model_t[i] == t or i == 0:
            return model_p[i]
        t0, t1 = model_t[i - 1], model_t[i]
        return model_p[i - 1] + (model_p[i] - model_p[i - 1]) * (t - t0) / (t1 - t0)

    def report(final: bool = False) -> None:
        errs = [e for _, e in recent]
        rms = math.sqrt(sum(e * e for e in errs) / len(errs)) if errs else 0.0
        peak = max((abs(e) for e in errs), default=0.0)
        level = (DiagnosticStatus.ERROR if rms > error else
                 DiagnosticStatus.WARN if rms > warn else DiagnosticStatus.OK)
        text = {DiagnosticStatus.OK: "ok", DiagnosticStatus.WARN: "pressure error high",
                DiagnosticStatus.ERROR: "pressure error alarm"}[level]
        values = {"rms_pa": rms, "max_abs_pa": peak, "samples_in_window": len(errs),
                  "samples_total": total["n"], "window_s": window, "warn_pa": warn,
                  "error_pa": error}
        st = DiagnosticStatus(level=level, name="residual_monitor: pressure",
                              message=text + (" (final)" if final else ""),
                              hardware_id=f"{measured} vs {model}[{name}]",
                              values=[KeyValue(key=k, value=f"{v:.6g}") for k, v in
                                      values.items()])
        diag.publish(DiagnosticArray(status=[st]))

    while not Stop.requested:
        got = False
        while (data := ws.take(s_model)) is not None:
            got = True
            msg = cdr.decode_joint_state(data)
            if index is None:
                if name not in msg.name:
                    raise GraphError(f"residual_monitor: {model} has no entry {name!r} "
                                     f"(has {', '.join(msg.name)})")
                index = msg.name.index(name)
            t = msg.stamp_ns * 1e-9
            if not model_t or t > model_t[-1]:
                model_t.append(t)
                model_p.append(msg.position[index])
        while (data := ws.take(s_meas)) is not None:
            got = True
            stamp, _, p, _ = cdr.decode_fluid_pressure(data)
            pending.append((stamp * 1e-9, p))
        while pending:
            t, p = pending[0]
            m = model_at(t)
            if m is None:
                break
            pending.popleft()
            err = p - m
            pub.publish(cdr.float64_cdr(err))
            recent.append((t, err))
            total["n"] += 1
            total["sq"] += err * err
            total["max"] = max(total["max"], abs(err))
        while recent and recent[0][0] < recent[-1][0] - window:
            recent.popleft()
        if len(model_t) > 200_000:  # keep memory bounded on long runs
            del model_t[:100_000], model_p[:100_000]
        now = time.monotonic()
        if now - last > 0.5:
            last = now
            report()
        if not got:
            ws.wait(0.1)
    report(final=True)
    n = total["n"]
    print_summary({"node": "residual_monitor", "samples": n,
                   "rms_pa": math.sqrt(total["sq"] / n) if n else None,
                   "max_abs_pa": total["max"], "measured": measured,
                   "model": f"{model}[{name}]"})
    return 0


def main(args: Sequence[str] | None = None) -> int:
    return run_main("residual_monitor_node", body, args)
