"""Named layouts of the float rows a component's compiled kernel reads and writes.

A kernel (``physics.jit.kernel``) takes its parameters, state and outputs as float64 arrays;
a *layout* names their slots. It is a namedtuple instance whose fields are the slot names and
whose values are their indices, generated from a list of names or from a component's
``ParamSet`` (every numeric parameter, in declaration order, plus derived values), so no slot
number is written by hand. numba reads a global namedtuple as a constant: ``prm[PUMP.speed]``
compiles to a fixed index.
"""

from __future__ import annotations

import dataclasses
from collections import namedtuple
from collections.abc import Iterable
from typing import Any

import numpy as np


def layout(typename: str, names: Iterable[str]) -> Any:
    """A namedtuple instance ``(name_0=0, name_1=1, ...)``; ``len()`` is the row length."""
    names = tuple(names)
    return namedtuple(typename, names)(*range(len(names)))


def param_layout(typename: str, params_cls: type, extra: Iterable[str] = ()) -> Any:
    """The numeric (float, int, bool) parameters of ``params_cls``, then ``extra``."""
    names = [f.name for f in dataclasses.fields(params_cls)
             if isinstance(f.default, (bool, int, float))]
    return layout(typename, [*names, *extra])


def pack(lay: Any, source: Any = None, **values: float) -> np.ndarray:
    """A float row in layout ``lay``: each slot from ``values``, else ``source``'s attribute."""
    row = np.empty(len(lay))
    for name, i in zip(lay._fields, lay, strict=True):
        row[i] = float(values[name] if name in values else getattr(source, name))
    return row
