"""The one way this package compiles a function: ``kernel(fn)``, numba ``njit`` cached on disk.

numba's disk cache checks only the source of the cached function's own file: after an edit
of ``physics/kernels.py`` a cached ``sim.compiled._loop``, which inlines the kernels, kept the
old code. Here every compiled function's cache entry is stamped with a hash of the sources of
*all* kernel modules (every ``.py`` file under ``physics/``, ``sim/compiled.py`` and
``sim/node_loop.py``), so an edit of any of them invalidates every entry and the next call
compiles again. The stamp is checked by numba itself when it loads an entry (its index holds
the stamp it was written with), through a cache locator registered for this package's files
only; other packages' numba functions are untouched.

``HYDRIG_JIT=0`` in the environment (or numba missing) makes ``kernel`` return the function
unchanged, so the same code runs as plain Python.
"""

from __future__ import annotations

import hashlib
import inspect
import os
from collections.abc import Callable
from pathlib import Path

_PKG = Path(__file__).resolve().parent.parent  # hydraulic_sim_pkg/hydraulic_sim_pkg


def kernel_sources() -> list[Path]:
    """The files whose source stamps every compiled function's cache entry."""
    files = sorted((_PKG / "physics").rglob("*.py"))
    files.append(_PKG / "sim" / "compiled.py")
    files.append(_PKG / "sim" / "node_loop.py")  # a graph node's block of steps
    return [f for f in files if f.is_file()]


def sources_hash() -> str:
    """SHA-256 over the kernel modules' paths (relative) and contents."""
    h = hashlib.sha256()
    for f in kernel_sources():
        h.update(str(f.relative_to(_PKG)).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


JIT = os.environ.get("HYDRIG_JIT", "1") != "0"
if JIT:
    try:
        import numba
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba is in the requirements
        JIT = False

_STAMP: str | None = None
_KERNEL_FILES: frozenset[str] = frozenset()

if JIT:
    class _SourcesLocator(caching._CacheLocator):
        """numba's own locator for the file (user dir, ``__pycache__`` or user-wide), with
        the source stamp widened to every kernel module of this package."""

        _inner_classes = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                          caching.UserWideCacheLocator)

        def __init__(self, inner) -> None:
            self._inner = inner

        def get_cache_path(self) -> str:
            return self._inner.get_cache_path()

        def get_source_stamp(self):
            return ("hydrig-kernel-sources", _STAMP)

        def get_disambiguator(self) -> str:
            return self._inner.get_disambiguator()

        @classmethod
        def from_function(cls, py_func, py_file):
            if os.path.realpath(py_file) not in _KERNEL_FILES:
                return None
            for inner_cls in cls._inner_classes:
                inner = inner_cls.from_function(py_func, py_file)
                if inner is not None:
                    return cls(inner)
            return None

    _CACHE_GUARDED = hasattr(caching, "CacheImpl") and isinstance(
        getattr(caching.CacheImpl, "_locator_classes", None), list)
    if _CACHE_GUARDED and _SourcesLocator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _SourcesLocator)


def cache_guarded() -> bool:
    """True when numba's disk cache is keyed on the kernel sources (the locator is in)."""
    global _STAMP, _KERNEL_FILES
    if not JIT:
        return False
    if _STAMP is None:
        _KERNEL_FILES = frozenset(os.path.realpath(f) for f in kernel_sources())
        _STAMP = sources_hash()
    return _CACHE_GUARDED


def kernel[F: Callable](fn: F, *, network: bool = False) -> F:
    """Compile ``fn`` (nopython, cached on disk under the kernel-sources stamp).

    Every kernel is inlined into the compiled functions that call it (numba IR inlining,
    ``inline="always"``): a call between separately cached numba functions is an opaque call
    into another object file, which LLVM cannot inline and which passes every array as a
    reference-counted struct. ``error_model="numpy"``: a float division by zero gives inf or
    nan instead of a test and a raise on every division (the state then leaves the finite
    range, which the callers check). ``network=True`` is for a loop over a whole network
    (``sim.compiled``): it allocates nothing, so it runs without numba's reference counting
    (``_nrt=False``), which otherwise increments and decrements a counter for every row
    view handed to a kernel (more than half of the step's time).
    """
    global _STAMP, _KERNEL_FILES
    if not JIT:
        return fn
    src = os.path.realpath(inspect.getfile(fn))
    if _STAMP is None:
        _KERNEL_FILES = frozenset(os.path.realpath(f) for f in kernel_sources())
        _STAMP = sources_hash()
    if src not in _KERNEL_FILES:
        raise RuntimeError(f"{src}: compiled functions live in physics/, sim/compiled.py or "
                           "sim/node_loop.py (the files the compile cache is keyed on)")
    opts: dict = {"error_model": "numpy", "inline": "always"}
    if network:
        opts = {"error_model": "numpy", "_nrt": False}
    # without the guard (a numba without the locator hook) compile every run, never stale
    return numba.njit(cache=_CACHE_GUARDED, fastmath=False, nogil=True, **opts)(fn)
