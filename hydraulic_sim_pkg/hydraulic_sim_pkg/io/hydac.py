"""Read HYDAC data-logger text exports (HMG 3010 / HMG 4000 class) into SI.

``read_hydac(path)`` returns a :class:`Measurement`; ``HydacFile(path).blocks()`` streams a
file too large for memory block by block. The layout is detected, not assumed (see
:mod:`.hydac_dialect`). The numeric block is parsed in chunks of a few MB: each chunk is
checked for bytes that cannot be part of a number, its thousands separators are checked and
removed, then a compiled one-pass parser (:mod:`.hydac_fastparse`, numba) reads plain
decimals; anything it does not take (exponents, spaces, any doubt) goes to the general
path: decimal commas become points (``bytes.translate``) and ``numpy.loadtxt`` parses the
whole chunk at once. Only when a chunk fails is it walked line by line, to name the line.

A clock-time column (``09:26:53.0001``) is read as three more numeric fields (``:`` taken
for the separator) and continues past midnight on the next day; double quotes around
fields are checked (each opens or closes a field) and removed before parsing.

Bad input ends in :class:`LoggerFileError` (file, line, what was expected), never in
silently wrong numbers. The one repair made, and listed in ``Measurement.repairs``: a last
line without a line end (a recording cut off while writing) is dropped, since its last
value may be cut short. Blank lines after the data are ignored (a note).
"""

from __future__ import annotations

import codecs
import io
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Final

import numpy as np

from .. import units
from ..errors import LoggerFileError
from .hydac_dialect import SAMPLE_BYTES, clock_seconds, detect
from .hydac_fastparse import parse_numeric
from .hydac_model import Channel, ChannelInfo, Dialect, HeaderInfo, Measurement

__all__ = ["Block", "HydacFile", "read_hydac"]

CHUNK_BYTES: Final = 4 * 1024 * 1024
_TAIL_BYTES: Final = 64 * 1024  # even: UTF-16 stays aligned
_PERIOD_TOLERANCE: Final = 0.01  # relative; header period vs. the time column's median step


@dataclass
class Block:
    """Consecutive samples: ``time`` [s] (file time base), ``values`` (rows, channels) in SI."""

    first_line: int
    time: np.ndarray
    values: np.ndarray


def _available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux MemAvailable), or None."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


class HydacFile:
    """An opened logger export: its dialect and header, read from the first bytes only.

    ``path``: the export. Raises :class:`LoggerFileError` if the layout cannot be detected.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self.size = os.path.getsize(self.path)
            with open(self.path, "rb") as fh:
                sample = fh.read(SAMPLE_BYTES)
                tail = b""
                if self.size > SAMPLE_BYTES + _TAIL_BYTES:
                    fh.seek(self.size - _TAIL_BYTES)
                    tail = fh.read()
        except OSError as exc:
            raise LoggerFileError(f"cannot open: {exc.strerror}", path=self.path) from exc
        self.dialect: Dialect
        self.header: HeaderInfo
        self.dialect, self.header = detect(self.path, sample, tail)
        self.repairs: list[str] = []
        self.notes: list[str] = list(self.header.notes)
        d = self.dialect
        self._sep = d.separator.encode()
        ncols = self.header.time_columns + len(self.header.channels)
        self._ncols = ncols
        self._numeric_cols = (
            ncols if d.time_format in ("s", "ms") else ncols - self.header.time_columns
        )
        if d.time_format == "clock":  # hh:mm:ss read as three numeric fields (':' -> separator)
            self._numeric_cols = ncols + 2
        allowed = b"0123456789+-eE \r\n" + self._sep + d.decimal.encode() + d.thousands.encode()
        self._allowed = allowed + (b":" if d.time_format == "clock" else b"")
        self._colon_table = bytes.maketrans(b":", self._sep)
        self._dec_table = bytes.maketrans(b",", b".") if d.decimal == "," else None
        if d.thousands:
            t, dm = re.escape(d.thousands.encode()), re.escape(d.decimal.encode())
            self._bad_grouping = re.compile(
                rb"(?<![0-9])" + t + rb"|" + t + rb"(?![0-9]{3}(?![0-9]))|" + dm + rb"[0-9]*" + t
            )
        else:
            self._bad_grouping = None
        self._scales = [
            units.to_si(1.0, c.unit) - units.to_si(0.0, c.unit) for c in self.header.channels
        ]
        self._offsets = [units.to_si(0.0, c.unit) for c in self.header.channels]
        self._time_scale = 1e-3 if d.time_format == "ms" else 1.0
        self._absolute_time = d.time_format in ("clock", "datetime", "date+time")
        self._clock_last: float | None = None  # clock column: the last clock time read [s]
        self._clock_days = 0  # midnights passed
        self._ref_ordinal: int | None = None  # date of the first sample (date/time columns)
        self._t0: float | None = None  # its seconds after that midnight

    # -- streaming --------------------------------------------------------------------------

    def _text_chunks(self, chunk_bytes: int) -> Iterator[tuple[int, bytes, bool]]:
        """(first line, bytes of whole lines, is_last) from the data block on.

        The bytes are ASCII-compatible (UTF-16 is re-encoded). A final piece without a line
        end is returned as its own chunk with ``is_last`` True.
        """
        d = self.dialect
        utf16 = d.encoding.startswith("utf-16")
        decoder = codecs.getincrementaldecoder(d.encoding)() if utf16 else None
        line = self.header.data_line
        rest = b""
        with open(self.path, "rb") as fh:
            if utf16:
                assert decoder is not None
                decoder.decode(fh.read(self.header.data_offset), final=False)  # BOM + header
            else:
                fh.seek(self.header.data_offset)
            while True:
                raw = fh.read(chunk_bytes)
                if decoder is not None:
                    try:
                        raw = decoder.decode(raw, final=not raw).encode("utf-8", "replace")
                    except UnicodeDecodeError as exc:
                        raise LoggerFileError(
                            f"invalid {d.encoding} data ({exc.reason})", path=self.path, line=line
                        ) from None
                if not raw:
                    break
                buf = rest + raw
                cut = buf.rfind(b"\n") + 1
                rest = buf[cut:]
                if cut:
                    yield line, buf[:cut], False
                    line += buf.count(b"\n", 0, cut)
                del buf, raw
        if rest:
            yield line, rest, True

    def blocks(self, chunk_bytes: int = CHUNK_BYTES) -> Iterator[Block]:
        """Parse the data block chunk by chunk (SI values, time checked strictly increasing).

        Each block holds whole lines. Repairs and notes are added to ``self.repairs`` and
        ``self.notes`` as they are made.
        """
        last_t: float | None = None
        last_line = 0
        pending_blank: int | None = None
        for first_line, buf, is_last in self._text_chunks(chunk_bytes):
            if is_last:
                if buf.strip():
                    shown = buf.decode("utf-8", "replace").strip()[:60]
                    self.repairs.append(
                        f"line {first_line}: dropped the last line {shown!r}: it has no line end "
                        "(recording cut off while writing), so its last value may be cut short"
                    )
                continue
            # blank lines are allowed only at the end of the file
            stripped = buf.rstrip(b"\r\n\t ")
            if pending_blank is not None and stripped:
                raise LoggerFileError(
                    "blank line inside the data block (expected a data line)",
                    path=self.path,
                    line=pending_blank,
                )
            blank_lines = buf[len(stripped) :].count(b"\n") - (1 if stripped else 0)
            if blank_lines > 0:
                pending_blank = first_line + stripped.count(b"\n") + (1 if stripped else 0)
                buf = stripped + b"\n" if stripped else b""
            if not buf:
                continue
            time_s, values = self._parse_chunk(buf, first_line)
            if self._t0 is None:
                self._t0 = float(time_s[0]) if self._absolute_time else 0.0
            if self._absolute_time:
                time_s -= self._t0
            self._check_time(time_s, first_line, last_t, last_line)
            last_t = float(time_s[-1])
            last_line = first_line + len(time_s) - 1
            for k, (scale, offset) in enumerate(zip(self._scales, self._offsets, strict=True)):
                col = values[:, k]
                col *= scale
                if offset:
                    col += offset
            yield Block(first_line, time_s, values)
        if pending_blank is not None:
            self.notes.append(f"blank lines after the data (from line {pending_blank}) ignored")

    # -- parsing ----------------------------------------------------------------------------

    def _parse_chunk(self, buf: bytes, first_line: int) -> tuple[np.ndarray, np.ndarray]:
        """(time [s, file base], channel values in file units) of whole lines ``buf``."""
        d = self.dialect
        nt = self.header.time_columns
        time_s: np.ndarray | None = None
        original = buf
        if d.quote or b'"' in buf:
            buf = self._unquote(buf, first_line)
        numeric = buf
        rows = buf.count(b"\n")
        if d.time_format == "clock":
            return self._parse_clock(buf, rows, first_line, original)
        if d.time_format in ("datetime", "date+time"):
            time_s, numeric = self._split_datetime(buf, first_line)
        arr = self._parse_numeric(numeric, rows, first_line, original)
        if time_s is None:
            time_s = arr[:, 0] * self._time_scale
            values = arr[:, nt:]
        else:
            values = arr
        return np.ascontiguousarray(time_s), np.array(values, dtype=np.float64, order="F")

    def _unquote(self, buf: bytes, first_line: int) -> bytes:
        """``buf`` without the double quotes around its fields.

        Every quote must open a field (after a separator or at a line start) or close one
        (before a separator or the line end), as many opening as closing; anything else is
        named with its line by the line walk.
        """
        sep = self._sep
        quotes = buf.count(b'"')
        opening = buf.count(sep + b'"') + buf.count(b'\n"') + buf.startswith(b'"')
        closing = buf.count(b'"' + sep) + buf.count(b'"\n') + buf.count(b'"\r\n')
        if quotes != opening + closing or opening != closing:
            self._locate_error(buf, first_line)
            raise LoggerFileError(
                f"lines {first_line}-{first_line + buf.count(b'\n') - 1}: unbalanced double "
                "quotes (expected each field either in quotes or not)",
                path=self.path,
                line=first_line,
            )
        return buf.replace(b'"', b"")

    def _parse_clock(
        self, buf: bytes, rows: int, first_line: int, original: bytes
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lines ``hh:mm:ss.ffff;values...``: (time [s after the first date's midnight], values).

        Fast path: ``:`` becomes the separator and the clock three numeric fields. Where that
        does not parse (a clock written with another decimal mark than the values, a clock
        without seconds), each clock is read on its own (:func:`clock_seconds`).
        """
        arr = None
        numeric = buf.translate(self._colon_table)
        if not numeric.translate(None, self._allowed) and self._bad_grouping is None:
            arr = parse_numeric(numeric, self.dialect.separator, self.dialect.decimal,
                                self._numeric_cols)
        if arr is not None:
            hh, mm, ss = arr[:, 0], arr[:, 1], arr[:, 2]
            bad = ~((hh >= 0) & (hh < 24) & (hh == np.floor(hh)) & (mm >= 0) & (mm < 60)
                    & (mm == np.floor(mm)) & (ss >= 0) & (ss < 61))
            if bad.any():
                arr = None  # the line walk names the line
            else:
                clock = hh * 3600.0 + mm * 60.0 + ss
                values = arr[:, 3:]
        if arr is None:
            clock, rest = self._split_clock(buf, first_line)
            values = self._parse_numeric(rest, rows, first_line, original,
                                         len(self.header.channels))
        return self._unwrap_midnight(clock), np.array(values, dtype=np.float64, order="F")

    def _split_clock(self, buf: bytes, first_line: int) -> tuple[np.ndarray, bytes]:
        """The clock column [s after midnight] and the numeric rest, line by line."""
        sep = self.dialect.separator
        text = buf.decode("utf-8", "replace")
        clock = np.empty(text.count("\n"), dtype=np.float64)
        rest: list[str] = []
        for k, line in enumerate(text.splitlines()):
            cell, found, tail = line.partition(sep)
            if not found:
                self._locate_error(buf, first_line)
            try:
                clock[k] = clock_seconds(cell)
            except ValueError as exc:
                raise LoggerFileError(
                    f"clock time {cell.strip()!r} in column 'time': {exc} (expected "
                    "hh:mm:ss.ffff, a time of day)",
                    path=self.path,
                    line=first_line + k,
                ) from None
            rest.append(tail)
        return clock, ("\n".join(rest) + "\n").encode("utf-8")

    def _unwrap_midnight(self, clock: np.ndarray) -> np.ndarray:
        """Clock times [s of day] as seconds after the first day's midnight.

        A clock that steps back by more than 12 h has passed midnight (a day is added from
        there on); a smaller step back stays and is refused as time going back.
        """
        prev = np.empty_like(clock)
        prev[0] = clock[0] if self._clock_last is None else self._clock_last
        prev[1:] = clock[:-1]
        wraps = np.cumsum(clock - prev < -43200.0)
        time_s = clock + 86400.0 * (self._clock_days + wraps)
        self._clock_days += int(wraps[-1]) if wraps.size else 0
        self._clock_last = float(clock[-1]) if clock.size else self._clock_last
        return time_s

    def _parse_numeric(
        self, numeric: bytes, rows: int, first_line: int, original: bytes,
        ncols: int | None = None,
    ) -> np.ndarray:
        """``rows`` lines of ``ncols`` numbers (default: the file's numeric columns)."""
        ncols = self._numeric_cols if ncols is None else ncols
        ok = not numeric.translate(None, self._allowed)
        if ok and self._bad_grouping is not None:
            ok = self._bad_grouping.search(numeric) is None
            if ok:
                numeric = numeric.replace(self.dialect.thousands.encode(), b"")
        arr = None
        if ok:
            arr = parse_numeric(numeric, self.dialect.separator, self.dialect.decimal, ncols)
        if ok and arr is None:
            if self._dec_table is not None:
                numeric = numeric.translate(self._dec_table)
            try:
                arr = np.loadtxt(
                    io.BytesIO(numeric),
                    delimiter=self.dialect.separator,
                    comments=None,
                    dtype=np.float64,
                    ndmin=2,
                )
            except ValueError:
                arr = None
        if arr is None or arr.shape != (rows, ncols) or not np.isfinite(arr).all():
            self._locate_error(original, first_line)
            raise LoggerFileError(  # the line walk found nothing: still refuse the chunk
                f"lines {first_line}-{first_line + rows - 1} cannot be parsed as "
                f"{ncols} numbers per line",
                path=self.path,
                line=first_line,
            )
        return arr

    def _split_datetime(self, buf: bytes, first_line: int) -> tuple[np.ndarray, bytes]:
        """Time [s since the first date's midnight] and the numeric rest of each line."""
        d = self.dialect
        nt = self.header.time_columns
        text = buf.decode("utf-8", "replace")
        times = np.empty(text.count("\n"), dtype=np.float64)
        rest: list[str] = []
        day_seconds: dict[str, float] = {}
        for k, line in enumerate(text.splitlines()):
            parts = line.split(d.separator, nt)
            if len(parts) <= nt:
                self._locate_error(buf, first_line)
            if nt == 1:
                date, _, clock = parts[0].strip().strip('"').replace("T", " ").partition(" ")
            else:
                date, clock = parts[0].strip().strip('"'), parts[1].strip().strip('"')
            try:
                day = day_seconds.get(date)
                if day is None:
                    ordinal = datetime.strptime(date, d.date_format).toordinal()
                    if self._ref_ordinal is None:
                        self._ref_ordinal = ordinal
                    day = day_seconds[date] = (ordinal - self._ref_ordinal) * 86400.0
                times[k] = day + clock_seconds(clock)
            except ValueError as exc:
                raise LoggerFileError(
                    f"time stamp {date} {clock!r}: {exc} (expected date "
                    f"{d.date_format} and hh:mm:ss)",
                    path=self.path,
                    line=first_line + k,
                ) from None
            rest.append(parts[nt])
        return times, ("\n".join(rest) + "\n").encode("utf-8")

    def _locate_error(self, buf: bytes, first_line: int) -> None:
        """Walk ``buf`` line by line and raise the first error with its line number."""
        d = self.dialect
        names = self._column_names()
        text = buf.decode("utf-8", "replace")
        for k, line in enumerate(text.split("\n")[:-1]):
            lineno = first_line + k
            line = line.rstrip("\r")
            if not line.strip():
                raise LoggerFileError(
                    "blank line inside the data block (expected a data line)",
                    path=self.path,
                    line=lineno,
                )
            cells = line.split(d.separator)
            if len(cells) != self._ncols:
                raise LoggerFileError(
                    f"{len(cells)} fields, expected {self._ncols} ({', '.join(names)})"
                    f"{self._line_time(cells)}",
                    path=self.path,
                    line=lineno,
                )
            first = 0 if d.time_format in ("s", "ms") else self.header.time_columns
            for col in range(first, self._ncols):
                try:
                    self._check_cell(self._field(cells[col], names[col], lineno), names[col],
                                     lineno)
                except LoggerFileError as exc:
                    if col < self.header.time_columns:
                        raise
                    raise LoggerFileError(f"{exc.message}{self._line_time(cells)}",
                                          path=self.path, line=lineno) from None
            if d.time_format == "clock":
                try:
                    clock_seconds(self._field(cells[0], names[0], lineno))
                except ValueError as exc:
                    raise LoggerFileError(
                        f"clock time {cells[0].strip()!r} in column 'time': {exc} (expected "
                        "hh:mm:ss.ffff, a time of day)",
                        path=self.path,
                        line=lineno,
                    ) from None

    def _line_time(self, cells: list[str]) -> str:
        """``" at time ..."``: where a bad value sits in the record, from its line's time
        column as written (a logger's user looks for the moment, not the line); "" when
        that column is not readable either."""
        nt = self.header.time_columns
        stamp = " ".join(c.strip().strip('"') for c in cells[:nt])
        if self.dialect.time_format in ("s", "ms"):
            try:
                value = float(stamp.replace(self.dialect.decimal, ".")) * self._time_scale
            except ValueError:
                return ""
            return f" at time {value:.6g} s of the record" if np.isfinite(value) else ""
        return f" at time {stamp}" if stamp else ""

    def _field(self, cell: str, name: str, lineno: int) -> str:
        """A cell without its surrounding blanks and double quotes (misplaced quotes refused)."""
        text = cell.strip()
        if len(text) >= 2 and text[0] == text[-1] == '"':
            text = text[1:-1].strip()
        if '"' in text:
            raise LoggerFileError(
                f"misplaced double quote in {cell.strip()!r} in column {name!r} (expected "
                'a field either in quotes, "12,5", or not)',
                path=self.path,
                line=lineno,
            )
        return text

    def _check_cell(self, cell: str, name: str, lineno: int) -> None:
        d = self.dialect
        if not cell:
            raise LoggerFileError(
                f"missing value in column {name!r} (expected a number)", path=self.path, line=lineno
            )
        if re.fullmatch(r"[+-]?(nan|inf|infinity)", cell, re.IGNORECASE):
            raise LoggerFileError(
                f"{cell!r} in column {name!r} (expected a finite number)",
                path=self.path,
                line=lineno,
            )
        text = cell
        if d.thousands:
            if d.thousands in text and not re.fullmatch(
                rf"[+-]?\d{{1,3}}(?:{re.escape(d.thousands)}\d{{3}})*(?:{re.escape(d.decimal)}\d*)?(?:[eE][+-]?\d+)?",
                text,
            ):
                raise LoggerFileError(
                    f"{cell!r} in column {name!r}: misplaced thousands separator {d.thousands!r}",
                    path=self.path,
                    line=lineno,
                )
            text = text.replace(d.thousands, "")
        if d.decimal == ",":
            if "." in text:
                raise LoggerFileError(
                    f"{cell!r} in column {name!r}: '.' in a file whose decimal mark is ','",
                    path=self.path,
                    line=lineno,
                )
            text = text.replace(",", ".")
        elif "," in text:
            raise LoggerFileError(
                f"{cell!r} in column {name!r}: ',' in a file whose decimal mark is '.'",
                path=self.path,
                line=lineno,
            )
        try:
            value = float(text) if re.fullmatch(r"[0-9+\-.eE]+", text) else None
        except ValueError:
            value = None
        if value is None:
            raise LoggerFileError(
                f"non-numeric cell {cell!r} in column {name!r} (expected a number with "
                f"decimal mark {d.decimal!r})",
                path=self.path,
                line=lineno,
            )
        if not np.isfinite(value):
            raise LoggerFileError(
                f"{cell!r} in column {name!r} is out of range (expected a finite number)",
                path=self.path,
                line=lineno,
            )

    def _column_names(self) -> list[str]:
        h = self.header
        time = ["time"] if h.time_columns == 1 else ["date", "time"]
        return time + [f"{c.label} [{c.unit}]" for c in h.channels]

    def _check_time(
        self, t: np.ndarray, first_line: int, last_t: float | None, last_line: int
    ) -> None:
        if last_t is not None:
            t = np.concatenate(([last_t], t))
            first_line = last_line
        step = np.diff(t)
        bad = np.flatnonzero(~(step > 0))
        if bad.size:
            i = int(bad[0])
            what = "repeats" if step[i] == 0 else "goes back from"
            raise LoggerFileError(
                f"time {t[i + 1]:.9g} s {what} {t[i]:.9g} s on line {first_line + i} "
                "(expected strictly increasing time stamps)",
                path=self.path,
                line=first_line + i + 1,
            )

    # -- whole file -------------------------------------------------------------------------

    def estimate_bytes(self) -> int:
        """Memory the SI arrays of the whole file will need (estimated from the file size)."""
        data_bytes = max(self.size - self.header.data_offset, 0)
        per_value = 3.0 if self.dialect.encoding.startswith("utf-16") else 1.5
        # a number takes at least ~3 bytes of text (digit, mark, separator): a safe bound
        values = data_bytes / (per_value * 2)
        return int(values * 8)

    def read(
        self, *, chunk_bytes: int = CHUNK_BYTES, memory_limit: int | None = None
    ) -> Measurement:
        """The whole file as a :class:`Measurement`.

        ``memory_limit``: bytes the arrays may take (default: what the machine has free). A
        file that would need more is refused with :class:`LoggerFileError` before it is
        read; stream it with :meth:`blocks` instead.
        """
        limit = memory_limit if memory_limit is not None else _available_memory()
        need = self.estimate_bytes()
        if limit is not None and need > limit:
            raise LoggerFileError(
                f"file of {self.size / 1e6:.0f} MB needs up to {need / 1e6:.0f} MB as arrays, "
                f"{limit / 1e6:.0f} MB available (read it in blocks: HydacFile.blocks())",
                path=self.path,
            )
        times: list[np.ndarray] = []
        blocks: list[np.ndarray] = []
        for block in self.blocks(chunk_bytes):
            times.append(block.time)
            blocks.append(block.values)
        if not times:
            raise LoggerFileError(
                "no complete data line (expected at least one sample)",
                path=self.path,
                line=self.header.data_line,
            )
        n = sum(t.size for t in times)
        time = np.concatenate(times)
        del times
        columns = [np.empty(n, dtype=np.float64) for _ in self.header.channels]
        pos = 0
        blocks.reverse()
        while blocks:  # move block by block, freeing each: never hold the data twice
            block = blocks.pop()
            rows = block.shape[0]
            for k, col in enumerate(columns):
                col[pos : pos + rows] = block[:, k]
            pos += rows
            del block
        channels = [
            Channel(info, col) for info, col in zip(self.header.channels, columns, strict=True)
        ]
        period = self._sample_period(time)
        start = self.header.start_time
        if self.dialect.time_format in ("clock", "datetime", "date+time"):
            start = self._first_stamp()
        return Measurement(
            path=self.path,
            dialect=self.dialect,
            header=self.header,
            time=time,
            channels=channels,
            sample_period=period,
            start_time=start,
            repairs=list(self.repairs),
            notes=list(self.notes),
        )

    def _first_stamp(self) -> datetime | None:
        if self.dialect.time_format == "clock" and self._t0 is not None:
            start = self.header.start_time
            if start is None:
                return None
            midnight = datetime(start.year, start.month, start.day)
            # the header's start may be a moment before the first sample, across midnight
            header_clock = (start - midnight).total_seconds()
            day = 1 if header_clock - self._t0 > 43200.0 else 0
            return midnight + timedelta(days=day, seconds=self._t0)
        if self._ref_ordinal is None or self._t0 is None:
            return None
        return datetime.fromordinal(self._ref_ordinal) + timedelta(seconds=self._t0)

    def _sample_period(self, time: np.ndarray) -> float:
        declared = self.header.sample_period_s
        if time.size < 2:
            if declared is None:
                self.notes.append("one sample and no sampling period in the header")
                return float("nan")
            return declared
        median = float(np.median(np.diff(time)))
        if declared is None:
            return median
        if abs(median - declared) > _PERIOD_TOLERANCE * declared:
            raise LoggerFileError(
                f"header says sampling period {declared:g} s, the time column steps "
                f"{median:g} s (expected them to agree within 1 %)",
                path=self.path,
                line=self.header.sample_period_line,
            )
        return declared


def read_hydac(
    path: str | Path, *, chunk_bytes: int = CHUNK_BYTES, memory_limit: int | None = None
) -> Measurement:
    """Read a HYDAC logger export into SI (see :class:`HydacFile` and :meth:`HydacFile.read`)."""
    return HydacFile(path).read(chunk_bytes=chunk_bytes, memory_limit=memory_limit)


def channel_info_by_key(measurement: Measurement, key: str) -> ChannelInfo:
    """The ``ChannelInfo`` that ``key`` names in ``measurement`` (KeyError if none)."""
    return measurement.channel(key).info
