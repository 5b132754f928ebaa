"""One simulation of the model with a candidate at given knob values, against the target
(in a worker process), and the runner that batches them on the process pool.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError, SimulationError
from . import state
from .candidate import parts
from .compare import Comparison
from .significance import part_score
from .state import _bin_sse

if TYPE_CHECKING:
    from .fitting import _Fit


SHIFT = "command_shift"  # the baseline knob refitted with each candidate


def _evaluate(effect: str | None, values: dict[str, float]):
    """(fit residual vector, fit error, held-out error, evaluation) of the model with
    ``effect`` at ``values``, or None when that model cannot be simulated."""
    target, (fit, held) = state._TARGET, state._MASKS
    values = dict(values)
    shift = values.pop(SHIFT, target.options.command_shift)
    cfg = target.config
    if effect is not None:
        for name, params in parts(effect, values, target.config).items():
            cfg = cfg.with_effect(name, True, **params)
    target.command_shift = shift
    try:
        ev = target.evaluate(cfg)
    except (SimulationError, ConfigError):
        return None
    finally:
        target.command_shift = target.options.command_shift
    r = ev.stacked_residual(fit)
    return r, ev.error(fit), ev.error(held), ev


def _values(entry: dict[str, Any]) -> dict[str, float]:
    if "params_applied" in entry:
        return {**entry["params_applied"], SHIFT: entry["command_shift_applied_s"]}
    return {**entry["params"], SHIFT: entry["command_shift_s"]}


def _sim_task(args: tuple[str | None, dict[str, float]]):
    """One simulation in a worker: (residual, fit error, held-out error, CPU seconds)."""
    t0 = time.process_time()
    out = _evaluate(*args)
    if out is None:
        return None
    r, e_fit, e_held, ev = out
    return r, e_fit, e_held, ev.error(), time.process_time() - t0, _bin_sse(ev)


class _Sims:
    """Runs simulations: on the process pool when there is one (every stage submits all the
    simulations it can run at once, so both cores stay busy), else in this process."""

    #: the last this many simulations' results are kept: a stage that asks again for a point
    #: already simulated (the leader's best point on the whole run, a polish grid through the
    #: best point, the command timing at a value tried) gets it without a simulation
    MEMO = 512

    def __init__(self, pool: ProcessPoolExecutor | None) -> None:
        self.pool = pool
        self.count = 0  # simulations run, every stage
        self.memo: dict[tuple, Any] = {}
        self.lock = threading.Lock()  # the refined candidates' threads share it

    def map(self, effect: str, points: list[dict[str, float]]) -> list:
        return self._run([(effect, p) for p in points])

    def batch(self, work: list[tuple[_Fit, dict[str, float]]]) -> None:
        """Simulate points of several candidates at once; each fit books its own."""
        outs = self._run([(f.cand.effect, p) for f, p in work])
        for (f, p), out in zip(work, outs, strict=True):
            f.record([p], [out])

    def _run(self, tasks: list) -> list:
        keys = [(e, tuple(sorted(p.items()))) for e, p in tasks]
        with self.lock:  # each point once (a simulation is deterministic)
            got = {k: self.memo[k] for k in keys if k in self.memo}
            todo = {k: t for k, t in zip(keys, tasks, strict=True) if k not in got}
            self.count += len(todo)
        if self.pool is None:
            outs = [_sim_task(t) for t in todo.values()]
        else:
            outs = list(self.pool.map(_sim_task, todo.values()))
        got.update(zip(todo, outs, strict=True))
        with self.lock:
            self.memo.update(zip(todo, outs, strict=True))
            for k in list(self.memo)[: max(len(self.memo) - self.MEMO, 0)]:
                del self.memo[k]
        return [got[k] for k in keys]


def _held_score(bins: np.ndarray | None, ref_bins: np.ndarray | None = None) -> float:
    """What the ranking sorts by: the held-out part score of a fit's per-bin error ``bins``
    against ``ref_bins`` (default: the baseline's; inf without bins). The ranking, the forward
    selection's order and :func:`_search`'s choice of the leader whose values it applies all
    sort by this one unrounded figure, so that they agree (the ranking's rows round it: sorted
    by those, near ties fell back to the candidates' order and the row on top could be another
    than the one applied, and show no applied error)."""
    if bins is None or state._PARTS is None:
        return math.inf
    base_bins, counts, _, held = state._PARTS
    return part_score(base_bins if ref_bins is None else ref_bins, bins, counts, held)[0]


def _rank_key(f: _Fit, ref_bins: np.ndarray | None = None) -> float:
    """:func:`_held_score` of a fit (its error after, outside a diagnosis)."""
    if state._PARTS is None:
        return f.best["error_after"]
    return _held_score(f.best.get("bins"), ref_bins)


def _reference_ev(base: Comparison, effect: str | None, res: dict[str, Any] | None):
    """The current selection's model (the baseline's before the first step)."""
    if effect is None or res is None:
        return base.evaluation
    out = _evaluate(effect, res["params"])
    return out[3] if out is not None else None
