"""``hydrig hydac``: inspect HYDAC logger exports and convert them to rosbag2.

``hydrig hydac inspect FILE [--json]``: channels, units, rate, duration, value ranges, the
detected dialect, and every repair made. ``hydrig hydac to-bag FILE BAG [--map MAP]``:
write the mapped channels as a rosbag2 (MCAP); see :mod:`.hydac_bag` for the topics.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the readers, numpy and rosbags load when a command runs, not for --help
    from .hydac_model import Measurement

__all__ = ["inspect_summary", "register"]


def inspect_summary(m: Measurement) -> dict[str, Any]:
    """What ``inspect`` reports, as JSON-able values (ranges in SI and in the file's unit)."""
    import numpy as np

    from .. import units

    h = m.header
    channels = []
    for ch in m.channels:
        v = ch.values
        lo, hi = (float(np.min(v)), float(np.max(v))) if v.size else (float("nan"),) * 2
        channels.append(
            {
                "label": ch.info.label,
                "name": ch.info.name,
                "logger_id": ch.info.logger_id,
                "column": ch.info.column + 1,
                "unit": ch.info.unit,
                "si_unit": ch.info.si_unit,
                "gauge": ch.info.is_gauge if ch.info.is_pressure else None,
                "min_si": lo,
                "max_si": hi,
                "min": float(units.from_si(lo, ch.info.unit)),
                "max": float(units.from_si(hi, ch.info.unit)),
            }
        )
    return {
        "file": m.path,
        "device": h.device,
        "serial_number": h.serial_number,
        "measurement": h.measurement_name,
        "comment": h.comment,
        "start_time": m.start_time.isoformat() if m.start_time else None,
        "samples": m.n_samples,
        "sample_period_s": m.sample_period,
        "sample_rate_hz": m.sample_rate,
        "duration_s": m.duration,
        "channels": channels,
        "dialect": m.dialect.describe(),
        "metadata": h.metadata,
        "repairs": m.repairs,
        "notes": m.notes,
    }


def _print_text(s: dict[str, Any]) -> None:
    print(f"file:        {s['file']}")
    for key in ("device", "serial_number", "measurement", "comment", "start_time"):
        if s[key]:
            print(f"{key + ':':<13}{s[key]}")
    print(
        f"samples:     {s['samples']} at {s['sample_rate_hz']:.6g} Hz "
        f"(period {s['sample_period_s']:.6g} s), duration {s['duration_s']:.6g} s"
    )
    print("channels:")
    for c in s["channels"]:
        gauge = " gauge" if c["gauge"] else (" absolute" if c["gauge"] is False else "")
        print(
            f"  {c['column']:>2} {c['label']:<20} [{c['unit']}] -> {c['si_unit']}{gauge}: "
            f"{c['min']:.6g} .. {c['max']:.6g} {c['unit']}"
        )
    d = s["dialect"]
    print("dialect:     " + ", ".join(f"{k}={v!r}" for k, v in d.items()))
    for r in s["repairs"]:
        print(f"repair:      {r}")
    for n in s["notes"]:
        print(f"note:        {n}")


def _inspect(args: argparse.Namespace) -> int:
    from .hydac import read_hydac

    summary = inspect_summary(read_hydac(args.file))
    if args.json:
        json.dump(summary, sys.stdout, indent=2, ensure_ascii=False, allow_nan=True)
        print()
    else:
        _print_text(summary)
    return 0


def _to_bag(args: argparse.Namespace) -> int:
    from .channel_map import load_channel_map
    from .hydac import read_hydac
    from .hydac_bag import measurement_to_bag

    cmap = load_channel_map(args.map)
    m = read_hydac(args.file)
    topics = measurement_to_bag(m, args.bag, cmap)
    for r in m.repairs:
        print(f"repair: {r}", file=sys.stderr)
    for t in topics:
        print(f"{t.topic} ({t.msgtype}) <- {t.channel}: {t.count} messages")
    print(f"wrote {args.bag}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hydac`` with ``inspect`` and ``to-bag`` to the ``hydrig`` command line."""
    hydac = subparsers.add_parser(
        "hydac",
        help="HYDAC logger exports: inspect, convert to rosbag2",
        description="Read HYDAC data-logger text exports (layout detected, values in SI).",
    )
    sub = hydac.add_subparsers(dest="hydac_command", metavar="SUBCOMMAND", required=True)
    p = sub.add_parser("inspect", help="channels, units, rate, ranges, detected dialect")
    p.add_argument("file", metavar="FILE", help="logger export (CSV/TXT)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=_inspect)
    p = sub.add_parser(
        "to-bag",
        help="write mapped channels to a rosbag2 (MCAP)",
        description="Pressure channels become sensor_msgs/FluidPressure on /<signal>/pressure "
        "in Pa absolute (gauge readings + 101325 Pa); others std_msgs/Float64 on /<signal>.",
    )
    p.add_argument("file", metavar="FILE", help="logger export (CSV/TXT)")
    p.add_argument("bag", metavar="BAG", help="bag directory to create (must not exist)")
    p.add_argument(
        "--map",
        metavar="MAP",
        default=None,
        help="channel map YAML (default: config/hydac_default_map.yaml)",
    )
    p.set_defaults(func=_to_bag)
