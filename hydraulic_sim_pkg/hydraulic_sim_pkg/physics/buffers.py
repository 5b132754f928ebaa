"""Large float arrays on transparent huge pages: far fewer page faults when first written.

A run's records (a row per exchange step) and a transducer's 10 kHz samples are written
once, into fresh memory, and every 4 KiB page of it costs the kernel a page fault (map the
page, zero it) the first time it is written: about 1.5 us a page on this machine (a KVM
guest), 0.37 ms a megabyte; a 2 MiB huge page costs 0.05-0.1 ms a megabyte. numpy asks for
huge pages (``madvise(MADV_HUGEPAGE)``, which transparent huge pages in ``madvise`` mode
need) only for arrays of 4 MiB and more, and glibc maps an array at a page boundary, not
a 2 MiB one, so an array of a megabyte or two got none. :func:`zeros` gives such an array
a 2 MiB-aligned start inside a zeroed allocation of at least 4 MiB: the kernel then backs
it with huge pages where it can (the memory and the numbers are the same either way; where
huge pages are off or unavailable it falls back to 4 KiB pages, as before).

Measured (thesis rig, 20 s at 0.1 ms, compiled loop with the transducer's block): writing
the records and samples into fresh 4 KiB pages was 6.5 ms of the run's 48 ms (the same run
with the records' pages touched beforehand), and the transducer's fresh temporaries about
4 ms of its 6 ms.
"""

from __future__ import annotations

import numpy as np

HUGE_PAGE = 2 << 20  # bytes
#: numpy's own threshold for ``madvise(MADV_HUGEPAGE)`` (``numpy/_core/src/multiarray/alloc.c``)
NUMPY_MADVISE = 4 << 20
#: arrays smaller than this are plain ``np.zeros`` (a huge page would be mostly unused)
MIN_BYTES = 256 << 10


def zeros(shape: int | tuple[int, ...]) -> np.ndarray:
    """``np.zeros(shape)`` (float64, C order), its data starting at a 2 MiB boundary when it
    holds at least :data:`MIN_BYTES` (a view into a larger zeroed array, which it keeps
    alive)."""
    dims = (shape,) if isinstance(shape, int) else tuple(int(d) for d in shape)
    n = 1
    for d in dims:
        n *= d
    if n * 8 < MIN_BYTES:
        return np.zeros(dims)
    step = HUGE_PAGE // 8
    raw = np.zeros(max(n + step, NUMPY_MADVISE // 8))
    off = (-raw.ctypes.data % HUGE_PAGE) // 8
    return raw[off:off + n].reshape(dims)

