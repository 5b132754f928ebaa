#!/usr/bin/env python3
"""Seed 003 master-slave transmission: efficiency over Table 6's mass pairs and pre-charges,
beside the measured values, and which seal friction law explains the measured trend.

    python bringup_scripts/bench_master_slave.py            # the table and the friction fit
    python bringup_scripts/bench_master_slave.py --quick    # the rolling diaphragm only
    python bringup_scripts/bench_master_slave.py --precharge  # pre-charge x air only

Each row is `hydrig simulate master_slave.yaml` with the cylinder preset of
``sim.transmission.CYLINDERS`` and the row's masses and pre-charge set. The efficiencies:
eq. 21 (true KE at the end of actuation), eq. 21 with eq. 19's mean-velocity KE, and the
work ratio of the seed's hydraulic analysis (4.1.b), which the measured values come from,
up to the end of actuation ("work") and carried on through the end stops ("final", PE_2/PE_1
at the end of the run).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hydraulic_sim_pkg.sim import transmission as T
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

CONFIG = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config" / "master_slave.yaml"


def simulate(cylinder: str, m1: float, m2: float, precharge_psi: float,
             tube_minor_loss: float = 1.5, **extra: float) -> dict:
    preset = T.CYLINDERS[cylinder]["params"]
    sets = [f"initial_pressure={precharge_psi} psi gauge", f"master.load_mass={m1}",
            f"slave.load_mass={m2}", "master.initial_position=" + repr(preset["stroke"]),
            f"tube.minor_loss={tube_minor_loss}"]
    for side in ("master", "slave"):
        for key, value in {**preset, **extra}.items():
            sets.append(f"{side}.{key}={value!r}")
    res = run(load_config(CONFIG, sets), 0.6)
    return T.efficiencies(res)


def _f(value: float | None) -> str:
    return "   n/a" if value is None else f"{value:6.3f}"


def table(cylinders: list[str]) -> None:
    print(f"{'cylinder':18s} {'masses g':>11s} {'ratio':>6s} {'psi':>4s} {'eq21':>6s} "
          f"{'eq19KE':>6s} {'work':>6s} {'final':>6s} {'master':>6s} {'cond.':>6s} "
          f"{'slave':>6s} measured")
    for name in cylinders:
        c = T.CYLINDERS[name]
        for m1, m2 in c["masses"]:
            for pc in c["precharge_psi"]:
                e = simulate(name, m1, m2, pc)
                ratio = e["mass_ratio"]
                meas = ""
                if name == "rolling_diaphragm":
                    for r, (mean, sd) in T.MEASURED.items():
                        if abs(ratio / r - 1.0) < 0.12:
                            meas = f"{mean:.3f} +- {sd:.3f} at {r:g}:1"
                comp = e["efficiency_components"]
                cols = [e["efficiency"], e["efficiency_mean_velocity"], e["efficiency_work"],
                        e["efficiency_final"], comp["master"], comp["conduit"], comp["slave"]]
                print(f"{name:18s} {f'{m1*1e3:.0f}/{m2*1e3:.0f}':>11s} {ratio:6.2f} {pc:4.0f} "
                      + " ".join(_f(v) for v in cols) + f" {meas}")


def friction_fit() -> None:
    """Fixed vs pressure-proportional seal friction on the diaphragm's two measured points,
    for both readings of the seed's efficiency and with and without the fitting losses."""
    points = [((1.0, 0.0), 0.168), ((1.4, 0.5), 0.371)]
    print("\nrolling diaphragm at 21:1 and 2.6:1 (measured 0.168, 0.371):")
    laws = (("seal_force", [0.0, 0.1, 0.2, 0.4]),
            ("seal_pressure_coefficient", [0.0, 2e-5, 4e-5, 6e-5, 8e-5]))
    for k_minor in (1.5, 0.0):
        for law, values in laws:
            best: dict[str, tuple[float, float]] = {}
            for v in values:
                extra = {law: v, "seal_force": v if law == "seal_force" else 0.0}
                effs = [simulate("rolling_diaphragm", m1, m2, 0.0, tube_minor_loss=k_minor,
                                 **extra) for (m1, m2), _ in points]
                line = []
                for key in ("efficiency", "efficiency_work"):
                    etas = [e[key] for e in effs]
                    err = sum((e - m) ** 2 for e, (_, m) in zip(etas, points, strict=True)) ** 0.5
                    line.append(f"{key} {etas[0]:.3f} {etas[1]:.3f} (rms {err:.3f})")
                    if key not in best or err < best[key][0]:
                        best[key] = (err, v)
                print(f"  K={k_minor:3.1f} {law:26s} {v:8.2g}: " + "; ".join(line))
            for key, (err, v) in best.items():
                print(f"  K={k_minor:3.1f} best {law} for {key}: {v:g} (rms {err:.3f})")


def precharge_with_air(air_fractions: tuple[float, ...] = (0.0, 0.005, 0.01, 0.02)) -> None:
    """Table 6's pre-charges on the rolling diaphragm's two measured mass pairs, with
    undissolved air in the chambers (the one way a pre-charge acts on a liquid loop)."""
    pressures = (0.0, 5.0, 20.0, 30.0, 40.0)
    print("\nrolling diaphragm, eq. 21 (work ratio) by pre-charge [psi gauge] and air "
          "fraction at 1 atm:")
    print(f"{'masses g':>9s} {'air':>5s} " + " ".join(f"{pc:>13.0f}" for pc in pressures)
          + "  measured")
    for (m1, m2), meas in (((1.0, 0.0), "0.168 +- 0.044"), ((1.4, 0.5), "0.371 +- 0.024")):
        for air in air_fractions:
            cells = []
            for pc in pressures:
                e = simulate("rolling_diaphragm", m1, m2, pc, air_fraction=air)
                cells.append(f"{e['efficiency']:.3f} ({e['efficiency_work']:.3f})")
            print(f"{f'{m1*1e3:.0f}/{m2*1e3:.0f}':>9s} {air:5.3f} " + " ".join(
                f"{c:>13s}" for c in cells) + f"  {meas}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the rolling diaphragm only")
    ap.add_argument("--precharge", action="store_true",
                    help="only the pre-charge x undissolved air table")
    args = ap.parse_args()
    if not args.precharge:
        table(["rolling_diaphragm"] if args.quick else list(T.CYLINDERS))
        friction_fit()
    precharge_with_air()


if __name__ == "__main__":
    main()
