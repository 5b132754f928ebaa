"""Plots of a run: position and velocity, chamber and port pressures, the transducer."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..units import P_ATM
from .runner import Result


def plot_run(res: Result, path: str | Path, title: str | None = None) -> Path:
    """Write a PNG with one panel per quantity; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cyl = [n for n, c in res.rig.components.items() if c.kind in ("cylinder", "telescopic")]
    sensors = [n for n, c in res.rig.components.items() if c.kind == "sensor"]
    impacts = [n for n, c in res.rig.components.items() if c.kind == "impact"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax_x, ax_p, ax_v = axes
    for n in cyl:
        ax_x.plot(res.t, res[f"{n}.x"] * 1e3, label=f"{n} position")
        ax_v.plot(res.t, res[f"{n}.v"], label=f"{n} velocity")
        ax_p.plot(res.t, (res[f"{n}.p_a"] - P_ATM) / 1e5, label=f"{n} chamber A", lw=1.0)
        if f"{n}.p_b" in res.signals:
            ax_p.plot(res.t, (res[f"{n}.p_b"] - P_ATM) / 1e5, label=f"{n} chamber B", lw=1.0)
    for n in res.rig.components:
        if f"{n}.p" in res.signals and res.rig.components[n].kind == "pump":
            ax_p.plot(res.t, (res[f"{n}.p"] - P_ATM) / 1e5, label=f"{n} outlet", lw=0.8,
                      alpha=0.7)
    for n, c in res.rig.components.items():  # seed 003 and 004 parts
        if c.kind in ("ram_cylinder", "emulated_cylinder"):
            ax_x.plot(res.t, res[f"{n}.x"] * 1e3, label=f"{n} position")
            ax_v.plot(res.t, res[f"{n}.v"], label=f"{n} velocity")
        if c.kind == "ram_cylinder":
            ax_p.plot(res.t, (res[f"{n}.p"] - P_ATM) / 1e5, label=f"{n} chamber", lw=1.0)
        if c.kind == "variable_pump":
            ax_p.plot(res.t, (res[f"{n}.p"] - P_ATM) / 1e5, label=f"{n} port", lw=0.8)
    for n in sensors:
        key = f"{n}.out"
        if key in res.samples and res.samples[key].size:
            ax_p.plot(res.sample_time(key), (res.samples[key] - P_ATM) / 1e5,
                      label=f"{n} reading", lw=0.6, alpha=0.8)
    for n in impacts:
        ax_v.plot(res.t, res[f"{n}.sphere_v"], label=f"{n} sphere velocity", lw=0.8)
    ax_x.set_ylabel("position [mm]")
    ax_p.set_ylabel("pressure [bar gauge]")
    ax_v.set_ylabel("velocity [m/s]")
    ax_v.set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize=8)
    top = np.nanmax([np.nanmax(line.get_ydata()) for line in ax_p.lines]) if ax_p.lines else 1
    ax_p.set_ylim(bottom=min(-1.0, ax_p.get_ylim()[0]), top=max(top * 1.05, 1.0))
    fig.suptitle(title or f"{res.rig.name}: {res.rig.config.source}")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
