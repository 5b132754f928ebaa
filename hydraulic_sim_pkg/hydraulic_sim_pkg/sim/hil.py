"""Seed 004 figures of a HIL testbed run: supply-pressure step and disturbance rejection, and
the flow loop's tracking bandwidth.

- **Step response** of the supply pressure to the set-point step (``pressure_controller``):
  rise time 10-90 %, overshoot (peak over the final value, % of the step), settling time
  into +-2 % of the step (``physics.servo.settling_time``), measured at the pump port.
- **Disturbance rejection**: at each later change of the test valve's command (a change of
  its conductance, seed 004 Fig. 20), the largest deviation from the set point and the time
  back within 2 % of the step size.
- **Flow-tracking bandwidth** of each ``flow_controller`` and the ``variable_pump`` it
  commands (seed 004, eq. 3, Fig. 22): the two components taken from the rig and driven by
  a multi-sine flow reference (0.25 Hz apart up to 10 Hz, Schroeder phases, 5 % of the
  pump's flow) at a constant port pressure; gain and phase of the delivered flow over the
  reference by a DFT over whole periods; the -3 dB frequency interpolated on the gain, and
  the phase there. Beside it, the seed's fitted G_Q (eq. 3, Td = 0.07 s): its magnitude
  falls to -3 dB only at 8.6 Hz, where its dead time has turned the phase by -350 deg; the
  seed reports control "with reasonable accuracy at frequencies below about 3 Hz", where
  the 70 ms delay alone is -76 deg.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from ..physics.servo import settling_time
from .runner import Result

SEED_BANDWIDTH_HZ = 3.0  # seed 004, concluding remarks


def seed_flow_response(f_hz: np.ndarray, dead_time: float = 0.07) -> np.ndarray:
    """G_Q(j 2 pi f) of seed 004, eq. 3."""
    s = 2j * np.pi * np.asarray(f_hz) / 68.9
    return np.exp(-dead_time * 2j * np.pi * np.asarray(f_hz)) / (s ** 3 + 3.23 * s ** 2
                                                                  + 1.92 * s + 1.0)


def _bandwidth(f: np.ndarray, g: np.ndarray) -> tuple[float | None, float | None]:
    """(-3 dB frequency, phase there in degrees) of the complex response ``g`` at ``f``."""
    mag = 20.0 * np.log10(np.abs(g))
    below = np.flatnonzero(mag < -3.0103)
    if below.size == 0 or below[0] == 0:
        return None, None
    i = int(below[0])
    w = (-3.0103 - mag[i - 1]) / (mag[i] - mag[i - 1])
    f3 = float(f[i - 1] + w * (f[i] - f[i - 1]))
    ph = np.unwrap(np.angle(g))
    return f3, float(np.degrees(ph[i - 1] + w * (ph[i] - ph[i - 1])))


def step_response(t: np.ndarray, y: np.ndarray, t_step: float, y0: float, y1: float,
                  t_end: float) -> dict[str, float | None]:
    """Rise time (10-90 %), overshoot (% of the step), 2 % settling time after ``t_step``."""
    sel = (t >= t_step) & (t <= t_end)
    ts, ys = t[sel] - t_step, y[sel]
    if ts.size == 0:  # the run ends before the step (a short --duration): nothing to measure
        return {"rise_time_s": None, "overshoot_pct": None, "settling_time_s": None,
                "final_error_pct": None}
    span = y1 - y0
    frac = (ys - y0) / span

    def first(level: float) -> float | None:
        idx = np.flatnonzero(frac >= level)
        if idx.size == 0:
            return None
        i = int(idx[0])
        if i == 0:
            return float(ts[0])
        w = (level - frac[i - 1]) / (frac[i] - frac[i - 1])
        return float(ts[i - 1] + w * (ts[i] - ts[i - 1]))

    t10, t90 = first(0.1), first(0.9)
    settle = settling_time(ts, frac, band=0.02, final=1.0)
    return {"rise_time_s": None if t10 is None or t90 is None else t90 - t10,
            "overshoot_pct": float(100.0 * max(frac.max() - 1.0, 0.0)),
            "settling_time_s": None if not math.isfinite(settle) else settle,
            "final_error_pct": float(100.0 * (frac[-1] - 1.0))}


def flow_loop_response(rig, controller: str, pump: str, pressure: float = 10e6 + 101325.0,
                       f_max: float = 10.0, df: float = 0.25, settle: float = 2.0
                       ) -> dict[str, Any]:
    """Frequency response of ``controller`` + ``pump`` (copies of the rig's) to a multi-sine
    flow reference at a constant port pressure (module docstring)."""
    ctrl = copy.deepcopy(rig.components[controller])
    pmp = copy.deepcopy(rig.components[pump])
    h = rig.exchange_step
    port = pmp.port
    port.connected, port.zc, port.c = True, 1e6, pressure  # a stiff line held at `pressure`
    ctrl.initialize(0.0)
    pmp.initialize(0.0)
    sign = 1.0 if ctrl.p.sign >= 0.0 else -1.0
    freqs = np.arange(df, f_max + 1e-9, df)
    phases = -np.pi * np.arange(1, freqs.size + 1) ** 2 / freqs.size  # Schroeder
    q_full = pmp.p.speed / (2.0 * math.pi) * pmp.p.max_displacement
    q_mean = 0.3 * q_full
    amp = 0.05 * q_full / math.sqrt(freqs.size / 2.0)
    window = 1.0 / df
    n = round((settle + window) / h)
    t = np.arange(n) * h
    ref = q_mean + amp * np.sum(np.sin(2 * np.pi * freqs[:, None] * t[None, :]
                                       + phases[:, None]), axis=0)
    out = sign * ctrl.drive(pmp, ref, pressure, h)
    sel = t >= settle
    tt = t[sel]
    basis = np.exp(-2j * np.pi * freqs[:, None] * tt[None, :])
    g = (basis @ (out[sel] - out[sel].mean())) / (basis @ (ref[sel] - ref[sel].mean()))
    # the reference reaches the controller one exchange step late, as a signal in the rig
    f3, ph3 = _bandwidth(freqs, g)
    f_seed, ph_seed = _bandwidth(np.linspace(0.05, 10.0, 2000),
                                 seed_flow_response(np.linspace(0.05, 10.0, 2000)))
    return {"bandwidth_hz": f3, "phase_at_bandwidth_deg": ph3,
            "seed_bandwidth_hz": SEED_BANDWIDTH_HZ,
            "seed_G_Q_bandwidth_hz": f_seed, "seed_G_Q_phase_deg": ph_seed,
            "frequencies_hz": freqs.tolist(), "gain_db": (20 * np.log10(np.abs(g))).tolist(),
            "phase_deg": np.degrees(np.unwrap(np.angle(g))).tolist()}


def summarize(res: Result) -> dict[str, Any]:
    """The ``hil`` block of ``hydrig simulate --json``: per pressure controller the set-point
    step's response and, per disturbance (a command change after the step), its window from
    the change (``time_s``) to the next change or the run's end (``until_s``)."""
    rig = res.rig
    out: dict[str, Any] = {}
    t = res.t
    ctrls = [n for n, c in rig.components.items() if c.kind == "pressure_controller"]
    for name in ctrls:
        c = rig.components[name]
        sig = next((s for s in rig.signals if s.dst == (name, "pressure")), None)
        pump = next((s.dst[0] for s in rig.signals if s.src == (name, "displacement_command")),
                    None)
        if pump is None:
            continue
        p = res[f"{pump}.p"]
        t_step = c.p.step_time
        cmd_changes = []
        for key in res.signals:
            if key.endswith(".u"):
                u = res.signals[key]
                idx = np.flatnonzero(np.abs(np.diff(u)) > 1e-9)
                cmd_changes += [float(t[i]) for i in idx if t[i] > t_step + 1.0]
        # the run's end, not the record's: a decimated record (``--record-every``) can
        # end up to N - 1 exchange steps before it
        t_run = res.duration
        t_end = min(cmd_changes) if cmd_changes else t_run
        step = step_response(t, p, t_step, c.p.setpoint_before, c.p.setpoint, t_end)
        dist = []
        span = c.p.setpoint - c.p.setpoint_before
        times = sorted({round(x, 6) for x in cmd_changes})
        for i, t0 in enumerate(times):
            t1 = times[i + 1] if i + 1 < len(times) else t_run
            sel = (t >= t0) & (t <= t1)
            dev = p[sel] - c.p.setpoint
            j = int(np.argmax(np.abs(dev)))
            out_of_band = np.flatnonzero(np.abs(dev) > 0.02 * abs(span))
            back = None
            if out_of_band.size and out_of_band[-1] + 1 < dev.size:
                back = float(t[sel][out_of_band[-1] + 1] - t0)
            dist.append({"time_s": t0, "until_s": t1, "peak_deviation_MPa": float(dev[j] / 1e6),
                         "peak_deviation_pct": float(100 * dev[j] / span),
                         "recovery_time_s": back})
        kp, ki, kd = c.gains(c.p.critical_gain_high)
        out[name] = {"step": step, "disturbances": dist, "sensed_by": sig.src[0] if sig else None,
                     "gains_high": {"Kp": kp, "Ki": ki, "Kd": kd},
                     "stable": bool(np.all(np.isfinite(p)) and step["settling_time_s"]
                                    is not None)}
    bws = {}
    for name, c in rig.components.items():
        if c.kind == "flow_controller":
            pump = next((s.dst[0] for s in rig.signals
                         if s.src == (name, "displacement_command")), None)
            if pump is not None:
                bws[name] = flow_loop_response(rig, name, pump)
    if bws:
        first = next(iter(bws.values()))
        out["flow_loops"] = {k: {kk: vv for kk, vv in v.items()
                                 if kk not in ("frequencies_hz", "gain_db", "phase_deg")}
                             for k, v in bws.items()}
        out["bandwidth_hz"] = first["bandwidth_hz"]
        out["phase_at_bandwidth_deg"] = first["phase_at_bandwidth_deg"]
    return out
