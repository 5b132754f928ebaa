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
from . import hydac_textfmt as textfmt
from .hydac_dialect import DATE_FORMAT_LABELS
from .hydac_model import Dialect, Measurement

__all__ = ["SYNTHETIC_COMMENT", "ChannelSpec", "write_hydac", "write_measurement"]

SYNTHETIC_COMMENT: Final = "synthetic data written by hydraulic_sim_pkg, not a measurement"
_ROWS_PER_CHUNK: Final = 20_000
_ROWS_PER_COMPILED_CHUNK: Final = 200_000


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


def _clock_units(start_time: datetime, t: np.ndarray, digits: int) -> tuple[np.ndarray, np.ndarray]:
    """(day index from ``start_time``'s date, time of day in units of 10**-digits s) per sample."""
    unit = 10**digits
    of_day = (start_time.hour * 3600 + start_time.minute * 60 + start_time.second) * unit
    of_day += round(start_time.microsecond * unit / 1_000_000)
    total = of_day + np.rint(t * unit).astype(np.int64)
    day_units = 86400 * unit
    return total // day_units, total % day_units


def _clock_text(units_of_day: int, digits: int, decimal: str) -> str:
    whole, frac = divmod(int(units_of_day), 10**digits)
    text = f"{whole // 3600:02d}:{whole // 60 % 60:02d}:{whole % 60:02d}"
    return text + (f"{decimal}{frac:0{digits}d}" if digits else "")


def _encode_ascii(text: bytes, encoding: str) -> bytes:
    """ASCII data bytes in the file's encoding (no BOM: the header wrote it)."""
    if encoding.startswith("utf-16"):
        wide = np.frombuffer(text, dtype=np.uint8).astype("<u2" if encoding != "utf-16-be"
                                                          else ">u2")
        return wide.tobytes()
    return text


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
    engine: str = "auto",
) -> None:
    """Write a logger export.

    ``time_s``: sample times [s] since ``start_time`` (float, strictly increasing);
    ``channels``: one :class:`ChannelSpec` per column, each with ``len(time_s)`` values;
    ``metadata``: extra header key/value lines (``Device``, ``Serial number``, ...);
    ``start_time``: wall time of ``t = 0`` (needed for clock and date/time columns; default
    2024-01-01 00:00); ``sample_period``: written as ``Sampling period`` (default: the
    median step). ``time_decimals``: fixed digits of the time column (None: shortest exact
    for ``s``/``ms``, microseconds for a clock time). ``engine``: ``auto`` (the compiled
    formatter of :mod:`.hydac_textfmt` when every column has fixed decimals, else Python),
    ``python`` (always Python; the reference the compiled text is tested against).
    """
    d = dialect or Dialect()
    t = np.asarray(time_s, dtype=np.float64)
    cols = [units.from_si(np.asarray(c.values_si, dtype=np.float64), c.unit) for c in channels]
    for c, v in zip(channels, cols, strict=True):
        if v.shape != t.shape:
            raise ValueError(f"channel {c.name}: {v.size} values for {t.size} time stamps")
    clock_time = d.time_format in ("clock", "datetime", "date+time")
    if start_time is None and (d.header_block or clock_time):
        start_time = datetime(2024, 1, 1)
    if sample_period is None and t.size > 1:
        sample_period = float(np.median(np.diff(t)))
    sep, end = d.separator, d.line_end
    q = '"' if d.quote else ""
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
        "clock": ["Time"],
        "datetime": ["Date/Time"],
        "date+time": ["Date", "Time"],
    }[d.time_format]
    lines.append(sep.join(f"{q}{h}{q}" for h in time_header + [c.header for c in channels]))
    clock_digits = (6 if time_decimals is None else time_decimals) if clock_time else 0
    day = of_day = None
    dates: list[str] = []
    if clock_time:
        assert start_time is not None
        day, of_day = _clock_units(start_time, t, clock_digits)
        first_day = start_time.date()
        dates = [(first_day + timedelta(days=k)).strftime(d.date_format)
                 for k in range(int(day[-1]) + 1 if day.size else 1)]
    head = end.join(lines) + end
    if engine not in ("auto", "python"):
        raise ValueError(f"engine {engine!r}: expected 'auto' or 'python'")
    with open(path, "wb") as fh:
        fh.write(head.encode(d.encoding))
        if engine == "auto" and _write_compiled(fh, d, t, cols, channels, time_decimals,
                                                day, of_day, dates, clock_digits):
            return
        _write_python(fh, d, t, cols, channels, time_decimals, day, of_day, dates, clock_digits)


def _write_compiled(fh, d: Dialect, t, cols, channels, time_decimals, day, of_day, dates,
                    clock_digits: int) -> bool:
    """The data block through :mod:`.hydac_textfmt`; False when it cannot take it."""
    if not textfmt.AVAILABLE or any(c.decimals is None for c in channels):
        return False
    numeric, decimals = [], []
    if d.time_format in ("s", "ms"):
        if time_decimals is None:
            return False
        numeric.append(t if d.time_format == "s" else units.from_si(t, "ms"))
        decimals.append(time_decimals)
    numeric += cols
    decimals += [int(c.decimals) for c in channels]  # type: ignore[arg-type]
    if any(not 0 <= k <= 18 for k in [*decimals, clock_digits]):
        return False
    ints = [textfmt.scaled(v, k) for v, k in zip(numeric, decimals, strict=True)]
    if any(i is None for i in ints):
        return False
    clock = d.time_format in ("clock", "datetime", "date+time")
    for lo in range(0, t.size, _ROWS_PER_COMPILED_CHUNK):
        hi = min(lo + _ROWS_PER_COMPILED_CHUNK, t.size)
        text = textfmt.format_rows(
            [(m[lo:hi], sign[lo:hi]) for m, sign in ints],  # type: ignore[misc]
            decimals, sep=d.separator, dec=d.decimal, thousands=d.thousands,
            line_end=d.line_end, quote=d.quote,
            dates=dates if d.time_format in ("datetime", "date+time") else None,
            date_index=day[lo:hi] if d.time_format in ("datetime", "date+time") else None,
            date_join=" " if d.time_format == "datetime" else d.separator,
            clock=of_day[lo:hi] if clock else None, clock_digits=clock_digits)
        if text is None:
            return False
        fh.write(_encode_ascii(text, d.encoding))
    return True


def _write_python(fh, d: Dialect, t, cols, channels, time_decimals, day, of_day, dates,
                  clock_digits: int) -> None:
    """The data block formatted value by value in Python (any column format)."""
    sep, end = d.separator, d.line_end
    q = '"' if d.quote else ""
    joiner = f"{q}{sep}{q}"
    formats = [_formatter(c.decimals, d) for c in channels]
    time_fmt = _formatter(time_decimals, d)
    for lo in range(0, t.size, _ROWS_PER_CHUNK):
        hi = min(lo + _ROWS_PER_CHUNK, t.size)
        cells = [
            [f(v) for v in col[lo:hi].tolist()] for f, col in zip(formats, cols, strict=True)
        ]
        chunk = t[lo:hi]
        if d.time_format in ("s", "ms"):
            tv = chunk if d.time_format == "s" else units.from_si(chunk, "ms")
            cells.insert(0, [time_fmt(v) for v in tv.tolist()])
        else:
            clocks = [_clock_text(c, clock_digits, d.decimal) for c in of_day[lo:hi].tolist()]
            if d.time_format == "clock":
                cells.insert(0, clocks)
            else:
                days = [dates[k] for k in day[lo:hi].tolist()]
                if d.time_format == "datetime":
                    cells.insert(0, [f"{a} {b}" for a, b in zip(days, clocks, strict=True)])
                else:
                    cells[:0] = [days, clocks]
        text = end.join(f"{q}{joiner.join(r)}{q}" for r in zip(*cells, strict=True)) + end
        fh.write(text.encode(d.encoding.replace("-sig", "") if d.encoding != "utf-16"
                             else "utf-16-le"))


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
