"""Run metrics: the figures an engineer reads off a run (all from a :class:`Result`).

Pressures are reported in bar *gauge* (``p - p_atm``), as a transducer and the thesis read
them; times in s; velocities in m/s. Extension time: from the first non-zero valve command to
the first time the piston is within ``end_tolerance`` of the full stroke.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..units import P_ATM
from .runner import Result


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def command_start(res: Result) -> float:
    """Time of the first non-zero valve command [s] (0 when there is no command)."""
    for key, arr in res.signals.items():
        if key.endswith(".u"):
            i = _first(np.abs(arr) > 1e-9)
            if i is not None:
                return float(res.t[max(i - 1, 0)])
    return 0.0


def travel_times(res: Result, cyl: str, stroke: float, end_tolerance: float = 1e-3
                 ) -> dict[str, float | None]:
    """Extension time (and retraction time when it comes back) of cylinder ``cyl``."""
    t, x = res.t, res.signals[f"{cyl}.x"]
    t0 = command_start(res)
    i_out = _first((x >= stroke - end_tolerance) & (t >= t0))
    out: dict[str, float | None] = {"extension_time_s": None, "retraction_time_s": None}
    if i_out is not None:
        out["extension_time_s"] = float(t[i_out] - t0)
        # retraction: the first later time the piston leaves the end and returns to zero
        moving_back = _first((t > t[i_out]) & (x < stroke - 2 * end_tolerance))
        if moving_back is not None:
            i_in = _first((t > t[moving_back]) & (x <= end_tolerance))
            if i_in is not None:
                t_start = float(t[moving_back - 1])
                u = [a for k, a in res.signals.items() if k.endswith(".u")]
                if u:  # retraction starts when the command turns negative
                    j = _first((u[0] < 0.0) & (t <= t[moving_back]))
                    if j is not None:
                        t_start = float(t[max(j - 1, 0)])
                out["retraction_time_s"] = float(t[i_in] - t_start)
    return out


def buildup_delay(res: Result, key: str, rise: float = 0.5e5) -> float | None:
    """Time from the command to the first rise of ``key`` by ``rise`` Pa above its start."""
    t0 = command_start(res)
    p = res.signals[key]
    i = _first((res.t >= t0) & (p > p[0] + rise))
    return None if i is None else float(res.t[i] - t0)


def median(x: np.ndarray) -> float:
    """``np.median`` of a 1-D array, to the bit (the middle value, or the mean of the two
    middle values as ``np.mean`` computes it: their sum halved; nan if any is nan), without
    its import of ``numpy.ma`` (~10 ms of a ``hydrig simulate``)."""
    s = np.sort(x)
    n = s.size
    if n == 0 or np.isnan(s[-1]):
        return float("nan")
    return float(s[n // 2]) if n % 2 else float((s[n // 2 - 1] + s[n // 2]) / 2.0)


def summarize(res: Result) -> dict[str, Any]:
    """Every metric that applies to this rig's components."""
    rig = res.rig
    out: dict[str, Any] = {
        "rig": rig.name,
        "config": rig.config.source,
        "config_hash": rig.config.digest(),
        "enabled_effects": rig.config.enabled_effects(),
        "duration_s": res.duration,  # not t[-1]: a decimated record may end before
        "exchange_step_s": rig.exchange_step,
        "wall_time_s": float(f"{res.wall_time:.4g}"),  # a millisecond run keeps 4 digits
        "real_time_factor": round(res.duration / res.wall_time, 2) if res.wall_time else None,
        "pressure_extremes_bar": {},
    }
    for key, arr in sorted(res.signals.items()):
        port_effort = key.endswith(".e") and key.count(".") == 2
        comp = rig.components.get(key.split(".")[0])
        if port_effort and comp is not None and comp.ports[key.split(".")[1]].domain == \
                "hydraulic":
            port = key[:-2]
            out["pressure_extremes_bar"][port] = {
                "min": round(float(arr.min() - P_ATM) / 1e5, 4),
                "max": round(float(arr.max() - P_ATM) / 1e5, 4),
            }
    for name, comp in rig.components.items():
        if comp.kind in ("cylinder", "telescopic"):
            stroke = comp.p.stroke if comp.kind == "cylinder" else comp.stages.stroke
            out.update(travel_times(res, name, stroke))
            v = res.signals[f"{name}.v"]
            out["velocity_extremes_m_s"] = {"min": round(float(v.min()), 5),
                                            "max": round(float(v.max()), 5)}
            x = res.signals[f"{name}.x"]
            # steady speed: median velocity while x is between 25 % and 75 % of the stroke
            mid = (x > 0.25 * stroke) & (x < 0.75 * stroke)
            out["steady_speed_m_s"] = round(median(v[mid]), 6) if mid.any() else 0.0
            out["final_position_m"] = round(float(x[-1]), 6)
            out["pressure_buildup_delay_s"] = buildup_delay(res, f"{name}.p_a")
            pa = res.signals[f"{name}.p_a"]
            out["chamber_pressure_bar"] = {
                "a_min": round(float(pa.min() - P_ATM) / 1e5, 3),
                "a_max": round(float(pa.max() - P_ATM) / 1e5, 3),
            }
            if comp.kind == "cylinder":
                pb = res.signals[f"{name}.p_b"]
                out["chamber_pressure_bar"].update(
                    b_min=round(float(pb.min() - P_ATM) / 1e5, 3),
                    b_max=round(float(pb.max() - P_ATM) / 1e5, 3))
                out["cavity_volume_m3"] = comp.cavity_volume
        if comp.kind == "sensor":
            s = res.samples.get(f"{name}.out")
            if s is not None and s.size:
                out["sensor_bar"] = {"min": round(float(s.min() - P_ATM) / 1e5, 3),
                                     "max": round(float(s.max() - P_ATM) / 1e5, 3),
                                     "output_rate_hz": comp.p.output_rate,
                                     "samples": int(s.size)}
        if comp.kind == "impact":
            f = res.signals[f"{name}.contact_force"]
            vp = res.signals[f"{name}.plate_v"]
            out["impact"] = {
                "peak_contact_force_N": float(max(comp.peak_force, f.max())),
                "contacts": comp.contacts,
                "plate_velocity_m_s": {"min": round(float(vp.min()), 4),
                                       "max": round(float(vp.max()), 4)},
                "energy_balance_error": float(np.max(np.abs(
                    res.signals[f"{name}.energy_error"]))),
            }
        if comp.kind == "pump":
            q = res.signals[f"{name}.q_relief"]
            out["relief_flow_max_lpm"] = round(float(q.max()) * 6e4, 4)
    if sum(c.kind == "ram_cylinder" for c in rig.components.values()) == 2:
        from .transmission import summarize as transmission_summary  # seed 003

        out.update(transmission_summary(res))
    if any(c.kind in ("pressure_controller", "flow_controller") for c in rig.components.values()):
        from .hil import summarize as hil_summary  # seed 004

        hil = hil_summary(res)
        out["hil"] = hil
        if "bandwidth_hz" in hil:
            out["bandwidth_hz"] = hil["bandwidth_hz"]
    return out
