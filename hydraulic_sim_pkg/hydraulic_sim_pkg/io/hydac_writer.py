"""Write logger exports in the layouts :mod:`.hydac` reads (test data, model runs for tools).

``write_hydac(path, time_s, channels, dialect=...)`` takes SI values and writes them in each
channel's unit, in the given :class:`Dialect` (encoding, separator, decimal mark, thousands
separator, time format, header block on or off, line end). A file written as synthetic data
(the default, ``synthetic=True``) says so in its header: a ``Comment`` key/value line that
starts with :data:`SYNTHETIC_COMMENT`. Without a header block, that comment line is the only
header line; ``synthetic=False`` (for exporting a layout test or a model run under another
tool's name) leaves it out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Final

import numpy as np

from .. import units
from .hydac_dialect import DATE_FORMAT_LABELS
from .hydac_model import Dialect, Measurement

__all__ = ["SYNTHETIC_COMMENT", "ChannelSpec", "write_hydac", "write_measurement"]

SYNTHETIC_COMMENT: Final = "synthetic data written by hydraulic_sim_pkg, not a measurement"
_ROWS_PER_CHUNK: Final = 20_000


@dataclass(frozen=True)
class ChannelSpec:
    """A channel to write: ``values_si`` in the SI unit of ``unit``, written in ``unit``.

    ``logger_id``: device channel letter (``A``) written as ``A: name``; ``decimals``: fixed
    digits after the decimal mark, or ``None`` for the shortest text that reads back to the
    same float.
    """

    name: str
    unit: str
    values_si: np.ndarray
    logger_id: str | None = None
    decimals: int | None = None

    @property
    def header(self) -> str:
        label = f"{self.logger_id}: {self.name}" if self.logger_id else self.name
        return f"{label} [{self.unit}]"


def _formatter(decimals: int | None, dialect: Dialect):
    """value -> text in the dialect's decimal mark and thousands separator."""
    thousands = bool(dialect.thousands)
    if decimals is None:
        spec = "," if thousands else ""
    else:
        spec = f",.{decimals}f" if thousands else f".{decimals}f"
    if thousands:
        table = str.maketrans({".": dialect.decimal, ",": dialect.thousands})
    else:
        table = str.maketrans({".": dialect.decimal})
    if not spec:
        if dialect.decimal == ".":
            return repr
        return lambda v: repr(v).translate(table)
    if dialect.decimal == "." and not thousands:
        return lambda v: format(v, spec)
    return lambda v: format(v, spec).translate(table)


def _period_text(period: float, dialect: Dialect) -> str:
    if period < 1.0:
        text = f"{units.from_si(period, 'ms'):.6g} ms"
    else:
        text = f"{period:.6g} s"
    return text.replace(".", dialect.decimal)


def _clock(stamp: datetime, decimal: str) -> str:
    return stamp.strftime("%H:%M:%S.%f").replace(".", decimal)


def write_hydac(
    path: str | Path,
    time_s: np.ndarray,
    channels: Sequence[ChannelSpec],
    *,
    dialect: Dialect | None = None,
    metadata: Mapping[str, str] | None = None,
    start_time: datetime | None = None,
    sample_period: float | None = None,
    synthetic: bool = True,
    time_decimals: int | None = None,
) -> None:
    """Write a logger export.

    ``time_s``: sample times [s] since ``start_time`` (float, strictly increasing);
    ``channels``: one :class:`ChannelSpec` per column, each with ``len(time_s)`` values;
    ``metadata``: extra header key/value lines (``Device``, ``Serial number``, ...);
    ``start_time``: wall time of ``t = 0`` (needed for date/time columns; default
    2024-01-01 00:00); ``sample_period``: written as ``Sampling period`` (default: the
    median step). ``time_decimals``: fixed digits of the time column (None: shortest exact).
    """
    d = dialect or Dialect()
    t = np.asarray(time_s, dtype=np.float64)
    cols = [units.from_si(np.asarray(c.values_si, dtype=np.float64), c.unit) for c in channels]
    for c, v in zip(channels, cols, strict=True):
        if v.shape != t.shape:
            raise ValueError(f"channel {c.name}: {v.size} values for {t.size} time stamps")
    if start_time is None and (d.header_block or d.time_format in ("datetime", "date+time")):
        start_time = datetime(2024, 1, 1)
    if sample_period is None and t.size > 1:
        sample_period = float(np.median(np.diff(t)))
    sep, end = d.separator, d.line_end
    lines: list[str] = []
    if d.header_block:
        meta: dict[str, str] = {"Device": "HMG 4000", "Measurement": Path(path).stem}
        meta.update(metadata or {})
        if start_time is not None:
            meta.setdefault(
                "Start", f"{start_time.strftime(d.date_format)} {_clock(start_time, d.decimal)}"
            )
            meta.setdefault("Date format", DATE_FORMAT_LABELS[d.date_format])
        if sample_period is not None:
            meta.setdefault("Sampling period", _period_text(sample_period, d))
        if synthetic:
            user = meta.pop("Comment", "")
            meta["Comment"] = SYNTHETIC_COMMENT + (f" ({user})" if user else "")
        lines += [f"{k}{sep}{v}" for k, v in meta.items()]
        lines.append("")
    elif synthetic:
        lines.append(f"Comment{sep}{SYNTHETIC_COMMENT}")
    time_header = {
        "s": ["Time [s]"],
        "ms": ["Time [ms]"],
        "datetime": ["Date/Time"],
        "date+time": ["Date", "Time"],
    }[d.time_format]
    lines.append(sep.join(time_header + [c.header for c in channels]))

    formats = [_formatter(c.decimals, d) for c in channels]
    time_fmt = _formatter(time_decimals, d)
    with open(path, "w", encoding=d.encoding, newline="") as fh:
        fh.write(end.join(lines) + end)
        for lo in range(0, t.size, _ROWS_PER_CHUNK):
            hi = min(lo + _ROWS_PER_CHUNK, t.size)
            cells = [
                [f(v) for v in col[lo:hi].tolist()] for f, col in zip(formats, cols, strict=True)
            ]
            chunk = t[lo:hi]
            if d.time_format in ("s", "ms"):
                tv = chunk if d.time_format == "s" else units.from_si(chunk, "ms")
                time_cells = [[time_fmt(v) for v in tv.tolist()]]
                rows = zip(*time_cells, *cells, strict=True)
                text = end.join(sep.join(r) for r in rows) + end
                fh.write(text)
                continue
            assert start_time is not None
            numeric = end.join(sep.join(r) for r in zip(*cells, strict=True))
            stamps = [start_time + timedelta(seconds=v) for v in chunk.tolist()]
            if d.time_format == "datetime":
                heads = [f"{s.strftime(d.date_format)} {_clock(s, d.decimal)}" for s in stamps]
            else:
                heads = [f"{s.strftime(d.date_format)}{sep}{_clock(s, d.decimal)}" for s in stamps]
            fh.write(
                end.join(f"{h}{sep}{r}" for h, r in zip(heads, numeric.split(end), strict=True))
                + end
            )


def write_measurement(
    path: str | Path,
    measurement: Measurement,
    *,
    dialect: Dialect | None = None,
    synthetic: bool = True,
) -> None:
    """Write a :class:`Measurement` back out (default: in the dialect it was read in)."""
    channels = [
        ChannelSpec(ch.info.name, ch.info.unit, ch.values, logger_id=ch.info.logger_id)
        for ch in measurement.channels
    ]
    meta = {k: v for k, v in measurement.metadata.items() if not k.casefold().startswith("line ")}
    for key in ("Start", "Date format", "Sampling period"):
        meta.pop(key, None)
    write_hydac(
        path,
        measurement.time,
        channels,
        dialect=dialect or measurement.dialect,
        metadata=meta,
        start_time=measurement.start_time,
        sample_period=measurement.sample_period,
        synthetic=synthetic,
    )
