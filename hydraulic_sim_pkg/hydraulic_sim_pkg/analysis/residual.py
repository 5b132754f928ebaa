"""What the model does not explain, as a force on the rod and a flow out of each chamber.

From a comparison (:func:`analysis.compare.compare`): the measured chamber pressures
``p_a``, ``p_b`` and rod position ``x`` on the comparison grid, the model's same signals, and
the model's cylinder (areas ``A_a``, ``A_b``, moving mass ``m``, dead volumes ``V0``, stroke
``S``) and oil (bulk modulus ``Be``).

**Derivatives.** Velocity, acceleration and the pressure rates come from a Savitzky-Golay
filter (a local cubic fitted by least squares over ``window_s`` seconds and differentiated at
its centre; Savitzky and Golay 1964; written here with numpy: the coefficients are a row of
the pseudo-inverse of the window's Vandermonde matrix), the same filter on the measured and
on the model's signals, so that its lag and smoothing cancel in every difference below.

**Force balance on the rod** (the cylinder's Newton equation, ``physics/cylinder.py``:
``m dv/dt = p_a A_a - p_b A_b + F``, F every other force, +x = extending), written for the
rig and for the model at the same time and subtracted::

    F_u = m (a_meas - a_model) - A_a (p_a,meas - p_a,model) + A_b (p_b,meas - p_b,model)

the force [N] acting on the rod in the rig but not in the model (negative: resisting
extension). Valid away from the end stops (the stop's contact force is in neither balance).

**Flow balance of each chamber** (the cylinder's continuity equations, Merritt eq. 2-7:
``q_in = A_a v + C_a dp_a/dt + q_out``, ``C_a = (V0_a + A_a x + V_hose,a) / Be``, the hose at
the port included): the oil the rig's chamber takes, against the model's, plus what the
supply would have given at the measured pressure instead of the model's (the relief valve
passes ``G_r (p - p_crack)``, so a lower pressure at the hold means more oil to the
chamber)::

    Q_u,a = (A_a v + C_a dp_a/dt)_model - (A_a v + C_a dp_a/dt)_meas - Y_s (p_a,meas - p_a,model)
    Q_u,b = (-A_b v + C_b dp_b/dt)_model - (-A_b v + C_b dp_b/dt)_meas - Y_s,b (...)

the flow [m^3/s] leaving each chamber in the rig but not in the model (a leak); ``Y_s`` is
the relief's gradient while the model's relief is open and the valve connects the pump to
that chamber, else 0.

**Uncertainty bands** (1 sigma) from the comparison's noise floors ``sigma`` (per signal, on
the grid) through each filter's noise gain ``||c||`` (white noise through a linear filter):
``sigma_F = sqrt((m ||c''|| sigma_x)^2 + (A_a sigma_pa)^2 + (A_b sigma_pb)^2)`` and
``sigma_Q = sqrt((A ||c'|| sigma_x)^2 + (C ||c'|| sigma_p)^2 + (Y_s sigma_p)^2)``.
Samples are correlated over the filter's window; the bands are per sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..units import P_ATM

#: rig signals read here (measurement side names)
PA, PB, POS = "cylinder/port_a", "cylinder/port_b", "cylinder/position"


def savgol_coeffs(window: int, order: int, deriv: int, dt: float) -> np.ndarray:
    """Savitzky-Golay convolution coefficients for the ``deriv``-th derivative at the centre
    of an odd ``window`` of samples ``dt`` apart, polynomial ``order`` (for ``np.convolve``,
    i.e. already reversed)."""
    if window % 2 != 1 or window <= order:
        raise ValueError(f"Savitzky-Golay window must be odd and > order, got {window}")
    half = window // 2
    k = np.arange(-half, half + 1, dtype=float)
    vander = k[:, None] ** np.arange(order + 1)[None, :]
    pinv = np.linalg.pinv(vander)  # (order+1, window): polynomial coefficients from samples
    fact = float(np.prod(np.arange(1, deriv + 1))) if deriv else 1.0
    return (pinv[deriv] * fact / dt ** deriv)[::-1]


def savgol(y: np.ndarray, window: int, order: int, deriv: int, dt: float) -> np.ndarray:
    """``y`` filtered (``deriv`` = 0) or differentiated by Savitzky-Golay; the ends are
    extended with their first/last value; NaNs are filled by interpolation first."""
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    if not ok.all():
        idx = np.arange(y.size)
        y = np.interp(idx, idx[ok], y[ok]) if ok.any() else np.zeros_like(y)
    c = savgol_coeffs(window, order, deriv, dt)
    half = window // 2
    padded = np.concatenate((np.full(half, y[0]), y, np.full(half, y[-1])))
    return np.convolve(padded, c, mode="valid")


@dataclass
class Filter:
    """The stated derivative filter: Savitzky-Golay, cubic, over ``window_s`` seconds."""

    window_s: float = 0.041
    order: int = 3

    def samples(self, rate: float) -> int:
        n = max(self.order + 2, round(self.window_s * rate))
        return n if n % 2 else n + 1

    def describe(self, rate: float) -> str:
        n = self.samples(rate)
        return (f"Savitzky-Golay, polynomial order {self.order}, {n} samples "
                f"({n / rate * 1e3:.0f} ms) at {rate:g} Hz")


@dataclass
class Residuals:
    """The unexplained force and flows on the comparison grid, with what they rest on."""

    t: np.ndarray
    #: measured states (filtered): position [m], velocity [m/s], pressures [Pa abs], rates
    x: np.ndarray
    v: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    dpa: np.ndarray
    dpb: np.ndarray
    force: np.ndarray  # N, acting on the rod in the rig and not in the model (+x = extending)
    flow_a: np.ndarray  # m^3/s leaving chamber A in the rig and not in the model
    flow_b: np.ndarray  # m^3/s leaving chamber B
    force_band: np.ndarray  # N, 1 sigma
    flow_a_band: np.ndarray  # m^3/s, 1 sigma
    flow_b_band: np.ndarray
    force_valid: np.ndarray  # bool: away from the end stops and the start
    flow_valid: np.ndarray  # bool: away from the start
    geometry: dict[str, float]
    filter_text: str
    notes: list[str] = field(default_factory=list)
    command: np.ndarray | None = None  # V, the model's command on the grid

    def summary(self) -> dict[str, Any]:
        """Sizes of the residuals against their bands (RMS over the valid samples)."""
        def rms(y: np.ndarray, m: np.ndarray) -> float:
            return float(np.sqrt(np.mean(y[m] ** 2))) if m.any() else 0.0
        out = {"filter": self.filter_text, "notes": self.notes}
        for name, y, band, m, unit in (
                ("force", self.force, self.force_band, self.force_valid, "N"),
                ("flow_a", self.flow_a, self.flow_a_band, self.flow_valid, "m^3/s"),
                ("flow_b", self.flow_b, self.flow_b_band, self.flow_valid, "m^3/s")):
            out[name] = {"rms": float(f"{rms(y, m):.4g}"), "band_rms": float(
                f"{rms(band, m):.4g}"), "unit": unit}
        return out


def _compliance(res, cyl: str, port: str) -> float:
    """Hose compliance [m^3/Pa] at a cylinder port (a TLM hose: ``V / Be = T / Zc``)."""
    for c in res.rig.connections:
        if c.kind == "hose" and (cyl, port) in (c.a, c.b):
            return float(c.line.physical_delay / c.line.zc) if c.line.zc > 0 else 0.0
    return 0.0


def residuals(comparison, filt: Filter | None = None, stop_margin: float = 3e-3
              ) -> Residuals:
    """The unexplained force and flows of ``comparison`` (module doc)."""
    filt = filt or Filter()
    ev = comparison.evaluation
    target, res = ev.target, ev.result
    g = target.grid
    rate = target.options.rate
    dt = 1.0 / rate
    n = filt.samples(rate)
    notes: list[str] = []
    cyl = next((k for k, c in res.rig.components.items() if c.kind == "cylinder"), None)
    if cyl is None:
        from ..errors import ConfigError

        raise ConfigError("the residual force and flow need a cylinder in the rig",
                          source=ev.config.source)
    p = res.rig.components[cyl].p
    be = float(res.rig.fluid.bulk_modulus)
    t_model = res.t + ev.offset

    def model_sig(key: str) -> np.ndarray:
        return np.interp(g, t_model, res.signals[key])

    def pair(name: str, key: str) -> tuple[np.ndarray, np.ndarray, float]:
        """(measured, model) on the grid and the noise floor; the model's own signal when
        the measurement lacks the channel (its residual is then zero)."""
        mod = ev.model[name] if name in ev.model else model_sig(key)
        if name in target.observed:
            meas = target.observed[name]
            return np.where(np.isfinite(meas), meas, mod), mod, float(target.noise[name])
        notes.append(f"{name} not measured: the model's is used (its residual is taken as 0)")
        return mod, mod, 0.0

    pa_m, pa_mod, s_pa = pair(PA, f"{cyl}.p_a")
    pb_m, pb_mod, s_pb = pair(PB, f"{cyl}.p_b")
    x_m, x_mod, s_x = pair(POS, f"{cyl}.x")

    def d(y: np.ndarray, k: int) -> np.ndarray:
        return savgol(y, n, filt.order, k, dt)

    c1 = savgol_coeffs(n, filt.order, 1, dt)
    c2 = savgol_coeffs(n, filt.order, 2, dt)
    g1, g2 = float(np.linalg.norm(c1)), float(np.linalg.norm(c2))
    v_m, v_mod = d(x_m, 1), d(x_mod, 1)
    a_m, a_mod = d(x_m, 2), d(x_mod, 2)
    dpa_m, dpa_mod = d(pa_m, 1), d(pa_mod, 1)
    dpb_m, dpb_mod = d(pb_m, 1), d(pb_mod, 1)
    aa, ab, m = float(p.area_a), float(p.area_b), float(p.mass)
    force = m * (a_m - a_mod) - aa * (pa_m - pa_mod) + ab * (pb_m - pb_mod)
    xs = d(x_m, 0)
    ca = (p.dead_volume_a + aa * np.clip(xs, 0.0, p.stroke)) / be + _compliance(res, cyl, "A")
    cb = (p.dead_volume_b + ab * np.clip(p.stroke - xs, 0.0, p.stroke)) / be + _compliance(
        res, cyl, "B")
    # the supply's admittance: the relief valve while it is open, towards the chamber the
    # valve connects to the pump
    u = next((model_sig(k) for k in res.signals if k.endswith(".u")), np.zeros_like(g))
    pump = next((k for k, c in res.rig.components.items() if c.kind == "pump"), None)
    ys_a = np.zeros_like(g)
    ys_b = np.zeros_like(g)
    if pump is not None and f"{pump}.q_relief" in res.signals:
        grad = float(getattr(res.rig.components[pump].p, "relief_gradient", 0.0))
        open_ = model_sig(f"{pump}.q_relief") > 1e-9
        ys_a = np.where(open_ & (u > 1e-6), grad, 0.0)
        ys_b = np.where(open_ & (u < -1e-6), grad, 0.0)
    flow_a = (aa * v_mod + ca * dpa_mod) - (aa * v_m + ca * dpa_m) - ys_a * (pa_m - pa_mod)
    flow_b = (-ab * v_mod + cb * dpb_mod) - (-ab * v_m + cb * dpb_m) - ys_b * (pb_m - pb_mod)
    force_band = np.full(g.shape, np.sqrt((m * g2 * s_x) ** 2 + (aa * s_pa) ** 2
                                          + (ab * s_pb) ** 2))
    flow_a_band = np.sqrt((aa * g1 * s_x) ** 2 + (ca * g1 * s_pa) ** 2 + (ys_a * s_pa) ** 2)
    flow_b_band = np.sqrt((ab * g1 * s_x) ** 2 + (cb * g1 * s_pb) ** 2 + (ys_b * s_pb) ** 2)
    start = g >= target.options.skip_start + n * dt
    end = g <= g[-1] - n * dt
    free = np.ones(g.shape, bool)
    for xx in (x_m, x_mod):
        free &= (xx > stop_margin) & (xx < p.stroke - stop_margin)
    # and a filter window either side of any sample at a stop
    free = np.convolve(free.astype(float), np.ones(n), mode="same") >= n - 0.5
    return Residuals(g, xs, d(x_m, 1), d(pa_m, 0), d(pb_m, 0), dpa_m, dpb_m, force, flow_a,
                     flow_b, force_band, flow_a_band, flow_b_band, start & end & free,
                     start & end, {"area_a": aa, "area_b": ab, "mass": m,
                                   "stroke": float(p.stroke), "ambient": P_ATM},
                     filt.describe(rate), notes, u)
