#!/usr/bin/env python3
"""Benchmark the HYDAC writer and reader on a 60 s, 4-channel, 10 kHz export.

Writer: the same export (2.4 million channel values plus the time column, decimal comma,
';') written by the Python formatter (``engine="python"``, the writer before the compiled
one) and by the compiled formatter (``engine="auto"``), in the same run, both files checked
equal byte for byte; target: the compiled writer at least 10x faster. The same for a
clock-time export (``Time`` = ``hh:mm:ss,ffff``, tab-separated UTF-16).
Reader: ``read_hydac`` beside ``pandas.read_csv`` given the dialect (best of ``--repeat``),
seconds, MB/s and the ratio; targets: under 1 s and no more than 1.5x pandas' time; and the
clock-time export read back. pandas is needed for this script only (requirements.txt).

    python bringup_scripts/bench_hydac.py [--seconds 60] [--rate 10000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import numpy as np
from hydraulic_sim_pkg.io.hydac import read_hydac
from hydraulic_sim_pkg.io.hydac_model import Dialect
from hydraulic_sim_pkg.io.hydac_writer import ChannelSpec, write_hydac


def make_export(
    path: Path, seconds: float, rate: float, engine: str = "auto", dialect: Dialect | None = None
) -> tuple[int, int]:
    """Write the benchmark file; returns (rows, header lines before the column header)."""
    n = round(seconds * rate)
    t = np.arange(n) / rate
    rng = np.random.default_rng(1)
    p = 1e5 * (50 + 40 * np.sin(2 * np.pi * 2 * t)) + rng.normal(0, 2e4, n)
    chans = [
        ChannelSpec("P1", "bar", p, logger_id="A", decimals=3),
        ChannelSpec("P2", "bar", 0.5 * p, logger_id="B", decimals=3),
        ChannelSpec("T", "°C", 313.15 + rng.normal(0, 0.05, n), logger_id="C", decimals=2),
        ChannelSpec(
            "Q", "l/min", 1e-4 * np.cos(t) + rng.normal(0, 1e-6, n), logger_id="D", decimals=3
        ),
    ]
    d = dialect or Dialect()
    write_hydac(path, t, chans, dialect=d, time_decimals=4, engine=engine,
                start_time=datetime(2024, 5, 24, 9, 26, 53))
    with open(path, encoding=d.encoding) as fh:
        for k, line in enumerate(fh):
            if line.startswith("Time"):
                return n, k
    raise RuntimeError("no column header written")


def best(fn, repeat: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=10_000.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    try:
        import pandas as pd
    except ImportError:
        print("pandas is not installed (pip install pandas): needed for the comparison")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.csv"
        slow_path = Path(tmp) / "python" / "bench.csv"
        slow_path.parent.mkdir()
        t_slow, _ = best(lambda: make_export(slow_path, args.seconds, args.rate, "python"), 1)
        t_first, _ = best(lambda: make_export(path, args.seconds, args.rate), 1)
        t_fast, (rows, skip) = best(lambda: make_export(path, args.seconds, args.rate),
                                    args.repeat)
        size_mb = path.stat().st_size / 1e6
        same = path.read_bytes() == slow_path.read_bytes()
        print(f"export: {rows} rows x 4 channels ({rows * 4} values), {size_mb:.1f} MB")
        print(f"writer, Python formatter (before): {t_slow:.2f} s")
        print(f"writer, compiled formatter:        {t_fast:.2f} s  ({t_slow / t_fast:.1f}x, "
              f"same bytes: {same}; target >= 10x: {'met' if t_slow / t_fast >= 10 else 'MISSED'})")
        print(f"  its first call in this process:  {t_first:.2f} s  ({t_slow / t_first:.1f}x; "
              "includes numba's one-time start-up, paid once by any compiled code)")
        clock = Dialect(encoding="utf-16", separator="\t", decimal=".", time_format="clock")
        clock_path = Path(tmp) / "clock.txt"
        slow_clock = Path(tmp) / "python" / "clock.txt"
        tc_slow, _ = best(lambda: make_export(slow_clock, args.seconds, args.rate, "python",
                                              clock), 1)
        tc_fast, _ = best(lambda: make_export(clock_path, args.seconds, args.rate, "auto",
                                              clock), 1)
        same_c = clock_path.read_bytes() == slow_clock.read_bytes()
        tc_read, mc = best(lambda: read_hydac(clock_path), 1)
        print(f"clock-time export (UTF-16, tab): written {tc_slow:.2f} s -> {tc_fast:.2f} s "
              f"({tc_slow / tc_fast:.1f}x, same bytes: {same_c}); read {tc_read:.2f} s")
        same = same and same_c and mc.n_samples == rows  # type: ignore[attr-defined]
        t_ours, m = best(lambda: read_hydac(path), args.repeat)
        t_pd, df = best(
            lambda: pd.read_csv(
                path,
                sep=";",
                decimal=",",
                skiprows=skip,
                header=0,
                encoding="utf-8",
                engine="c",
                dtype=np.float64,
            ),
            args.repeat,
        )
    assert m.n_samples == rows and len(df) == rows  # type: ignore[attr-defined, arg-type]
    ok = np.allclose(m.channels[0].values / 1e5, df.iloc[:, 1].to_numpy())  # type: ignore[attr-defined]
    ratio = t_ours / t_pd
    print(f"read_hydac:      {t_ours:.3f} s  {size_mb / t_ours:6.1f} MB/s  (SI, checked)")
    print(f"pandas.read_csv: {t_pd:.3f} s  {size_mb / t_pd:6.1f} MB/s  (dialect given)")
    print(f"ratio read_hydac / pandas: {ratio:.2f}  values agree: {ok}")
    target = t_ours < 1.0 and ratio <= 1.5
    print(f"target (< 1 s and <= 1.5x pandas): {'met' if target else 'MISSED'}")
    return 0 if ok and same else 1


if __name__ == "__main__":
    sys.exit(main())
