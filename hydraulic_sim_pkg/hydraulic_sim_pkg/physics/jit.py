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


def _import_numba():
    """``import numba`` without the two imports a run of this package never uses, which were
    a third of a warm ``hydrig simulate``'s start-up:

    - ``scipy.linalg`` (~0.35 s): numba's import probes for BLAS once
      (``numba.np.arraymath._HAVE_BLAS``, used only to pick ``np.dot`` for the inner products
      of ``np.cov``/``np.correlate``) by importing ``scipy.linalg.cython_blas``, and importing
      that runs all of ``scipy.linalg``. During the probe that one module is a placeholder, so
      the probe imports only ``scipy`` itself (and still finds no BLAS without scipy, and
      still checks scipy's BLAS integer width); every real BLAS/LAPACK use in a compiled
      function imports the real module when it is compiled (``numba.np.linalg.ensure_blas``).
    - ``coverage`` (~0.1 s), when installed: numba imports it to report compiled lines to a
      coverage measurement running in this process. One started before numba is imported
      (``coverage run``, ``pytest --cov``) has imported ``coverage`` already and is untouched;
      otherwise numba sees no ``coverage``.
    """
    import sys
    import types

    stub = None
    if "scipy.linalg.cython_blas" not in sys.modules:
        stub = types.ModuleType("scipy.linalg.cython_blas")
        sys.modules[stub.__name__] = stub
    hide_coverage = "coverage" not in sys.modules
    if hide_coverage:
        sys.modules["coverage"] = None  # ``import coverage`` raises ImportError
    try:
        import numba
    finally:
        if stub is not None and sys.modules.get(stub.__name__) is stub:
            del sys.modules[stub.__name__]
        if hide_coverage and "coverage" in sys.modules and sys.modules["coverage"] is None:
            del sys.modules["coverage"]
    return numba


JIT = os.environ.get("HYDRIG_JIT", "1") != "0"
if JIT:
    try:
        numba = _import_numba()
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

    class _QuickLoadCache(caching.FunctionCache):
        """numba's disk cache of one of this package's functions, loading an entry without
        first refreshing the compiler's registries.

        ``Cache.load_overload`` refreshes the target context before it reads an entry: it
        imports and installs every lowering and typing registry and numba's extension entry
        points, ~0.6 s of CPU in the first load of a process, the larger half of a warm
        ``hydrig simulate``'s start-up. A loaded entry is machine code (the rebuilt library
        and its entry point) that needs none of them, only numba's runtime (NRT), which this
        initialises as the refresh would. Whatever compiles (a cache miss, a new signature,
        a stale entry) refreshes them itself first (``numba.core.compiler.CompilerBase``)."""

        def load_overload(self, sig, target_context):
            from numba.core.runtime import rtsys

            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

    _QUICK_LOAD = hasattr(caching.Cache, "_load_overload")


def quick_load[D](dispatcher: D) -> D:
    """``dispatcher`` (a cached numba function of this package) with its cache entries
    loaded without numba's registry refresh (:class:`_QuickLoadCache`); unchanged without
    numba, without a disk cache or with a numba whose cache is not the one known here."""
    if JIT and _QUICK_LOAD and type(getattr(dispatcher, "_cache", None)) is caching.FunctionCache:
        dispatcher._cache.__class__ = _QuickLoadCache
    return dispatcher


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
    return quick_load(numba.njit(cache=_CACHE_GUARDED, fastmath=False, nogil=True, **opts)(fn))
