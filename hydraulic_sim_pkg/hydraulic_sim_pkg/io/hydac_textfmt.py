"""Compiled text formatter for the data block of a logger export (numba), for the writer.

``format_rows(...)`` writes whole data lines of fixed-decimal numbers in one pass into a
byte buffer: per row an optional date (from a small table of the dates the run spans), an
optional clock time ``hh:mm:ss<mark>ffff`` (time of day), then the numeric columns, each
with its own number of decimals, the dialect's decimal mark, an optional thousands
separator, optional double quotes around every field, the separator between fields and the
line end after the last. The text is ASCII; the writer re-encodes it for UTF-16.

Numbers: each value ``v`` with ``d`` decimals is the integer ``rint(v * 10**d)`` (round half
to even of the scaled binary value) printed with the decimal mark ``d`` digits from the
right, with a ``-`` for a negative value (also when it rounds to zero, ``-0,000``): the text
``format(v, f".{d}f")`` gives, except, rarely, in the last digit of a value within one unit
in the last place of a half (both read back to within half a unit of the ``d``-th decimal).
Values whose scaled magnitude reaches 2**62 are not taken (:func:`scaled` returns None and
the writer formats in Python).

Without numba, or with ``HYDRIG_JIT=0``, :data:`AVAILABLE` is False and the writer formats in
Python (the same text, slower).
"""

from __future__ import annotations

import os

import numpy as np

try:  # numba is a project requirement for the physics kernels; here it is optional
    from numba import njit
except ImportError:  # pragma: no cover - depends on the environment
    njit = None

AVAILABLE = njit is not None and os.environ.get("HYDRIG_JIT", "1") != "0"
_LIMIT = float(2**62)


def _put_uint(out, pos, value, thousands):  # pragma: no cover - compiled below
    """Write the digits of ``value`` >= 0 at ``pos`` (grouped by ``thousands`` if > 0)."""
    n = 1
    probe = value
    while probe >= 10:
        probe //= 10
        n += 1
    width = n + ((n - 1) // 3 if thousands > 0 else 0)
    end = pos + width
    k = end - 1
    digits = 0
    while True:
        if thousands > 0 and digits > 0 and digits % 3 == 0:
            out[k] = thousands
            k -= 1
        out[k] = 48 + value % 10
        value //= 10
        digits += 1
        k -= 1
        if value == 0:
            break
    return end


_put = njit(cache=True, nogil=True)(_put_uint) if AVAILABLE else _put_uint


def _put_fraction_digits(out, pos, frac, digits, dec):  # pragma: no cover - compiled below
    """Write the decimal mark ``dec`` and the ``digits`` last digits of ``frac`` >= 0
    (leading zeros kept) at ``pos``; nothing when ``digits`` is 0."""
    if digits <= 0:
        return pos
    out[pos] = dec
    pos += 1
    for k in range(digits - 1, -1, -1):
        out[pos + k] = 48 + frac % 10
        frac //= 10
    return pos + digits


_put_frac = (njit(cache=True, nogil=True)(_put_fraction_digits) if AVAILABLE
             else _put_fraction_digits)


def _format_py(ints, neg, decimals, p10, sep, dec, thousands, eol, quote,
               date_idx, date_bytes, date_offs, date_join, clock, clock_digits, out):
    # pragma: no cover - compiled below
    rows, cols = ints.shape
    pos = 0
    clock_unit = p10[clock_digits]
    for r in range(rows):
        if date_idx.size:
            if quote:
                out[pos] = 34
                pos += 1
            d = date_idx[r]
            for j in range(date_offs[d], date_offs[d + 1]):
                out[pos] = date_bytes[j]
                pos += 1
            if date_join == sep and quote:
                out[pos] = 34
                pos += 1
            out[pos] = date_join
            pos += 1
            if date_join == sep and quote:
                out[pos] = 34
                pos += 1
        elif clock.size and quote:
            out[pos] = 34
            pos += 1
        if clock.size:
            c = clock[r]
            whole = c // clock_unit
            frac = c - whole * clock_unit
            hh = whole // 3600
            mm = (whole // 60) % 60
            ss = whole % 60
            out[pos] = 48 + hh // 10
            out[pos + 1] = 48 + hh % 10
            out[pos + 2] = 58
            out[pos + 3] = 48 + mm // 10
            out[pos + 4] = 48 + mm % 10
            out[pos + 5] = 58
            out[pos + 6] = 48 + ss // 10
            out[pos + 7] = 48 + ss % 10
            pos = _put_frac(out, pos + 8, frac, clock_digits, dec)
            if quote:
                out[pos] = 34
                pos += 1
            out[pos] = sep
            pos += 1
        for col in range(cols):
            if quote:
                out[pos] = 34
                pos += 1
            v = ints[r, col]
            if neg[r, col]:
                out[pos] = 45
                pos += 1
            nd = decimals[col]
            unit = p10[nd]
            whole = v // unit
            frac = v - whole * unit
            pos = _put_frac(out, _put(out, pos, whole, thousands), frac, nd, dec)
            if quote:
                out[pos] = 34
                pos += 1
            if col < cols - 1:
                out[pos] = sep
                pos += 1
            else:
                for b in eol:
                    out[pos] = b
                    pos += 1
    return pos


_kernel = njit(cache=True, nogil=True)(_format_py) if AVAILABLE else None

_P10_INT = np.array([10**k for k in range(19)], dtype=np.int64)


def scaled(values: np.ndarray, decimals: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(``rint(|values| * 10**decimals)`` as int64, sign bits), or None if a value is too
    large or not finite."""
    raw = np.asarray(values, dtype=np.float64)
    v = np.abs(raw) * (10.0**decimals)
    if v.size and not (np.isfinite(v).all() and float(np.max(v)) < _LIMIT):
        return None
    return np.rint(v).astype(np.int64), np.signbit(raw)


def format_rows(
    columns: list[tuple[np.ndarray, np.ndarray]],
    decimals: list[int],
    *,
    sep: str,
    dec: str,
    thousands: str,
    line_end: str,
    quote: bool = False,
    dates: list[str] | None = None,
    date_index: np.ndarray | None = None,
    date_join: str = " ",
    clock: np.ndarray | None = None,
    clock_digits: int = 0,
) -> bytes | None:
    """Data lines as ASCII bytes, or None when the compiled formatter is not available.

    ``columns``: (magnitude, sign) pairs from :func:`scaled` (one per numeric column);
    ``decimals``: digits after the mark per column (0-18). ``dates``/``date_index``: the date
    text of each row as an index into ``dates``, joined to the clock by ``date_join`` (a space,
    or the separator for a separate date column). ``clock``: time of day per row in units of
    ``10**-clock_digits`` s (0 <= clock < 86400 s).
    """
    if _kernel is None:
        return None
    rows = columns[0][0].size if columns else (clock.size if clock is not None else 0)
    ints = np.empty((rows, len(columns)), dtype=np.int64)
    neg = np.empty((rows, len(columns)), dtype=np.bool_)
    for k, (magnitude, sign) in enumerate(columns):
        ints[:, k] = magnitude
        neg[:, k] = sign
    dec_arr = np.asarray(decimals, dtype=np.int64)
    date_bytes = b"".join(d.encode("ascii") for d in (dates or []))
    offs = np.zeros(len(dates or []) + 1, dtype=np.int64)
    if dates:
        offs[1:] = np.cumsum([len(d) for d in dates])
    idx = np.asarray(date_index if date_index is not None else [], dtype=np.int64)
    clk = np.asarray(clock if clock is not None else [], dtype=np.int64)
    # an upper bound of the bytes per row: sign, 19 digits, 6 group marks, mark, decimals,
    # two quotes, separator / line end
    per_row = sum(30 + int(d) for d in decimals) + (max(offs[1:] - offs[:-1], default=0) + 3)
    per_row += 12 + clock_digits if clk.size else 0
    out = np.empty(rows * int(per_row) + 2, dtype=np.uint8)
    eol = np.frombuffer(line_end.encode("ascii"), dtype=np.uint8)
    n = _kernel(
        ints, neg, dec_arr, _P10_INT, ord(sep), ord(dec), ord(thousands) if thousands else 0, eol,
        quote, idx, np.frombuffer(date_bytes, dtype=np.uint8) if date_bytes else
        np.zeros(0, np.uint8), offs, ord(date_join), clk, clock_digits, out,
    )
    return out[:n].tobytes()
