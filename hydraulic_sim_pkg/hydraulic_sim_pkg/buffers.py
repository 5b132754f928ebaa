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

A record that is written inside a timed loop is zeroed and touched when it is allocated
(``touch=True``: its pages faulted in then, before the loop), so the loop's own time no
longer depends on how the process's allocator last behaved. Before, it did, run to run:
glibc hands a large array either a fresh mapping (page faults inside the loop) or reused
heap memory that ``calloc`` zeroes at allocation (none), by its dynamic mmap threshold and
the history of the process's allocations; that made the thesis rig's 0.1 ms loop 0.043 s
or 0.049 s with the same code (``MALLOC_MMAP_THRESHOLD_=131072``: always fresh, 0.060 s;
``MALLOC_MMAP_THRESHOLD_`` and ``MALLOC_TRIM_THRESHOLD_`` at 1e9: always reused, 0.042 s,
4 page faults a run instead of 8,300).

Not a kernel module (``physics.jit``'s stamp): editing it recompiles nothing.
"""

from __future__ import annotations

import numpy as np

HUGE_PAGE = 2 << 20  # bytes
#: numpy's own threshold for ``madvise(MADV_HUGEPAGE)`` (``numpy/_core/src/multiarray/alloc.c``)
NUMPY_MADVISE = 4 << 20
#: arrays smaller than this are plain ``np.zeros`` (a huge page would be mostly unused)
MIN_BYTES = 256 << 10


def zeros(shape: int | tuple[int, ...], touch: bool = False) -> np.ndarray:
    """``np.zeros(shape)`` (float64, C order), its data starting at a 2 MiB boundary when it
    holds at least :data:`MIN_BYTES` (a view into a larger array, which it keeps alive);
    ``touch``: its pages written (faulted in) now."""
    dims = (shape,) if isinstance(shape, int) else tuple(int(d) for d in shape)
    n = 1
    for d in dims:
        n *= d
    if n * 8 < MIN_BYTES:
        return np.zeros(dims)
    step = HUGE_PAGE // 8
    raw = np.empty(max(n + step, NUMPY_MADVISE // 8)) if touch else \
        np.zeros(max(n + step, NUMPY_MADVISE // 8))
    off = (-raw.ctypes.data % HUGE_PAGE) // 8
    out = raw[off:off + n]
    if touch:
        out.fill(0.0)
    return out.reshape(dims)
