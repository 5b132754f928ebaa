"""Typed results of reading a HYDAC logger export: dialect, channels, measurement.

No parsing here; :mod:`.hydac` fills these, :mod:`.hydac_writer` writes from them.
Values are SI (Pa, m^3/s, m, K, s) as ``numpy.float64`` arrays; the unit as written in the
file is kept beside them so a file can be written back the way it was read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from typing import Final, Literal

import numpy as np

TimeFormat = Literal["s", "ms", "clock", "datetime", "date+time"]
TIME_FORMATS: Final[tuple[TimeFormat, ...]] = ("s", "ms", "clock", "datetime", "date+time")

# strftime patterns of the date formats a logger user can choose (HMG 3010 / 4000 settings)
DATE_FORMATS: Final[tuple[str, ...]] = ("%d.%m.%Y", "%Y-%m-%d", "%m/%d/%Y", "%d/%m/%Y")

# pressure units marked absolute; every other pressure unit is a gauge reading (HSI sensors
# measure against the atmosphere), so bar, psi, Pa in a logger file are gauge pressures
ABSOLUTE_PRESSURE_UNITS: Final = frozenset({"bara", "bar(a)", "barabs", "psia", "pa(a)"})


@dataclass(frozen=True)
class Dialect:
    """How a logger export is written.

    ``encoding``: a Python codec name, one of ``utf-8``, ``utf-8-sig`` (UTF-8 with BOM),
    ``utf-16`` (with BOM), ``utf-16-le``/``utf-16-be`` (without), ``cp1252``.
    ``separator``: ``;``, ``,`` or ``\\t``. ``decimal``: ``.`` or ``,`` (never equal to the
    separator). ``thousands``: ``''`` (none), ``.``, ``,``, ``' '`` or ``'`` (never equal to
    the decimal mark). ``time_format``: ``s`` or ``ms`` (one numeric column, time since the
    start), ``clock`` (one column ``Time`` of clock times ``hh:mm:ss.ffff``, the date in the
    header block, a clock running past midnight continuing on the next day), ``datetime``
    (one column ``<date> <hh:mm:ss.ffff>``) or ``date+time`` (two columns).
    ``date_format``: strftime pattern of the dates, one of :data:`DATE_FORMATS`.
    ``header_block``: key/value lines before the column header. ``line_end``: ``\\n`` or
    ``\\r\\n``. ``quote``: every field of the column header and the data is in double quotes
    (``"12,5"``), as spreadsheet-style exports write them.
    """

    encoding: str = "utf-8"
    separator: str = ";"
    decimal: str = ","
    thousands: str = ""
    time_format: TimeFormat = "s"
    date_format: str = "%d.%m.%Y"
    header_block: bool = True
    line_end: str = "\n"
    quote: bool = False

    def __post_init__(self) -> None:
        if self.separator not in (";", ",", "\t"):
            raise ValueError(f"separator {self.separator!r}: expected ';', ',' or tab")
        if self.decimal not in (".", ","):
            raise ValueError(f"decimal mark {self.decimal!r}: expected '.' or ','")
        if self.decimal == self.separator:
            raise ValueError("decimal mark equals the separator")
        if self.thousands not in ("", ".", ",", " ", "'"):
            raise ValueError(f"thousands separator {self.thousands!r}: expected '', . , space or '")
        if self.thousands and self.thousands in (self.decimal, self.separator):
            raise ValueError("thousands separator equals the decimal mark or the separator")
        if self.time_format not in TIME_FORMATS:
            raise ValueError(f"time format {self.time_format!r}: expected one of {TIME_FORMATS}")
        if self.date_format not in DATE_FORMATS:
            raise ValueError(f"date format {self.date_format!r}: expected one of {DATE_FORMATS}")
        if self.line_end not in ("\n", "\r\n"):
            raise ValueError("line end: expected '\\n' or '\\r\\n'")

    def describe(self) -> dict[str, object]:
        """The dialect as plain JSON-able values."""
        return {
            "encoding": self.encoding,
            "separator": {"\t": "tab"}.get(self.separator, self.separator),
            "decimal": self.decimal,
            "thousands": self.thousands or None,
            "time_format": self.time_format,
            "date_format": self.date_format,
            "header_block": self.header_block,
            "line_end": {"\n": "LF", "\r\n": "CRLF"}[self.line_end],
            "quote": self.quote,
        }


@dataclass(frozen=True)
class ChannelInfo:
    """One column of the export as its header names it.

    ``label``: the header text without the unit (``A: p1``); ``name``: the user's channel
    name (``p1``); ``logger_id``: the device's channel letter if given (``A``), else ``None``;
    ``unit``: as written (``bar``); ``si_unit``: what it converts to (``Pa``); ``column``:
    0-based column index in the file.
    """

    label: str
    name: str
    logger_id: str | None
    unit: str
    si_unit: str
    column: int

    @property
    def is_pressure(self) -> bool:
        return self.si_unit == "Pa"

    @property
    def is_gauge(self) -> bool:
        """True for a pressure read relative to the atmosphere (HSI transducers: bar, psi)."""
        unit = self.unit.strip().lower().replace(" ", "")
        return self.is_pressure and unit not in ABSOLUTE_PRESSURE_UNITS

    def matches(self, key: str) -> bool:
        """True when ``key`` names this channel (label, name or logger id; case-insensitive)."""
        k = key.strip().casefold()
        names = {self.label.casefold(), self.name.casefold()}
        if self.logger_id:
            names.add(self.logger_id.casefold())
        return k in names


@dataclass
class Channel:
    """A channel with its values: ``values`` in ``info.si_unit`` (float64, one per sample)."""

    info: ChannelInfo
    values: np.ndarray

    @property
    def name(self) -> str:
        return self.info.name

    @property
    def unit(self) -> str:
        return self.info.unit

    @property
    def si_unit(self) -> str:
        return self.info.si_unit


@dataclass
class HeaderInfo:
    """What the lines before the data say: metadata, columns, where the data begin."""

    metadata: dict[str, str]
    channels: list[ChannelInfo]
    time_columns: int  # 1 or 2 leading columns hold the time
    time_unit: str  # 's', 'ms', or '' for date/time columns
    data_line: int  # 1-based line number of the first data line
    data_offset: int  # byte offset of the first data line
    start_time: datetime | None
    sample_period_s: float | None  # from the header block, if it states one
    device: str | None = None
    serial_number: str | None = None
    measurement_name: str | None = None
    comment: str | None = None
    sample_period_line: int | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class Measurement:
    """A logger recording in SI.

    ``time``: seconds since the first sample's time (float64, strictly increasing);
    ``start_time``: wall time of ``time == 0`` as the logger wrote it (naive, logger's local
    clock) or ``None``; ``sample_period``: seconds (the header's if given, else the median
    step); ``repairs``: every change the reader made to the file's content (such as a dropped
    incomplete last line); ``notes``: observations that change no value.
    """

    path: str
    dialect: Dialect
    header: HeaderInfo
    time: np.ndarray
    channels: list[Channel]
    sample_period: float
    start_time: datetime | None
    repairs: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def metadata(self) -> dict[str, str]:
        return self.header.metadata

    @property
    def n_samples(self) -> int:
        return int(self.time.size)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last sample."""
        return float(self.time[-1] - self.time[0]) if self.time.size else 0.0

    @property
    def sample_rate(self) -> float:
        return 1.0 / self.sample_period if self.sample_period > 0 else float("nan")

    def channel(self, key: str) -> Channel:
        """The channel that ``key`` names (label, name or logger id); KeyError if none."""
        for ch in self.channels:
            if ch.info.matches(key):
                return ch
        names = ", ".join(ch.info.label for ch in self.channels)
        raise KeyError(f"no channel {key!r} in {self.path} (channels: {names})")
