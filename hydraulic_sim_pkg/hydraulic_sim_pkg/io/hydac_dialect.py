"""Find out how a HYDAC logger export is written, from its first few hundred KB.

No public description of the HMGWIN / CMWIN export layout exists, and the device lets its
user choose the date format and the decimal mark (see SEED_FACTS, "Logger files"), so
nothing is assumed. The layout this module recognises::

    Device;HMG 4000                      <- header block: key/value lines (optional)
    Serial number;12345678
    Start;24.05.2024 14:03:12
    Sampling period;0,1 ms
    Comment;...
                                         <- blank lines are allowed here
    Time [s];A: P1 [bar];B: T [°C]       <- column header: name [unit] or name (unit)
    0,0000;12,5;41,2                     <- data: one sample per line
    ...

The time column is a number (``Time [s]``, ``Time [ms]``), a clock time (``Time`` with
``09:26:53.0001``, the date in the header block's ``Start`` or ``Date``), a date and time
(``Date/Time``) or two columns ``Date`` and ``Time``. Any field may be in double quotes.

The order of detection: encoding (BOM, NUL pattern, strict UTF-8, else cp1252), the
separator (the one of tab, ``;``, ``,`` that splits the column header and the first data
lines into the same number of fields), the decimal mark and thousands separator (from the
numeric cells of the sample), the time column(s), the channels' units, the date format.
Every doubt that cannot be settled becomes a :class:`LoggerFileError` naming file and line,
or a note in ``HeaderInfo.notes`` when the choice cannot change a value.
"""

from __future__ import annotations

import codecs
import re
from datetime import datetime
from pathlib import Path
from typing import Final

from .. import units
from ..errors import LoggerFileError
from .hydac_model import DATE_FORMATS, ChannelInfo, Dialect, HeaderInfo, TimeFormat

SAMPLE_BYTES: Final = 256 * 1024
_MIN_DATA_LINES: Final = 5  # data lines that must agree before the data block is believed
SEPARATORS: Final = ("\t", ";", ",")
_VOTE_LINES: Final = 400  # data lines at the start (and at the end) that vote on the decimal mark

_NUMBER = re.compile(r"^[+-]?(?:\d[\d.,' ]*)?[.,]?\d+(?:[eE][+-]?\d+)?$")
_DATE = r"(?:\d{1,2}[./-]\d{1,2}[./-]\d{2,4}|\d{4}-\d{1,2}-\d{1,2})"
_CLOCK = r"\d{1,2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?"
_DATETIME = re.compile(rf"^{_DATE}(?:[ T]{_CLOCK})?$")
_CLOCK_ONLY = re.compile(rf"^{_CLOCK}$")
_NAN = re.compile(r"^[+-]?(nan|inf|infinity|-+|n/?a|#+)$", re.IGNORECASE)
_COLUMN = re.compile(
    r"^(?:(?P<id>[A-P]\d{0,2})\s*:\s*)?(?P<name>.*?)\s*"
    r"(?:\[(?P<u1>[^\]]*)\]|\((?P<u2>[^)]*)\)|/\s*(?P<u3>[^/\s]+))\s*$"
)
_TIME_NAMES: Final = frozenset({"time", "zeit", "t", "timestamp", "zeitstempel", "rel. time"})
_DATE_NAMES: Final = frozenset({"date", "datum"})
_DATETIME_NAMES: Final = frozenset(
    {"date/time", "datetime", "date time", "datum/zeit", "datum/uhrzeit", "date_time"}
)
_CLOCK_NAMES: Final = frozenset({"time", "zeit", "uhrzeit", "clock"})

# header keys (case-insensitive, English and German) -> meaning
_KEYS: Final[dict[str, str]] = {
    "device": "device",
    "device type": "device",
    "instrument": "device",
    "gerät": "device",
    "geraet": "device",
    "serial number": "serial",
    "serial no.": "serial",
    "serial no": "serial",
    "serial": "serial",
    "s/n": "serial",
    "seriennummer": "serial",
    "measurement": "name",
    "measurement name": "name",
    "name": "name",
    "messung": "name",
    "file name": "name",
    "start": "start",
    "start time": "start",
    "start date": "start_date",
    "startzeit": "start",
    "trigger time": "start",
    "date": "start_date",
    "datum": "start_date",
    "time": "start_clock",
    "uhrzeit": "start_clock",
    "sampling period": "period",
    "sample period": "period",
    "sampling interval": "period",
    "sample interval": "period",
    "interval": "period",
    "abtastzeit": "period",
    "messintervall": "period",
    "sampling rate": "period",
    "sample rate": "period",
    "abtastrate": "period",
    "comment": "comment",
    "comments": "comment",
    "kommentar": "comment",
    "note": "comment",
    "date format": "date_format",
}
_DATE_FORMAT_NAMES: Final[dict[str, str]] = {
    "dd.mm.yyyy": "%d.%m.%Y",
    "yyyy-mm-dd": "%Y-%m-%d",
    "mm/dd/yyyy": "%m/%d/%Y",
    "dd/mm/yyyy": "%d/%m/%Y",
}
DATE_FORMAT_LABELS: Final[dict[str, str]] = {v: k.upper() for k, v in _DATE_FORMAT_NAMES.items()}


def sniff_encoding(raw: bytes, path: str) -> str:
    """The codec of a file whose first bytes are ``raw``; LoggerFileError for binary data."""
    if not raw.strip(b" \t\r\n\x00"):
        raise LoggerFileError("empty file (expected a logger text export)", path=path, line=1)
    if raw.startswith(codecs.BOM_UTF8):
        return "utf-8-sig"
    if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        return "utf-16"
    head = raw[:4096]
    if len(head) >= 4 and b"\x00" in head:
        even, odd = head[0::2], head[1::2]
        if odd.count(0) > 0.9 * len(odd) and even.count(0) < 0.1 * len(even):
            return "utf-16-le"
        if even.count(0) > 0.9 * len(even) and odd.count(0) < 0.1 * len(odd):
            return "utf-16-be"
        raise LoggerFileError(
            "binary data (NUL bytes) where a text export was expected", path=path, line=1
        )
    try:
        codecs.getincrementaldecoder("utf-8")().decode(raw, final=False)
    except UnicodeDecodeError:
        pass
    else:
        return "utf-8"
    try:
        raw.decode("cp1252")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise LoggerFileError(
            f"byte 0x{raw[exc.start]:02x} is neither UTF-8 nor cp1252 text (binary file?)",
            path=path,
            line=line,
        ) from None
    if sum(b < 9 or 13 < b < 32 for b in head) > 0.01 * len(head):
        raise LoggerFileError("control bytes where a text export was expected", path=path, line=1)
    return "cp1252"


def bom_length(encoding: str) -> int:
    return {"utf-8-sig": 3, "utf-16": 2}.get(encoding, 0)


def _cells(line: str, sep: str) -> list[str]:
    return [c.strip().strip('"').strip() for c in line.rstrip("\r\n").split(sep)]


def _is_value(cell: str) -> bool:
    return bool(_NUMBER.match(cell) or _DATETIME.match(cell) or _CLOCK_ONLY.match(cell))


def _is_data(line: str, sep: str) -> int:
    """Number of fields if ``line`` looks like a data line under ``sep`` (else 0)."""
    cells = _cells(line, sep)
    if len(cells) < 2:
        return 0
    numeric = 0
    for cell in cells:
        if _is_value(cell):
            numeric += 1
        elif cell and not _NAN.match(cell):
            return 0
    return len(cells) if numeric else 0


def _find_data(lines: list[str], sep: str, complete: bool) -> int | None:
    """Index of the first data line under ``sep``, or None.

    A line starts the data when most of the non-empty lines after it (up to
    :data:`_MIN_DATA_LINES` * 2) look like data with as many fields: a bad cell among the
    first lines is then reported by the parser with its line number, not taken for header.
    """
    for i, line in enumerate(lines):
        n = _is_data(line, sep)
        if not n:
            continue
        following = [ln for ln in lines[i + 1 :] if ln.strip()][: 2 * _MIN_DATA_LINES]
        if complete and following and not following[-1].endswith("\n"):
            following = following[:-1]  # a possibly truncated last line proves nothing
        agree = sum(_is_data(ln, sep) == n for ln in following)
        if agree >= 0.6 * len(following):
            return i
    return None


def _split_unit(cell: str) -> tuple[str | None, str, str | None]:
    match = _COLUMN.match(cell)
    if not match:
        ident, _, name = (
            cell.partition(":") if re.match(r"^[A-P]\d{0,2}\s*:", cell) else ("", "", cell)
        )
        return (ident.strip() or None), name.strip(), None
    unit = next(u for u in (match["u1"], match["u2"], match["u3"]) if u is not None)
    return match["id"], match["name"].strip(), unit.strip()


def _parse_number(text: str) -> float:
    """A header number such as ``0,1`` or ``1.000,5`` (one decimal mark, optional grouping)."""
    t = text.strip().replace(" ", "").replace("'", "")
    if "," in t and "." in t:
        t = (
            t.replace(".", "").replace(",", ".")
            if t.rfind(",") > t.rfind(".")
            else t.replace(",", "")
        )
    else:
        t = t.replace(",", ".")
    return float(t)


def _parse_period(value: str) -> float | None:
    match = re.match(r"^\s*([+-]?[\d.,' ]*\d)\s*(\S*)\s*$", value)
    if not match or not match[2] or not units.is_known(match[2]):
        return None
    number = _parse_number(match[1])
    si = units.si_unit(match[2])
    if si == "s":
        return float(units.to_si(number, match[2]))
    if si == "Hz" and number > 0:
        return 1.0 / float(units.to_si(number, match[2]))
    return None


def _groupable(cells: list[str], mark: str) -> bool:
    """True when every cell reads as digits grouped in threes by ``mark`` (``1,000``)."""
    pattern = re.compile(rf"[+-]?\d{{1,3}}(?:{re.escape(mark)}\d{{3}})+")
    return all(pattern.fullmatch(c) for c in cells)


def detect_decimal(cells: list[str], sep: str) -> tuple[str, str, list[str]]:
    """(decimal mark, thousands separator, notes) from numeric data cells."""
    notes: list[str] = []
    numeric = [c for c in cells if _NUMBER.match(c)]
    thousands = ""
    for mark in (" ", "'"):
        grouped = re.compile(rf"^[+-]?\d{{1,3}}(?:{mark}\d{{3}})+(?:[.,]\d*)?$")
        if any(grouped.match(c) for c in numeric):
            thousands = mark
    both = [c for c in numeric if "," in c and "." in c]
    if sep == ",":
        decimal = "."
    elif both:
        lasts = {"," if c.rfind(",") > c.rfind(".") else "." for c in both}
        if len(lasts) > 1:
            raise ValueError("cells disagree on the decimal mark (both 1.234,5 and 1,234.5 seen)")
        decimal = lasts.pop()
        thousands = "." if decimal == "," else ","
    else:
        with_comma = [c for c in numeric if "," in c]
        with_point = [c for c in numeric if "." in c]
        grouped_comma = with_comma and _groupable(with_comma, ",")
        grouped_point = with_point and _groupable(with_point, ".")
        if with_comma and with_point and grouped_comma != grouped_point:
            # one mark cannot be a thousands separator (a group of other than three digits
            # follows it, as in 0.0001): it is the decimal mark, the other groups thousands
            decimal, thousands = (".", ",") if grouped_comma else (",", ".")
            if decimal == sep:
                raise ValueError(f"decimal mark {decimal!r} equals the separator")
            return decimal, thousands, notes
        if with_comma and with_point:  # the minority is wrong: the parser names its line
            with_comma, with_point = (
                (with_comma, []) if len(with_comma) >= len(with_point) else ([], with_point)
            )
        marked = with_comma or with_point
        mark = "," if with_comma else "."
        if not marked:
            decimal = "," if sep != "," else "."
            notes.append(f"no decimal mark in the sampled values; {decimal!r} assumed")
        elif any(c.count(mark) > 1 for c in marked):
            thousands = mark
            decimal = "." if mark == "," else ","
        else:
            decimal = mark
            if all(re.search(rf"\d{re.escape(mark)}\d{{3}}$", c) for c in marked):
                notes.append(
                    f"every sampled value has 3 digits after {mark!r}: read as decimal mark"
                )
    if decimal == sep:
        raise ValueError(f"decimal mark {decimal!r} equals the separator")
    return decimal, thousands, notes


def _date_format(dates: list[str], declared: str | None, notes: list[str]) -> str:
    if declared:
        return declared
    fits = [f for f in DATE_FORMATS if _all_parse(dates, f)]
    if not fits:
        raise ValueError(
            f"date {dates[0]!r} matches none of {', '.join(DATE_FORMAT_LABELS.values())}"
        )
    preference = ("%d.%m.%Y", "%Y-%m-%d", "%d/%m/%Y", "%m/%d/%Y")
    best = min(fits, key=preference.index)
    if len(fits) > 1:
        notes.append(
            f"dates such as {dates[0]!r} fit {' and '.join(DATE_FORMAT_LABELS[f] for f in fits)}; "
            f"{DATE_FORMAT_LABELS[best]} assumed (only the start time depends on it)"
        )
    return best


def _all_parse(dates: list[str], fmt: str) -> bool:
    try:
        for d in dates:
            datetime.strptime(d, fmt)
    except ValueError:
        return False
    return True


def parse_datetime(date: str, clock: str, date_format: str) -> datetime:
    """``date`` in ``date_format`` plus ``hh:mm[:ss[.ffff]]`` (point or comma) as datetime."""
    day = datetime.strptime(date.strip(), date_format)
    seconds = clock_seconds(clock) if clock.strip() else 0.0
    whole = int(seconds)
    micro = round((seconds - whole) * 1e6)
    if micro == 1_000_000:
        whole, micro = whole + 1, 0
    return day.replace(
        hour=whole // 3600, minute=whole // 60 % 60, second=whole % 60, microsecond=micro
    )


def clock_seconds(clock: str) -> float:
    """``hh:mm[:ss[.ffff]]`` (point or comma) as seconds after midnight; ValueError if not."""
    parts = clock.strip().replace(",", ".").split(":")
    if not 2 <= len(parts) <= 3 or not all(parts):
        raise ValueError(f"{clock!r} is not hh:mm:ss")
    h, m = int(parts[0]), int(parts[1])
    s = float(parts[2]) if len(parts) == 3 else 0.0
    if not (0 <= h < 24 and 0 <= m < 60 and 0 <= s < 61):
        raise ValueError(f"{clock!r} is not a time of day")
    return h * 3600.0 + m * 60.0 + s


def _split_datetime(cell: str) -> tuple[str, str]:
    date, _, clock = cell.strip().replace("T", " ").partition(" ")
    return date, clock


def detect(
    path: str | Path, raw: bytes | None = None, tail: bytes = b""
) -> tuple[Dialect, HeaderInfo]:
    """Read the start of ``path`` and return its dialect and header.

    ``raw`` is the file's first bytes if the caller already has them (at least
    :data:`SAMPLE_BYTES` or the whole file); ``tail``: its last bytes (if beyond ``raw``),
    whose whole lines also vote on the decimal mark (the largest values are often there).
    Raises :class:`LoggerFileError` naming the line
    for anything that does not fit the layout described in this module's docstring.
    """
    path = str(path)
    if raw is None:
        with open(path, "rb") as fh:
            raw = fh.read(SAMPLE_BYTES)
    complete = len(raw) < SAMPLE_BYTES
    encoding = sniff_encoding(raw, path)
    text = codecs.getincrementaldecoder(encoding)(errors="strict").decode(raw, final=complete)
    if encoding == "utf-16" and text.startswith("\ufeff"):
        text = text[1:]
    lines = text.splitlines(keepends=True)
    if not complete and len(lines) > 2000:
        lines = lines[:2000]  # enough for any header block and the first data lines
    elif not complete and lines:
        lines = lines[:-1]  # the sample may end inside a line
    line_end = "\r\n" if lines and lines[0].endswith("\r\n") else "\n"

    sep = None
    start = None
    for candidate in SEPARATORS:
        i = _find_data(lines, candidate, complete)
        if i is None:
            continue
        header_idx = next((j for j in range(i - 1, -1, -1) if lines[j].strip()), None)
        if header_idx is None:
            continue
        if len(_cells(lines[header_idx], candidate)) == _is_data(lines[i], candidate):
            sep, start = candidate, i
            break
    if sep is None or start is None:
        if not any(_is_data(ln, s) for ln in lines for s in SEPARATORS):
            raise LoggerFileError(
                "no data lines found (expected numeric rows separated by ';', ',' or tab "
                "below a column header such as 'Time [s];P1 [bar]')",
                path=path,
                line=len(lines) or 1,
            )
        raise LoggerFileError(
            "no column header found above the data (expected a line such as "
            "'Time [s];P1 [bar]' with as many fields as the data lines)",
            path=path,
            line=1,
        )
    notes: list[str] = []
    nfields = _is_data(lines[start], sep)
    header_idx = next(j for j in range(start - 1, -1, -1) if lines[j].strip())
    names = _cells(lines[header_idx], sep)
    units_row: list[str] | None = None
    if all(units.is_known(c.strip("[]() ")) for c in names):
        units_row = [c.strip("[]() ") for c in names]
        prev = next((j for j in range(header_idx - 1, -1, -1) if lines[j].strip()), None)
        if prev is None or len(_cells(lines[prev], sep)) != nfields:
            raise LoggerFileError(
                "a units row without a row of channel names above it",
                path=path,
                line=header_idx + 1,
            )
        header_idx = prev
        names = _cells(lines[header_idx], sep)
    header_line = header_idx + 1

    # header block
    metadata: dict[str, str] = {}
    meaning: dict[str, tuple[str, int]] = {}
    for j in range(header_idx):
        line = lines[j].rstrip("\r\n")
        if not line.strip():
            continue
        key, found, value = line.partition(sep)
        value = value.rstrip(sep + " ")
        if not found or not value.strip():
            key, colon, value = line.rstrip(sep + " ").partition(":")
            if not colon:
                key, value = f"line {j + 1}", line.strip()
        key, value = key.strip().strip('"'), value.strip().strip('"')
        key, value = key.strip().rstrip(":").strip(), value.strip()
        metadata[key] = value
        if key.casefold() in _KEYS:
            meaning.setdefault(_KEYS[key.casefold()], (value, j + 1))

    data_lines = [ln for ln in lines[start : start + 4 * _VOTE_LINES] if ln.strip()][:_VOTE_LINES]
    if data_lines and not data_lines[-1].endswith("\n"):
        data_lines = data_lines[:-1] or data_lines
    quote = any(c.strip().startswith('"') for ln in data_lines[:_MIN_DATA_LINES]
                for c in ln.rstrip("\r\n").split(sep))
    # columns: time first, then channels
    first = names[0].casefold()
    _, first_name, first_unit = _split_unit(names[0])
    if units_row:
        first_unit = units_row[0] or None
        first_name = names[0]
    first_cells = _cells(data_lines[0], sep)
    time_format: TimeFormat
    clock_unit = first_unit is None or not units.is_known(first_unit)  # e.g. [hh:mm:ss]
    if (first_name.casefold() in _TIME_NAMES | _CLOCK_NAMES and clock_unit
            and _CLOCK_ONLY.match(first_cells[0])):
        time_format, time_columns, time_unit = "clock", 1, ""
    elif first_unit is not None and first_name.casefold() in _TIME_NAMES:
        if not units.is_known(first_unit) or units.si_unit(first_unit) != "s":
            raise LoggerFileError(
                f"time column {names[0]!r}: unit {first_unit!r} is not a time unit (s or ms)",
                path=path,
                line=header_line,
            )
        if first_unit.strip().lower() not in ("s", "ms"):
            raise LoggerFileError(
                f"time column {names[0]!r}: unit {first_unit!r} not supported (expected s or ms)",
                path=path,
                line=header_line,
            )
        time_format = "ms" if first_unit.strip().lower() == "ms" else "s"
        time_columns, time_unit = 1, first_unit
    elif first in _DATETIME_NAMES or (first in _TIME_NAMES and _DATETIME.match(first_cells[0])):
        time_format, time_columns, time_unit = "datetime", 1, ""
    elif first in _DATE_NAMES and len(names) > 2 and names[1].casefold() in _CLOCK_NAMES:
        time_format, time_columns, time_unit = "date+time", 2, ""
    else:
        raise LoggerFileError(
            f"first column {names[0]!r} is not a time column (expected 'Time [s]', "
            "'Time [ms]', 'Time' with clock times hh:mm:ss.ffff, 'Date/Time', or 'Date' and "
            "'Time')",
            path=path,
            line=header_line,
        )

    # decimal mark from the sampled data cells
    skip = 0 if time_format in ("s", "ms") else time_columns
    cells = [c for ln in data_lines for c in _cells(ln, sep)[skip:]]
    if tail:
        codec = "utf-16-le" if encoding == "utf-16" and raw[:2] == codecs.BOM_UTF16_LE else encoding
        codec = "utf-16-be" if codec == "utf-16" else codec.replace("-sig", "")
        tail_lines = tail.decode(codec, "replace").splitlines(keepends=True)[1:][-_VOTE_LINES:]
        cells += [
            c
            for ln in tail_lines
            if ln.endswith("\n") and _is_data(ln, sep) == nfields
            for c in _cells(ln, sep)[skip:]
        ]
    try:
        decimal, thousands, dec_notes = detect_decimal(cells, sep)
    except ValueError as exc:
        raise LoggerFileError(str(exc), path=path, line=start + 1) from None
    notes += dec_notes

    channels: list[ChannelInfo] = []
    seen: set[str] = set()
    for col in range(time_columns, len(names)):
        cell = names[col]
        ident, name, unit = _split_unit(cell)
        if units_row:
            ident, name, unit = None, cell, units_row[col]
        if not name and not unit:
            raise LoggerFileError(
                f"column {col + 1} has no name (expected e.g. 'P1 [bar]')",
                path=path,
                line=header_line,
            )
        if unit is None:
            raise LoggerFileError(
                f"column {col + 1} {cell!r} has no unit (expected e.g. '{cell} [bar]')",
                path=path,
                line=header_line,
            )
        if not units.is_known(unit):
            raise LoggerFileError(
                f"column {col + 1} {cell!r}: unknown unit {unit!r} (not in units.py)",
                path=path,
                line=header_line,
            )
        label = f"{ident}: {name}" if ident else name
        if label.casefold() in seen:
            raise LoggerFileError(f"channel {label!r} appears twice", path=path, line=header_line)
        seen.add(label.casefold())
        channels.append(
            ChannelInfo(
                label=label,
                name=name or (ident or f"column {col + 1}"),
                logger_id=ident,
                unit=unit,
                si_unit=units.si_unit(unit),
                column=col,
            )
        )
    if not channels:
        raise LoggerFileError("no channel columns after the time", path=path, line=header_line)

    # dates: the header's start and, for date columns, the data's own
    declared = None
    if "date_format" in meaning:
        value, line_no = meaning["date_format"]
        declared = _DATE_FORMAT_NAMES.get(value.strip().lower())
        if declared is None:
            raise LoggerFileError(
                f"date format {value!r} unknown (expected one of "
                f"{', '.join(DATE_FORMAT_LABELS.values())})",
                path=path,
                line=line_no,
            )
    date_cells: list[tuple[str, int]] = []
    start_date = start_clock = ""
    start_line = header_line
    if "start" in meaning:
        value, start_line = meaning["start"]
        start_date, start_clock = _split_datetime(value)
        if _CLOCK_ONLY.match(start_date):
            start_date, start_clock = "", start_date
    if "start_date" in meaning:
        start_date, start_line = meaning["start_date"][0], meaning["start_date"][1]
        if " " in start_date.strip():
            start_date, start_clock = _split_datetime(start_date)
    if "start_clock" in meaning and not start_clock:
        start_clock = meaning["start_clock"][0]
    if start_date:
        date_cells.append((start_date, start_line))
    if time_format in ("datetime", "date+time"):
        for k, ln in enumerate(data_lines[:_MIN_DATA_LINES]):
            date_cells.append((_split_datetime(_cells(ln, sep)[0])[0], start + k + 1))
    date_format = "%d.%m.%Y"
    if date_cells:
        try:
            date_format = _date_format([d for d, _ in date_cells], declared, notes)
        except ValueError as exc:
            raise LoggerFileError(str(exc), path=path, line=date_cells[0][1]) from None
    start_time = None
    if start_date:
        try:
            start_time = parse_datetime(start_date, start_clock, date_format)
        except ValueError as exc:
            raise LoggerFileError(
                f"start time {start_date} {start_clock}: {exc}", path=path, line=start_line
            ) from None

    if time_format == "clock" and start_time is None:
        notes.append("clock times without a date in the header block: the start time is "
                     "unknown (time counts from the first sample)")

    period = None
    period_line = None
    if "period" in meaning:
        value, line_no = meaning["period"]
        period_line = line_no
        try:
            period = _parse_period(value)
        except ValueError:
            period = None
        if period is None or not period > 0:
            raise LoggerFileError(
                f"sampling period {value!r} not understood (expected e.g. '0,1 ms' or '10 kHz')",
                path=path,
                line=line_no,
            )

    head_text = "".join(lines[:start])
    data_offset = bom_length(encoding) + len(head_text.encode(encoding.replace("-sig", "")))
    if encoding == "utf-16":
        data_offset = 2 + len(
            head_text.encode("utf-16-le" if raw[:2] == codecs.BOM_UTF16_LE else "utf-16-be")
        )
    dialect = Dialect(
        encoding=encoding,
        separator=sep,
        decimal=decimal,
        thousands=thousands,
        time_format=time_format,
        date_format=date_format,
        header_block=header_idx > 0,
        line_end=line_end,
        quote=quote,
    )
    header = HeaderInfo(
        metadata=metadata,
        channels=channels,
        time_columns=time_columns,
        time_unit=time_unit,
        data_line=start + 1,
        data_offset=data_offset,
        start_time=start_time,
        sample_period_s=period,
        device=meaning.get("device", (None,))[0],
        serial_number=meaning.get("serial", (None,))[0],
        measurement_name=meaning.get("name", (None,))[0],
        comment=meaning.get("comment", (None,))[0],
        sample_period_line=period_line,
        notes=notes,
    )
    return dialect, header
