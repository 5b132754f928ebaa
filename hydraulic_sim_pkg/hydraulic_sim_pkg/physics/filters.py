"""Discrete filters of the measuring chain, with numpy and compiled loops (no scipy.signal).

First-order lag (exact zero-order hold of ``tau dy/dt = x - y``), as a direct form II
transposed filter with state ``z``:

    y[n] = (1 - a) x[n] + z,      z <- a y[n],      a = exp(-dt / tau)

FIR low-pass by the window method (as ``scipy.signal.firwin`` with its default Hamming
window and DC gain scaled to 1): for ``N`` taps, ``m = n - (N - 1)/2``, ``w_c = f_c/(f_s/2)``,

    h[n] = w_c sinc(w_c m) * (0.54 + 0.46 cos(pi m / ((N - 1)/2))),     h <- h / sum(h)

and applied with decimation: output ``j`` is ``sum_k h[k] x[i_j - k]`` over the input and
the ``N - 1`` samples before it (``history``), each output summed in the same order however
the input is cut into chunks, so chunked and one-block processing agree to the bit.
"""

from __future__ import annotations

import numpy as np

from .jit import JIT, kernel


def hamming_lowpass(n_taps: int, cutoff: float, fs: float) -> np.ndarray:
    """Linear-phase low-pass FIR taps (``firwin(n_taps, cutoff, fs=fs)``), DC gain 1."""
    if n_taps < 1 or not 0.0 < cutoff < fs / 2.0:
        raise ValueError(f"need n_taps >= 1 and 0 < cutoff < fs/2 (got {n_taps}, {cutoff}, "
                         f"{fs})")
    alpha = 0.5 * (n_taps - 1)
    m = np.arange(n_taps) - alpha
    wc = cutoff / (0.5 * fs)
    h = wc * np.sinc(wc * m)
    if n_taps > 1:
        h *= 0.54 + 0.46 * np.cos(np.linspace(-np.pi, np.pi, n_taps))
    return h / np.sum(h)


def lag_sample(state: float, x: float, a: float, b0: float) -> tuple[float, float]:
    """One sample of the first-order lag: ``(y, z')`` with ``y = b0 x + z``, ``z' = a y``
    (``b0 = 1 - a``)."""
    y = state + b0 * x
    return y, a * y


def first_order_lag(x: np.ndarray, a: float, z: np.ndarray) -> np.ndarray:
    """``y[n] = (1 - a) x[n] + z; z = a y[n]`` over ``x``; ``z`` (one element) carried."""
    b0 = 1.0 - a
    y = np.empty(x.size)
    state = z[0]
    for n in range(x.size):
        y[n], state = lag_sample(state, x[n], a, b0)
    z[0] = state
    return y


def fir_outputs(n_in: int, start: int, step: int) -> int:
    """How many outputs :func:`fir_decimated` gives for ``n_in`` inputs (called from
    Python: the kernels take the count from their output's size)."""
    return 0 if start >= n_in else (n_in - 1 - start) // step + 1


def fir_decimated(buf: np.ndarray, taps: np.ndarray, start: int, step: int) -> np.ndarray:
    """FIR outputs at input samples ``start, start + step, ...`` of ``buf[len(taps)-1:]``;
    ``buf`` = the ``len(taps) - 1`` samples before the input, then the input (called from
    Python; a kernel calls :func:`fir_decimated_into`)."""
    out = np.empty(fir_outputs(buf.size - (taps.size - 1), start, step))
    fir_decimated_into(buf, taps, start, step, out)
    return out


def fir_decimated_into(buf: np.ndarray, taps: np.ndarray, start: int, step: int,
                       out: np.ndarray) -> None:
    """:func:`fir_decimated` into ``out`` (its size: :func:`fir_outputs`), allocating
    nothing (for a kernel run without numba's runtime)."""
    nt = taps.size
    n_out = out.size
    # four outputs side by side: each sum still runs k = 0, 1, ... from 0.0 (the number of
    # one output at a time), but the four are independent, so their additions overlap
    # instead of each waiting on the one before it (0.77 -> 0.55 ms for 20 s at 10 kHz)
    j = 0
    while j + 4 <= n_out:
        i = nt - 1 + start + j * step
        a0 = a1 = a2 = a3 = 0.0
        for k in range(nt):
            tap = taps[k]
            a0 += tap * buf[i - k]
            a1 += tap * buf[i + step - k]
            a2 += tap * buf[i + 2 * step - k]
            a3 += tap * buf[i + 3 * step - k]
        out[j], out[j + 1], out[j + 2], out[j + 3] = a0, a1, a2, a3
        j += 4
    while j < n_out:
        i = nt - 1 + start + j * step
        acc = 0.0
        for k in range(nt):
            acc += taps[k] * buf[i - k]
        out[j] = acc
        j += 1


if JIT:
    lag_sample = kernel(lag_sample)
    first_order_lag = kernel(first_order_lag)
    fir_decimated_into = kernel(fir_decimated_into)

