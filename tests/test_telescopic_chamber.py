"""telescopic_coupling's chamber: a pressure state filled by the displaced oil, drained through
the return restriction (``kernels.coupling_pressure``), against analytic limits."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics import kernels as K
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.metrics import summarize
from hydraulic_sim_pkg.sim.runner import run

RIG = CONFIG_DIR / "thesis_rig.yaml"
K_R = 5.3e-8  # m^3/(s Pa^0.5), the effect's default
P_BACK = 1.0e5
C_T = 1.2e-3 / 9e8  # 1.2 L of oil [m^3/Pa]


def _terms(dp_t: float = 1.0) -> np.ndarray:
    tm = K.new_terms(1.01325e5, 0.4)
    tm[K.T_TC_KR], tm[K.T_TC_PB], tm[K.T_TC_DPT] = K_R, P_BACK, dp_t
    return tm


def _relax(dt: float, t_end: float, u0: float) -> float:
    tm = _terms()
    p = P_BACK + u0
    for _ in range(round(t_end / dt)):
        p = K.coupling_pressure(tm, p, 0.0, C_T, dt)
    return p - P_BACK


def test_closed_chamber_relaxes_through_the_orifice_as_the_analytic_solution():
    # C du/dt = -K sqrt(u): sqrt(u) = sqrt(u0) - K t / (2 C)
    u0, t_end = 100e5, 0.05
    exact = (math.sqrt(u0) - K_R * t_end / (2.0 * C_T)) ** 2
    assert 0.2 * u0 < exact < 0.8 * u0  # a real decay over the window
    errs = [abs(_relax(dt, t_end, u0) - exact) for dt in (1e-4, 5e-5, 2.5e-5)]
    assert errs[0] < 1e-2 * exact
    # backward Euler: first order, the error halves with the step
    for a, b in itertools.pairwise(errs):
        assert a / b == pytest.approx(2.0, rel=0.1)


def test_steady_push_gives_the_algebraic_pressure_with_the_linear_time_constant():
    q = 1.7e-4  # m^3/s pushed in
    u_ss = (q / K_R) ** 2
    tm = _terms()
    dt = 1e-5
    tau = C_T * 2.0 * u_ss / q  # C / (dQ/dp) at the steady point
    # a small step about the steady point: 1 - 1/e of it after tau
    p = P_BACK + 0.99 * u_ss
    for _ in range(round(tau / dt)):
        p = K.coupling_pressure(tm, p, q, C_T, dt)
    frac = (p - P_BACK - 0.99 * u_ss) / (0.01 * u_ss)
    assert frac == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)
    for _ in range(round(20 * tau / dt)):
        p = K.coupling_pressure(tm, p, q, C_T, dt)
    assert p - P_BACK == pytest.approx(u_ss, rel=1e-9)


def test_a_vanishing_volume_gives_the_algebraic_law_in_one_step():
    tm = _terms()
    q = 1.0e-4
    for c in (1e-18, 1e-20):
        p = K.coupling_pressure(tm, P_BACK, q, c, 1e-4)
        assert p - P_BACK == pytest.approx((q / K_R) ** 2, rel=1e-3)


def test_coupling_volume_counts_the_stages_not_yet_in():
    tm = _terms()
    tm[K.T_TC_V0] = 2e-4
    area, end = np.array([2e-3, 2.5e-3, 9.5e-3, 0.0]), np.array([0.15, 0.3, 0.4, np.inf])
    full = 2e-4 + 2e-3 * 0.15 + 2.5e-3 * 0.15 + 9.5e-3 * 0.1
    assert K.coupling_volume(tm, area, end, 0.0) == pytest.approx(full, rel=1e-12)
    assert K.coupling_volume(tm, area, end, 0.2) == pytest.approx(
        2e-4 + 2.5e-3 * 0.1 + 9.5e-3 * 0.1, rel=1e-12)
    assert K.coupling_volume(tm, area, end, 0.4) == pytest.approx(2e-4, rel=1e-12)


def _coupled(compressible: bool, *more: str):
    flag = "true" if compressible else "false"
    return run(load_config(RIG, ["telescopic_coupling.enabled=true",
                                 f"telescopic_coupling.compressible={flag}", *more]),
               engine="compiled", duration=11.0)


@pytest.fixture(scope="module")
def coupled_runs():
    return {"algebraic": _coupled(False), "chamber": _coupled(True),
            "half_step": _coupled(True, "cylinder.substeps=2"),
            "stiff_algebraic": _coupled(False, "fluid.bulk_modulus=9e10"),
            "stiff_chamber": _coupled(True, "fluid.bulk_modulus=9e10")}


def _rms(a, b, key="cylinder.x") -> float:
    return float(np.sqrt(np.mean((a.signals[key] - b.signals[key]) ** 2)))


def test_the_chamber_lags_the_stage_change_and_converges(coupled_runs):
    r = coupled_runs
    lag = _rms(r["chamber"], r["algebraic"])
    # the 1.2 L chamber takes ~0.15 s to build up the big stage's pressure: the rod runs on
    assert lag > 2e-4, lag
    # the same run with half the step agrees far better than the two laws do
    assert _rms(r["chamber"], r["half_step"]) < 0.1 * lag
    # the algebraic law is the limit of a stiff chamber (100x the bulk modulus)
    assert _rms(r["stiff_chamber"], r["stiff_algebraic"]) < 0.1 * lag
    for name in ("algebraic", "chamber", "half_step"):
        pa = r[name].signals["cylinder.p_a"]
        assert np.all(np.isfinite(pa)) and pa.max() < 205e5  # held at the relief, no spike
    m = summarize(r["chamber"])
    assert m["extension_time_s"] is None or m["extension_time_s"] > 10.0
