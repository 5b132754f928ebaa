"""A single TLM line between two terminations, stepped by the line kernels every loop uses
(``physics.line.line_arrive`` / ``line_push``), for the line tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from hydraulic_sim_pkg.physics.line import Line, line_arrive, line_push

# a termination: (step k, arriving wave c, port impedance zc) -> (effort e, flow f into it)
End = Callable[[int, float, float], tuple[float, float]]


def pressure_source(p: Callable[[int], float]) -> End:
    """A stiff volume at pressure ``p(k)``: e = p, f = (c - p) / zc."""
    return lambda k, c, zc: (p(k), (c - p(k)) / zc)


def closed() -> End:
    """A blocked port: f = 0, e = c."""
    return lambda k, c, zc: (c, 0.0)


def flow_source(q: Callable[[int], float]) -> End:
    """A flow ``q(k)`` pushed into the line: f = -q, e = c + zc q."""
    return lambda k, c, zc: (c + zc * q(k), -q(k))


def simulate(line: Line, n_steps: int, end_a: End, end_b: End, p0: float = 0.0
             ) -> dict[str, np.ndarray]:
    """Step the line ``n_steps`` times from rest at ``p0``; the ends' e, f and c per step."""
    st, par = line.state(p0, p0)
    out = {key: np.empty(n_steps) for key in ("ea", "fa", "eb", "fb", "ca", "cb")}
    for k in range(n_steps):
        ca, cb = line_arrive(st, par, k)
        ea, fa = end_a(k, ca, line.zc)
        eb, fb = end_b(k, cb, line.zc)
        line_push(st, par, k, ea, fa, eb, fb, line.zs)
        for key, v in (("ea", ea), ("fa", fa), ("eb", eb), ("fb", fb), ("ca", ca),
                       ("cb", cb)):
            out[key][k] = v
    return out
