"""Optional compiled parser for the numeric block of a logger export (numba).

``parse_numeric(buf, sep, dec, ncols)`` parses whole lines of plain decimal numbers
(``-12,345``: optional sign, digits, one decimal mark) in one pass and returns a
``(rows, ncols)`` float64 array, or ``None`` whenever anything is unusual (an exponent, a
space, an empty cell, a wrong field count, more than 15 significant digits, any other
byte). ``None`` sends the caller to the general path (``numpy.loadtxt`` and the line walk
that names the bad line), so this parser never decides an error and never guesses.

Exactness: a mantissa of at most 15 digits is an exact integer below 2**53, and 10**k is
exact for k <= 22, so ``mantissa / 10**k`` is the correctly rounded value, the same float
``strtod`` gives. Without numba, or with ``HYDRIG_JIT=0``, :data:`AVAILABLE` is False.
"""

from __future__ import annotations

import os

import numpy as np

try:  # numba is a project requirement for the physics kernels; here it is optional
    from numba import njit
except ImportError:  # pragma: no cover - depends on the environment
    njit = None

AVAILABLE = njit is not None and os.environ.get("HYDRIG_JIT", "1") != "0"
_P10 = np.array([10.0**k for k in range(23)])


def _parse_py(buf, sep, dec, ncols, out, p10):  # pragma: no cover - compiled below
    n = buf.size
    row = 0
    col = 0
    mant = 0
    ndig = 0
    frac = 0
    seen_dec = False
    neg = False
    at_start = True
    i = 0
    while i < n:
        c = buf[i]
        if 48 <= c <= 57:
            if ndig >= 15:
                return -1
            mant = mant * 10 + (c - 48)
            ndig += 1
            if seen_dec:
                frac += 1
            at_start = False
        elif c == dec:
            if seen_dec:
                return -1
            seen_dec = True
            at_start = False
        elif c == 45 or c == 43:  # - +
            if not at_start:
                return -1
            neg = c == 45
            at_start = False
        elif c == sep or c == 10 or c == 13:
            if c == 13:
                if i + 1 >= n or buf[i + 1] != 10:
                    return -1
                i += 1
                c = 10
            if ndig == 0 or row >= out.shape[0] or col >= ncols:
                return -1
            v = mant / p10[frac]
            out[row, col] = -v if neg else v
            mant = 0
            ndig = 0
            frac = 0
            seen_dec = False
            neg = False
            at_start = True
            if c == 10:
                if col != ncols - 1:
                    return -1
                row += 1
                col = 0
            else:
                col += 1
        else:
            return -1
        i += 1
    if not at_start or col != 0:
        return -1
    return row


_kernel = njit(cache=True, nogil=True)(_parse_py) if AVAILABLE else None


def parse_numeric(buf: bytes, sep: str, dec: str, ncols: int) -> np.ndarray | None:
    """``buf``: whole lines (ending in ``\\n``) of ``ncols`` numbers; None if not plain."""
    if _kernel is None:
        return None
    rows = buf.count(b"\n")
    out = np.empty((rows, ncols), dtype=np.float64)
    got = _kernel(np.frombuffer(buf, dtype=np.uint8), ord(sep), ord(dec), ncols, out, _P10)
    if got != rows:
        return None
    return out
