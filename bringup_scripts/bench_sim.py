#!/usr/bin/env python3
"""In-process speed and accuracy of the thesis rig, beside scipy's Radau in the same run.

The reference integrates the *same equations* lumped (every hose's oil added to the node it
feeds, so no wave dynamics; Coulomb friction smoothed as F_c tanh(v / 1e-4 m/s) because an
implicit solver cannot take the sign jump): pump node, 4/3 valve orifices, chambers, piston,
end stop. Radau at rtol 1e-8 is the reference solution; Radau at looser tolerances shows its
cost at the accuracy our lockstep run reaches. Figures are printed, not asserted.

``--loop-only`` prints instead the compiled loop's own time (no import, rig build, cache
load or compile; the transducer's block included), as CPU seconds of the simulating thread
and as wall seconds, for the thesis rig, the impact and the telescopic configs at 1 ms and
0.1 ms, per exchange step beside the plain rig's, best of ``--repeat`` runs. On
a machine shared with other work the CPU figure is the one to quote (the wall figure then
counts the time the thread waited for a core). For scale: Hopsan 2.24 (C++, TLM) ran the
thesis rig for 20 s at 1e-4 s in 0.032 s on this machine (629x real time).

The ``probe s`` column is the CPU time of a fixed pure-Python loop (:func:`probe`, no numba,
no memory traffic) run just before the case's best run: the speed the machine gave the
process at that moment. The shared 2-core VM runs in two states, whatever the code: the
probe takes about 0.011 s in the fast one and 0.020 s in the slow one, and the 0.1 ms
thesis loop 0.025-0.030 s and 0.042-0.060 s with it (330 runs of a script with the same
probe on module globals, 0.024 s and 0.050 s there, 2026-12-24: correlation 0.86 between a
run's loop and its probe; 74 of the 101 slow runs came after a slow probe, the others after
a switch between the two; a separate process probing every 0.1 s slowed 2.1x at the same
moments). The state moves from run to run within one process, whatever
the layout of the arrays (fixed addresses under ``setarch -R``), the processor (``taskset``),
the JIT or the native library. So a loop figure is only comparable with one of the same
state: quote it with its probe, and compare code side by side in one sitting.

``--record-every N`` (with ``--loop-only``) runs every case a second time recording the
signals at every N-th exchange step only (``run(..., record_every=N)``; ``0``: onto a 1 kHz
grid, N = 1 ms / h), the two runs alternating, and prints it below the case with its time
against the every-step run's. Hopsan logs 2048 samples per run by default, not every step.

    python bringup_scripts/bench_sim.py [--duration 20] [--loop-only [--repeat 3]
                                        [--record-every 0]]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "hydraulic_sim_pkg"))

from hydraulic_sim_pkg.physics import kernels  # noqa: E402
from hydraulic_sim_pkg.sim.config import load_config  # noqa: E402
from hydraulic_sim_pkg.sim.rig import build_rig  # noqa: E402
from hydraulic_sim_pkg.sim.runner import run  # noqa: E402
from hydraulic_sim_pkg.units import P_ATM  # noqa: E402

CONFIG = ROOT / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"
CONFIGS = ROOT / "hydraulic_sim_pkg" / "config"


def probe(n: int = 300_000) -> float:
    """CPU seconds of the simulating thread for ``n`` float additions in plain Python: the
    machine's momentary speed (module docstring), no numba, no memory beyond a few objects."""
    c0 = time.thread_time()
    x = 0.0
    for i in range(n):
        x += i * 0.5
    return time.thread_time() - c0


def loop_only(duration: float, repeat: int, record_every: int | None = None) -> None:
    """The compiled loop's own time per run and per exchange step, best of ``repeat``: CPU
    seconds of the simulating thread (``Result.info["cpu_time_s"]``, what a shared machine
    does not blur) and wall seconds (``Result.wall_time``), side by side. With
    ``record_every`` (0: onto a 1 kHz grid) each case also recorded at every N-th step, the
    runs alternating."""
    cases = (("thesis rig, h = 1 ms", CONFIG, ["exchange_step=1e-3"]),
             ("thesis rig, h = 0.1 ms", CONFIG, ["exchange_step=1e-4"]),
             ("thesis impact, h = 0.1 ms", CONFIGS / "thesis_impact.yaml", []),
             ("thesis impact, h = 1 ms", CONFIGS / "thesis_impact.yaml",
              ["exchange_step=1e-3"]),
             ("telescopic rig, h = 1 ms", CONFIGS / "telescopic_rig.yaml", []),
             ("telescopic rig, h = 0.1 ms", CONFIGS / "telescopic_rig.yaml",
              ["exchange_step=1e-4"]))
    print(f"compiled loop only (with the transducer's block), {duration:g} s simulated, best "
          f"of {repeat}; for scale: Hopsan 2.24 ran the thesis rig at 0.1 ms at 629x here")
    print(f"{'run':28s} {'engine':>8s} {'CPU s':>7s} {'x real':>7s} {'wall s':>7s} "
          f"{'x real':>7s} {'ns/step':>8s} {'probe s':>7s}  per step vs the thesis rig")
    per_step: dict[float, float] = {}
    for label, path, overrides in cases:
        cfg = load_config(path, overrides)
        run(cfg, 0.05)  # load the compiled loop outside the timing
        h = build_rig(cfg).exchange_step
        everies = [1]
        if record_every is not None and (record_every or max(1, round(1e-3 / h))) > 1:
            everies.append(record_every or max(1, round(1e-3 / h)))
        cpu = dict.fromkeys(everies, math.inf)
        wall = dict.fromkeys(everies, math.inf)
        speed = dict.fromkeys(everies, math.nan)  # the probe before the best run
        for _ in range(repeat):  # one result alive at a time (its memory is reused)
            for every in everies:  # alternating, so both see the same machine
                res = None
                before = probe()
                res = run(cfg, duration, record_every=every)
                c = res.info.get("cpu_time_s", res.wall_time)
                if c < cpu[every]:
                    cpu[every], speed[every] = c, before
                wall[every] = min(wall[every], res.wall_time)
        for every in everies:
            ns = cpu[every] / res.info["steps"] * 1e9
            if every == 1:
                ratio = f"  {ns / per_step[h]:.2f}x" if h in per_step else ""
                per_step.setdefault(h, ns)
                name = label
            else:
                ratio = f"  {cpu[every] / cpu[1]:.2f}x the every-step run's CPU time"
                name = f"  recorded every {every} steps"
            print(f"{name:28s} {res.info['engine']:>8s} {cpu[every]:7.4f} "
                  f"{duration / cpu[every]:7.0f} {wall[every]:7.4f} "
                  f"{duration / wall[every]:7.0f} {ns:8.0f} {speed[every]:7.4f}{ratio}")


def reference(cfg, duration: float, rtol: float):
    """Radau on the lumped equations; returns (t grid, p_a, x, wall seconds)."""
    rig = build_rig(cfg)
    pump, valve, cyl = (rig.components[n] for n in ("pump", "valve", "cylinder"))
    pp, vp, cp = pump.p, valve.p, cyl.p
    be = rig.fluid.bulk_modulus
    vol = {c.b[0] + "." + c.b[1]: math.pi * 0.012 ** 2 / 4 * length
           for c, length in zip(rig.connections, (2.0, 1.0, 1.5, 1.5), strict=True)}
    v_p, v_ha, v_hb = vol["valve.P"], vol["cylinder.A"], vol["cylinder.B"]
    q_geo = pp.displacement * pp.speed / (2 * math.pi)
    cv, tau, dp_t = vp.flow_coefficient, vp.time_constant, vp.transition_pressure
    t_cmd = cfg.raw["components"]["command"]["start"]
    u_cmd = cfg.raw["components"]["command"]["amplitude"]
    fc = cfg.raw["effects"]["coulomb_friction"]["coulomb_force"]
    aa, ab, s, m = cp.area_a, cp.area_b, cp.stroke, cp.mass
    p_t = P_ATM

    def orifice(k, dp):
        if abs(dp) < dp_t:
            return k * dp / math.sqrt(dp_t)
        return k * math.copysign(math.sqrt(abs(dp)), dp)

    def rhs(t, y, at_end):
        p_p, p_a, p_b, x, v, u = y
        ramp = min(max((t - pp.start_time) / pp.ramp_time, 0.0), 1.0)
        q_relief = pp.relief_gradient * max(p_p - pp.relief_pressure, 0.0)
        k = cv * max(u, 0.0)
        q_pa = orifice(k, p_p - p_a)
        q_bt = orifice(k, p_b - p_t)
        f = p_a * aa - p_b * ab - P_ATM * (aa - ab) - fc * math.tanh(v / 1e-4)
        dv = 0.0 if at_end else f / m
        vv = 0.0 if at_end else v
        return [be / v_p * (q_geo * ramp - q_relief - q_pa),
                be / (cp.dead_volume_a + aa * x + v_ha) * (q_pa - aa * vv),
                be / (cp.dead_volume_b + ab * (s - x) + v_hb) * (-q_bt + ab * vv),
                vv, dv, ((u_cmd if t >= t_cmd else 0.0) - u) / tau]

    def hit_end(t, y, at_end):
        return y[3] - (s - 1e-9)
    hit_end.terminal = True
    hit_end.direction = 1

    t_grid = np.arange(0.0, duration + 1e-12, 1e-3)
    y0 = [P_ATM, P_ATM, P_ATM, 0.0, 0.0, 0.0]
    w0 = time.perf_counter()
    atol = [1e-2 * 1e5 * rtol / 1e-6] * 3 + [1e-9, 1e-9, 1e-6]
    sol1 = solve_ivp(rhs, (0.0, duration), y0, method="Radau", rtol=rtol, atol=atol,
                     events=hit_end, args=(False,), dense_output=True, max_step=0.01)
    parts = [(sol1.t[0], sol1.t[-1], sol1.sol)]
    if sol1.status == 1:
        y_end = sol1.y[:, -1].copy()
        y_end[3], y_end[4] = s, 0.0
        sol2 = solve_ivp(rhs, (sol1.t[-1], duration), y_end, method="Radau", rtol=rtol,
                         atol=atol, args=(True,), dense_output=True, max_step=0.01)
        parts.append((sol2.t[0], sol2.t[-1], sol2.sol))
    wall = time.perf_counter() - w0
    p_a = np.empty_like(t_grid)
    x = np.empty_like(t_grid)
    for t0, t1, fn in parts:
        sel = (t_grid >= t0) & (t_grid <= t1)
        ys = fn(t_grid[sel])
        p_a[sel], x[sel] = ys[1], ys[3]
    return t_grid, p_a, x, wall


def ext_time(t, x, stroke, t_cmd):
    i = np.flatnonzero(x >= stroke - 1e-3)
    return float(t[i[0]] - t_cmd) if i.size else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--loop-only", action="store_true",
                    help="only the compiled loop's own time, for each config")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--record-every", type=int, metavar="N",
                    help="with --loop-only: also each case recorded at every N-th step "
                    "(0: onto a 1 kHz grid)")
    args = ap.parse_args()
    if args.loop_only:
        loop_only(args.duration, args.repeat, args.record_every)
        return 0
    cfg = load_config(CONFIG)
    stroke, t_cmd = 0.4, cfg.raw["components"]["command"]["start"]
    run(cfg, 0.05)  # load the compiled kernel outside the timing
    rows = []
    run(cfg, 0.05, engine="compiled")
    for label, overrides, engine in (
            ("lockstep TLM, h = 1 ms, Python loop", [], "python"),
            ("lockstep TLM, h = 1 ms, compiled loop", [], "compiled"),
            ("lockstep TLM, h = 0.5 ms, 2 sub-steps, Python", ["exchange_step=5e-4",
                                                              "cylinder.substeps=2"], "python"),
            ("lockstep TLM, h = 0.5 ms, 2 sub-steps, compiled", ["exchange_step=5e-4",
                                                                "cylinder.substeps=2"],
             "compiled")):
        c = load_config(CONFIG, overrides)
        w0 = time.perf_counter()
        res = run(c, args.duration, engine=engine)
        wall = time.perf_counter() - w0
        n_sensor = res.samples["sensor.raw"].size
        rows.append((label, wall, res.t, res.signals["cylinder.p_a"], res.signals["cylinder.x"],
                     n_sensor))
    t_ref, p_ref, x_ref, w_ref = reference(cfg, args.duration, 1e-8)
    print(f"thesis rig, {args.duration:g} s simulated, transducer at 10 kHz; numba kernel: "
          f"{kernels.JIT}")
    print(f"reference: Radau rtol 1e-8 on the lumped equations: {w_ref:.2f} s wall, "
          f"extension {ext_time(t_ref, x_ref, stroke, t_cmd):.4f} s\n")
    print(f"{'run':48s} {'wall s':>8s} {'x real time':>11s} {'vs ref':>7s} "
          f"{'p_a RMS err':>12s} {'ext. time':>10s}")
    moving = (t_ref > t_cmd + 0.2) & (x_ref < stroke - 2e-3)
    for label, wall, t, pa, x, n_sensor in rows:
        pa_i = np.interp(t_ref, t, pa)
        err = float(np.sqrt(np.mean((pa_i[moving] - p_ref[moving]) ** 2))) / 1e5
        print(f"{label:48s} {wall:8.3f} {args.duration / wall:11.1f} {w_ref / wall:6.1f}x "
              f"{err:9.4f} bar {ext_time(t, x, stroke, t_cmd):10.4f}   "
              f"({n_sensor} transducer samples)")
    for rtol in (1e-3, 1e-4, 1e-6):
        t, pa, x, wall = reference(cfg, args.duration, rtol)
        err = float(np.sqrt(np.mean((pa[moving] - p_ref[moving]) ** 2))) / 1e5
        print(f"{'scipy Radau, rtol ' + format(rtol, 'g'):48s} {wall:8.3f} "
              f"{args.duration / wall:11.1f} {w_ref / wall:6.1f}x {err:9.4f} bar "
              f"{ext_time(t, x, stroke, t_cmd):10.4f}")
    print("\nThe lockstep run's error against the lumped reference is the line model's (TLM "
          "wave transit against lumped hoses), not integration error: halving both steps "
          "leaves it unchanged. The compiled loop gives the Python loop's numbers to the bit "
          "(tests/test_compiled_runner.py). For scale: Hopsan (C++, TLM) runs an equivalent "
          "rig for 20 s at 1e-4 s in about 0.05 s on this machine (395x real time).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
