"""Plug-in cylinder effects as compiled laws: how a user's effect runs in the compiled loop.

A plug-in acting on a double-acting cylinder may give its physics as plain functions that
numba can compile (``math`` and arithmetic on floats, no Python objects), instead of the
Python hooks ``force``/``static_limit``/``advance`` of :class:`~.base.Effect`:

    force_law(p, s, x, v, pa, pb) -> float       load or kinetic friction [N], +x = extending
    static_law(p, s, x, v, pa, pb) -> float      breakaway force at rest [N] (Karnopp)
    leak_a_law(p, s, x, v, pa, pb) -> float      flow leaving chamber A [m^3/s]
    leak_b_law(p, s, x, v, pa, pb) -> float      flow leaving chamber B [m^3/s]
    advance_law(p, s, dt, x, v) -> None          the effect's own state after each sub-step

``p`` is the effect's parameter row (every numeric parameter of its ``Params``, in
declaration order: ``param_layout`` names the slots, so ``p[BAND.force]`` reads like the
equation), ``s`` its state row (slots ``state_names``, zero at the start). The cylinder's
kernel (``physics.kernels.cylinder_substeps``) calls them at every sub-step exactly where it
takes the Python hooks' values (forces, the static limit and the leaks before the sub-step,
the state after it), so the compiled loop, the Python loop and a ROS node give the same numbers.

The laws are compiled here with one fixed signature each and handed to the kernel as
function pointers (numba's first-class functions), so the kernel and the network loop are
compiled and cached once, whatever plug-ins a run has; only the small laws themselves are
compiled in each process. An effect without laws keeps the Python hooks and the Python loop.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .. import jit
from ..jit import JIT
from ..layout import pack, param_layout

LAW_HOOKS = ("force_law", "static_law", "leak_a_law", "leak_b_law", "advance_law")



def _signatures() -> tuple:
    """(``(p, s, x, v, pa, pb) -> float``: force_law, static_law, leak_a_law, leak_b_law;
    ``(p, s, dt, x, v) -> None``: advance_law), as numba types (numba imported here, when
    laws are first compiled, not at import)."""
    from numba import types

    row = types.float64[::1]
    f8 = types.float64
    return f8(row, row, f8, f8, f8, f8), types.none(row, row, f8, f8, f8)


def _quiet_first_class() -> None:
    """Ignore numba's "First-class function type feature is experimental" (its
    NumbaExperimentalFeatureWarning, that message only): the law tuples are first-class
    functions by design (see above), and numba warns each time it types them, at every call
    that passes them (``typeof`` of the tuple), once per process on the console. Set where
    the laws are compiled, each time: a filter set once at import is lost when the import ran
    inside ``warnings.catch_warnings()`` (as in a pytest test), and the warning came back for
    every later run in that process. Other warnings are left alone."""
    if JIT:  # (by its message: the category is numba's, which is not imported yet)
        warnings.filterwarnings("ignore", "First-class function type feature is experimental")


def no_force(p: np.ndarray, s: np.ndarray, x: float, v: float, pa: float, pb: float) -> float:
    """The law of an effect that has none: 0 N (0 m^3/s for a leak law)."""
    return 0.0


def no_advance(p: np.ndarray, s: np.ndarray, dt: float, x: float, v: float) -> None:
    """The state law of an effect that has none."""


_compiled: dict[Any, Any] = {}


def _compile(fn, sig):
    """``fn`` compiled with ``sig`` (once per function and process; the null laws of this
    module cached on disk under the kernel-sources stamp, a user's laws compiled afresh in
    each process, so an edit of them is never served stale)."""
    if not JIT:
        return fn
    key = (fn, str(sig))
    if key not in _compiled:
        ours = fn in (no_force, no_advance)
        # as ``numba.njit(sig, ...)(fn)``, with the cache entry loaded quickly (``jit``)
        cache = ours and jit.cache_guarded()  # (numba set up here)
        disp = jit.quick_load(jit.numba.njit(error_model="numpy", cache=cache)(fn))
        if not ours:  # a user's law may call this package's kernels: make them first
            jit.materialize_all()
        disp.compile(sig)
        disp.disable_compile()
        _compiled[key] = disp
    return _compiled[key]


def has_laws(effect) -> bool:
    """True when ``effect`` gives its cylinder physics as compiled laws."""
    return any(getattr(type(effect), hook, None) is not None for hook in LAW_HOOKS)


class CylinderLaws:
    """The compiled laws of a list of plug-in effects, with their parameter and state rows
    stacked (row ``q`` for effect ``q``), as the cylinder kernel takes them.

    The laws (``force``, ``static``, ``leak_a``, ``leak_b``, ``advance``: a tuple of compiled
    functions each) are compiled, or loaded from the disk cache, when first read: a rig
    whose cylinders have no plug-in laws never reads them in the compiled loop (it passes
    None), and loading the two null laws' cache entries was ~60 ms of a warm run."""

    def __init__(self, effects: list) -> None:
        self.effects = list(effects)
        _quiet_first_class()  # every run: a loop compiled later types the null laws too
        n = max(len(self.effects), 1)  # the kernel always gets one row (laws unused at 0)
        prows, srows = [], []
        for e in self.effects:
            cls = type(e)
            prows.append(pack(param_layout(f"{cls.__name__}Row", type(e.params)), e.params))
            srows.append(np.zeros(len(getattr(cls, "state_names", ()))))
        self.count = len(self.effects)
        self.params = _table(prows, n)
        self.state = _table(srows, n)
        self._laws: tuple | None = None

    def _compiled(self) -> tuple:
        """(force, static, leak_a, leak_b, advance), compiled once per instance."""
        if self._laws is None:
            _quiet_first_class()
            sig, asig = _signatures() if JIT else (None, None)
            hooks = [[getattr(type(e), hook, None) for hook in LAW_HOOKS]
                     for e in self.effects] or [[None] * len(LAW_HOOKS)]
            self._laws = tuple(
                tuple(_compile(fns[i] or (no_advance if i == 4 else no_force),
                               asig if i == 4 else sig) for fns in hooks)
                for i in range(len(LAW_HOOKS)))
        return self._laws

    force = property(lambda self: self._compiled()[0])
    static = property(lambda self: self._compiled()[1])
    leak_a = property(lambda self: self._compiled()[2])
    leak_b = property(lambda self: self._compiled()[3])
    advance = property(lambda self: self._compiled()[4])


def _table(rows: list[np.ndarray], n: int) -> np.ndarray:
    """Rows stacked into an ``n x max(len)`` table (at least 1 x 1), zero-padded."""
    width = max([r.size for r in rows], default=0) or 1
    out = np.zeros((n, width))
    for q, r in enumerate(rows):
        out[q, :r.size] = r
    return out


_NULL: CylinderLaws | None = None


def no_laws() -> tuple:
    """The laws of a cylinder without plug-ins, as the kernel takes them (force, static,
    leak A, leak B, advance): compiled loops pass these as constants with no law rows
    (``nq = 0``), so the calls are compiled out (``sim.compiled``, ``sim.node_loop``).
    Compiled (or loaded) at the first call, not at import."""
    global _NULL
    if _NULL is None:
        _NULL = CylinderLaws([])
    return (_NULL.force, _NULL.static, _NULL.leak_a, _NULL.leak_b, _NULL.advance)
