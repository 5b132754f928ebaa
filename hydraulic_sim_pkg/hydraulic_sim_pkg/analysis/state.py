"""The diagnosis' shared state: the target and masks each worker process simulates against,
the bins of the held-out ranking (set by :func:`.diagnose.diagnose`), per-bin error sums.

Part of the diagnosis (:mod:`.diagnose`).
"""

from __future__ import annotations

import numpy as np

from .compare import Target

_TARGET: Target | None = None
_MASKS: tuple[np.ndarray, np.ndarray] | None = None
_BINS: np.ndarray | None = None  # per grid point: 2 * block + (1 in a line transient)
#: (baseline bin SSE, samples per bin, fit blocks' bins, held-out blocks' bins) for ranking
#: by parts (parent process only)
_PARTS: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
#: the baseline's line transients (diagnose.event_mask), left out of the force balance
_EVENTS: np.ndarray | None = None


def _init(target: Target, masks: tuple[np.ndarray, np.ndarray],
          bins: np.ndarray | None = None) -> None:
    global _TARGET, _MASKS, _BINS
    _TARGET, _MASKS, _BINS = target, masks, bins


def _bin_sse(ev) -> np.ndarray | None:
    """Squared residual (in noise floors) summed per bin (block x in/out of a transient)."""
    if _BINS is None:
        return None
    m = ev.mask()
    z = np.zeros(m.shape)
    for n in ev.target.names:
        z += np.nan_to_num(ev.residual[n] / ev.target.noise[n]) ** 2
    n_bins = 2 * (int(_BINS.max()) // 2 + 1)  # (outside, inside) for every block
    return np.bincount(_BINS[m], weights=z[m], minlength=n_bins)


def _change_bins(ev_a, ev_b) -> np.ndarray | None:
    """Squared difference of two models' outputs (noise floors), summed per bin."""
    if _BINS is None:
        return None
    m = ev_a.mask() & ev_b.mask()
    z = np.zeros(m.shape)
    for n in ev_a.target.names:
        z += np.nan_to_num((ev_a.model[n] - ev_b.model[n]) / ev_a.target.noise[n]) ** 2
    n_bins = 2 * (int(_BINS.max()) // 2 + 1)
    return np.bincount(_BINS[m], weights=z[m], minlength=n_bins)
