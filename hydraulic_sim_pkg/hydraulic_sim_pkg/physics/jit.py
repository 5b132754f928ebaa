"""The one way this package compiles a function: ``kernel(fn)``, numba ``njit`` cached on disk.

numba's disk cache checks only the source of the cached function's own file: after an edit
of ``physics/kernels.py`` a cached ``sim.compiled._loop``, which inlines the kernels, kept the
old code. Here every compiled function's cache entry is stamped with a hash of the sources of
*all* kernel modules (every ``.py`` file under ``physics/``, ``sim/compiled.py`` and
``sim/node_loop.py``), so an edit of any of them invalidates every entry and the next call
compiles again. The stamp is checked by numba itself when it loads an entry (its index holds
the stamp it was written with), through a cache locator registered for this package's files
only; other packages' numba functions are untouched.

Start-up (a warm ``hydrig simulate`` loads one or two cache entries and compiles nothing):
a kernel is a placeholder (:class:`LazyKernel`) until it is called from Python or anything
of this package is about to be compiled, so a run of the compiled loop, whose cache entry
holds the inlined kernels, makes no dispatcher for them; and a cache entry of this package
loads without numba's registry refresh (``QuickLoadCache``, numba 0.68 only: another
version loads entries as numba does). Both fall back to numba's own behaviour where the
numba internals they rely on are not the ones known here. numba itself is imported only
when a dispatcher is first needed (:func:`setup`): an entry function with a native library
(``kernel(network=True, native=True)``, ``hydraulic_sim_pkg.native``) runs without it.

``HYDRIG_JIT=0`` in the environment (or numba missing) makes ``kernel`` return the function
unchanged, so the same code runs as plain Python.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from collections.abc import Callable
from pathlib import Path

_PKG = Path(__file__).resolve().parent.parent  # hydraulic_sim_pkg/hydraulic_sim_pkg


def kernel_sources() -> list[Path]:
    """The files whose source stamps every compiled function's cache entry."""
    files = sorted(Path(d, f) for d, _, names in os.walk(_PKG / "physics") for f in names
                   if f.endswith(".py"))  # (as ``rglob("*.py")``, a few ms sooner)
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
    """``import numba`` without ``coverage`` (~0.1 s), when installed: numba imports it to
    report compiled lines to a coverage measurement running in this process. One started
    before numba is imported (``coverage run``, ``pytest --cov``, a subprocess started under
    ``COVERAGE_PROCESS_START``) has imported ``coverage`` already and is untouched; otherwise
    numba sees no ``coverage`` (numba's coverage support treats it as not installed).

    (An earlier version also hid ``scipy.linalg.cython_blas`` during the import, against
    numba's BLAS probe importing all of ``scipy.linalg``; numba 0.68 probes only when a
    compile loads its NumPy lowerings, not at import, so that placeholder never took effect
    and is gone: a compile imports the real module as numba expects.)
    """
    import sys

    hide_coverage = "coverage" not in sys.modules
    if hide_coverage:
        sys.modules["coverage"] = None  # ``import coverage`` raises ImportError
    try:
        import numba
    finally:
        if hide_coverage and "coverage" in sys.modules and sys.modules["coverage"] is None:
            del sys.modules["coverage"]
    return numba


JIT = (os.environ.get("HYDRIG_JIT", "1") != "0"
       and importlib.util.find_spec("numba") is not None)

#: numba, once :func:`setup` has imported it (None before: importing this package does not)
numba = None
_STAMP: str | None = None
_KERNEL_FILES: frozenset[str] = frozenset()
#: set by :func:`setup` (numba's internals as known here): the cache keyed on the sources,
#: the refresh-free load, the deferred extension scan, kernels as placeholders
_CACHE_GUARDED = _QUICK_LOAD = _DEFER_EXTENSIONS = _LAZY_OK = False
_QuickLoadCache: type | None = None
_SET_UP = False


def setup():
    """Import numba and hook this package's cache into it, once per process; returns numba.

    Nothing imports numba before something needs a dispatcher: a kernel is a placeholder
    (:class:`LazyKernel`) and an entry function (:class:`EntryKernel`) runs its native
    library (``hydraulic_sim_pkg.native``) when one is built, so a warm ``hydrig simulate``
    never imports numba (~0.3 s). Where numba's internals are not the ones known here
    (``_LAZY_OK`` false), every placeholder is made into its dispatcher here, before
    anything can compile."""
    global numba, _SET_UP, _CACHE_GUARDED, _QUICK_LOAD, _DEFER_EXTENSIONS, _LAZY_OK
    global _QuickLoadCache
    if _SET_UP:
        return numba
    numba = _import_numba()
    from numba.core import caching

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
    if _CACHE_GUARDED and not any(c.__name__ == "_SourcesLocator"
                                  for c in caching.CacheImpl._locator_classes):
        caching.CacheImpl._locator_classes.insert(0, _SourcesLocator)

    class QuickLoadCache(caching.FunctionCache):
        """numba's disk cache of one of this package's functions, loading an entry without
        first refreshing the compiler's registries.

        ``Cache.load_overload`` refreshes the target context before it reads an entry: it
        imports and installs every lowering and typing registry and numba's extension entry
        points, ~0.6 s of CPU in the first load of a process, the larger half of a warm
        ``hydrig simulate``'s start-up. A loaded entry is machine code (the rebuilt library
        and its entry point) that needs none of them, only numba's runtime (NRT), which this
        initialises as the refresh would. Whatever compiles (a cache miss, a new signature,
        a stale entry) refreshes them itself first (``numba.core.compiler.CompilerBase``)."""

        #: called once before the first compile of this function in a process (a cache
        #: miss), or None (``kernel(..., before_compile=...)``)
        before_compile: Callable[[], None] | None = None

        def load_overload(self, sig, target_context):
            from numba.core.runtime import rtsys

            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                cres = self._load_overload(sig, target_context)
            if cres is None:  # numba compiles next (``Dispatcher.compile`` after a miss)
                _init_extensions()  # what the first call would have done (see quick_load)
                materialize_all()  # the compiler must see dispatchers, not placeholders
                if self.before_compile is not None:
                    hook, self.before_compile = self.before_compile, None
                    hook()
            return cres

    _QuickLoadCache = QuickLoadCache
    # the refresh-free load was checked against numba 0.68's ``Cache.load_overload`` and
    # ``Dispatcher.compile`` (a miss calls the compiler, which refreshes the registries)
    _QUICK_LOAD = (hasattr(caching.Cache, "_load_overload")
                   and tuple(numba.version_info[:2]) == (0, 68))
    #: the dispatchers' entry-point hook deferred to a compile (numba 0.68: a method of
    #: ``Dispatcher`` that only calls ``entrypoints.init_all``)
    _DEFER_EXTENSIONS = _QUICK_LOAD and hasattr(
        numba.core.dispatcher.Dispatcher, "_compilation_chain_init_hook")
    #: kernels stay placeholders until needed only where a compile is always preceded by a
    #: cache look-up that makes them (the quick-loading cache's miss hook)
    _LAZY_OK = _CACHE_GUARDED and _QUICK_LOAD
    _SET_UP = True
    if not _LAZY_OK:
        materialize_all()
    return numba


def lazy_ok() -> bool:
    """True when kernels stay placeholders until needed once numba is set up (numba's
    internals as known here)."""
    if JIT:
        setup()
    return _LAZY_OK


def quick_load[D](dispatcher: D) -> D:
    """``dispatcher`` (a cached numba function of this package) with its cache entries
    loaded without numba's registry refresh (:class:`_QuickLoadCache`); unchanged without
    numba, without a disk cache or with a numba whose cache is not the one known here."""
    if not JIT:
        return dispatcher
    setup()
    from numba.core import caching

    if _QUICK_LOAD and type(getattr(dispatcher, "_cache", None)) is caching.FunctionCache:
        dispatcher._cache.__class__ = _QuickLoadCache
        if _DEFER_EXTENSIONS:
            # the first call of a numba function with new argument types (a cache load too)
            # runs every installed package's ``numba_extensions`` entry point first, which
            # reads the metadata of every installed distribution (~50 ms of a warm run); a
            # loaded entry of this package, on core types only, needs none of them: they
            # are run before anything of this package compiles (the miss above)
            dispatcher._compilation_chain_init_hook = _no_extensions_yet
    return dispatcher


def _njit(fn: Callable, opts: dict):
    """``numba.njit(**opts)(fn)``, cached on disk only where the cache is keyed on the
    kernel sources (``setup``), and quick-loading (:func:`quick_load`)."""
    nb = setup()
    cache = opts.get("cache", False) and _CACHE_GUARDED
    return quick_load(nb.njit(**{**opts, "cache": cache})(fn))


def _no_extensions_yet() -> None:
    """In place of numba's ``Dispatcher._compilation_chain_init_hook`` (``quick_load``)."""


def _init_extensions() -> None:
    """numba's ``entrypoints.init_all`` (once per process: it keeps its own flag)."""
    from numba.core import entrypoints

    entrypoints.init_all()


class LazyKernel:
    """A kernel's placeholder until it is first needed: the numba dispatcher is made at the
    first call or attribute read (a kernel called from Python: the Python loop, a ROS node,
    the transducer), or before anything of this package is compiled (:func:`materialize_all`,
    so the compiler, which resolves a callee's global, finds a dispatcher to inline). A warm
    run of the compiled loop loads the loop's cache entry, which holds the inlined kernels'
    code, and never makes the ~55 other dispatchers (~40 ms of a warm ``hydrig simulate``).
    A dispatcher, once made, replaces its placeholder in the modules that bound it."""

    def __init__(self, fn: Callable, opts: dict, native: bool = False) -> None:
        self._fn, self._opts, self._disp, self._native = fn, opts, None, native
        self.__wrapped__ = fn
        self.__name__ = getattr(fn, "__name__", "kernel")
        self.__qualname__ = getattr(fn, "__qualname__", self.__name__)
        self.__module__ = getattr(fn, "__module__", __name__)
        self.__doc__ = getattr(fn, "__doc__", None)

    def dispatcher(self):
        """The numba dispatcher (made now if not yet), bound in place of this placeholder
        in this package's modules."""
        if self._disp is None:
            setup()
            if self._disp is None:  # (setup may have made every placeholder)
                self._disp = _njit(self._fn, self._opts)
            _rebind({id(self): self._disp}, _PACKAGE_PREFIX)
        return self._disp

    def __call__(self, *args, **kwargs):
        if self._native and not kwargs:
            # a set-up call from Python (``kernel(native=True)``) before anything needed
            # numba: its native library when one is built (``EntryKernel``); once numba is
            # set up, the dispatcher (a Python loop's steps pay no native call overhead),
            # recording this first call for the library's build at exit if there is none
            from .. import native

            if native.ENABLED:
                mod = self.__module__.removeprefix(_PACKAGE_PREFIX + ".")
                name = f"{mod}.{self.__qualname__}"
                if not _SET_UP:
                    return native.entry_call(self.dispatcher, name, args, _stamp())
                self._native = False  # (the dispatcher replaces this placeholder below)
                if native.load(name, args, _stamp()) is None:
                    return native.call_and_record(self.dispatcher(), name, args, _stamp())
        return self.dispatcher()(*args, **kwargs)

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("_fn", "_opts", "_disp", "_native"):
            raise AttributeError(name)
        return getattr(self.dispatcher(), name)

    def __repr__(self) -> str:
        return f"<LazyKernel {self.__module__}.{self.__qualname__}>"


_PACKAGE_PREFIX = __name__.split(".")[0]  # hydraulic_sim_pkg
_LAZY: list[LazyKernel] = []
_BOUND = 0  # how many of ``_LAZY`` :func:`materialize_all` has made and bound


def _rebind(swap: dict[int, object], prefix: str | None) -> None:
    """Replace, in every loaded module's globals (or only those named ``prefix...``), each
    value whose id is a key of ``swap`` by its value."""
    import sys

    for name, mod in list(sys.modules.items()):
        if mod is None or (prefix is not None and not name.startswith(prefix)):
            continue
        d = getattr(mod, "__dict__", None)
        if not isinstance(d, dict):
            continue
        for key, value in list(d.items()):
            new = swap.get(id(value))
            if new is not None and isinstance(value, LazyKernel):
                d[key] = new


def materialize_all() -> None:
    """Make every placeholder's dispatcher and bind it in place of the placeholder in every
    loaded module (a plug-in's module that imported a kernel included): called before
    anything is compiled, the compiler resolving globals by value."""
    global _BOUND
    if _BOUND == len(_LAZY):
        return  # every placeholder made and bound everywhere already
    setup()
    for lk in _LAZY:
        if lk._disp is None:
            lk._disp = _njit(lk._fn, lk._opts)
    _rebind({id(lk): lk._disp for lk in _LAZY}, None)
    _BOUND = len(_LAZY)


def cache_guarded() -> bool:
    """True when numba's disk cache is keyed on the kernel sources (the locator is in)."""
    if not JIT:
        return False
    _stamp()
    setup()
    return _CACHE_GUARDED


_REAL_DIRS: dict[str, str] = {}


def _realpath(path: str) -> str:
    """``os.path.realpath(path)``, resolving each directory once (the ~55 kernels' files
    sit in a few directories; a symlinked file is resolved as itself)."""
    head, tail = os.path.split(path)
    if head not in _REAL_DIRS:
        _REAL_DIRS[head] = os.path.realpath(head)
    full = os.path.join(_REAL_DIRS[head], tail)
    return full if not os.path.islink(full) else os.path.realpath(full)


def _stamp() -> str:
    """The kernel sources' stamp (computed once per process)."""
    global _STAMP, _KERNEL_FILES
    if _STAMP is None:
        _KERNEL_FILES = frozenset(_realpath(str(f)) for f in kernel_sources())
        _STAMP = sources_hash()
    return _STAMP


class EntryKernel:
    """An entry function (``kernel(network=True)``: called from Python, never inlined): its
    dispatcher is made when first needed; with ``native=True`` a call runs its native
    library when one is built for the argument types (``hydraulic_sim_pkg.native``: numba's
    cached machine code, loaded without importing numba), else the dispatcher, recording
    what the library's build at exit needs."""

    def __init__(self, fn: Callable, opts: dict, before_compile: Callable[[], None] | None,
                 native: bool) -> None:
        self._fn, self._opts, self._before, self._native = fn, opts, before_compile, native
        self._disp = None
        self._checks = 4  # calls looking for a library once numba is set up
        self.__wrapped__ = fn
        self.__name__ = getattr(fn, "__name__", "kernel")
        self.__qualname__ = getattr(fn, "__qualname__", self.__name__)
        self.__module__ = getattr(fn, "__module__", __name__)
        self.__doc__ = getattr(fn, "__doc__", None)
        mod = self.__module__.removeprefix(_PACKAGE_PREFIX + ".")
        self.native_name = f"{mod}.{self.__qualname__}"

    def dispatcher(self):
        """The numba dispatcher (made now if not yet)."""
        if self._disp is None:
            disp = _njit(self._fn, self._opts)
            if self._before is not None:
                if _QuickLoadCache is not None and isinstance(getattr(disp, "_cache", None),
                                                              _QuickLoadCache):
                    disp._cache.before_compile = self._before
                else:  # no disk cache known here: every process compiles it
                    self._before()
            self._disp = disp
        return self._disp

    def __call__(self, *args):
        if self._native:
            from .. import native

            if native.ENABLED:
                if not _SET_UP:  # numba not needed yet: the library, or the JIT recorded
                    return native.entry_call(self.dispatcher, self.native_name, args,
                                             _stamp())
                # numba is set up (a graph node, the Python loop): the dispatcher, whose
                # call costs ~3 us against the library's ~30 us from Python; the first
                # calls without a library still record one for the build at exit
                if self._checks > 0:
                    self._checks -= 1
                    if native.load(self.native_name, args, _stamp()) is None:
                        return native.call_and_record(self.dispatcher(), self.native_name,
                                                      args, _stamp())
        return self.dispatcher()(*args)

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("_fn", "_opts", "_disp", "_before", "_native",
                                             "_checks"):
            raise AttributeError(name)
        return getattr(self.dispatcher(), name)

    def __repr__(self) -> str:
        return f"<EntryKernel {self.__module__}.{self.__qualname__}>"


def kernel[F: Callable](fn: F, *, network: bool = False,
                        before_compile: Callable[[], None] | None = None,
                        native: bool = False) -> F:
    """Compile ``fn`` (nopython, cached on disk under the kernel-sources stamp).

    Every kernel is inlined into the compiled functions that call it (numba IR inlining,
    ``inline="always"``): a call between separately cached numba functions is an opaque call
    into another object file, which LLVM cannot inline and which passes every array as a
    reference-counted struct. ``error_model="numpy"``: a float division by zero gives inf or
    nan instead of a test and a raise on every division (the state then leaves the finite
    range, which the callers check). ``network=True`` is for an entry function called from
    Python (a loop over a whole network, ``sim.compiled``, or a block of samples): it
    allocates nothing, so it runs without numba's reference counting (``_nrt=False``),
    which otherwise increments and decrements a counter for every row view handed to a
    kernel (more than half of the step's time); ``native=True`` lets it run as a native
    library without numba once one is built (:class:`EntryKernel`). On a kernel that a
    component calls from Python while it is set up (``network=False``), ``native=True``
    does the same for calls made before numba is set up in the process (a library that
    would need numba's runtime is refused at its link). ``before_compile`` is
    called before ``fn`` is first compiled in a process (never when its cache entry loads):
    it binds globals that only the compiler reads (``sim.compiled``: the null laws).
    """
    if not JIT:
        return fn
    src = _realpath(fn.__code__.co_filename)
    _stamp()
    if src not in _KERNEL_FILES:
        raise RuntimeError(f"{src}: compiled functions live in physics/, sim/compiled.py or "
                           "sim/node_loop.py (the files the compile cache is keyed on)")
    opts: dict = {"error_model": "numpy", "inline": "always"}
    if network:
        opts = {"error_model": "numpy", "_nrt": False}
    # the disk cache is on wherever numba is set up with the guard (``setup``); without it
    # (a numba without the locator hook) ``cache`` is dropped there and every run compiles
    opts.update(cache=True, fastmath=False, nogil=True)
    if network or before_compile is not None:
        return EntryKernel(fn, opts, before_compile, native)  # type: ignore[return-value]
    if native:  # its dispatcher without numba's runtime (nothing it does allocates), so
        opts = {**opts, "_nrt": False}  # its library needs none (the loop inlines its IR)
    lk = LazyKernel(fn, opts, native)  # made when first needed
    _LAZY.append(lk)
    return lk  # type: ignore[return-value]
