"""Hose wall friction (``line_friction``, ``physics.line``): the steady laminar pressure
drop, the decay of a blocked line's first mode against Brown's laminar line, a finely
segmented line as reference, and that a lossy line never makes energy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics import line as tlm
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from line_helpers import closed, flow_source, pressure_source, simulate

RHO, NU, BE, BORE, LENGTH = 851.8, 7.3e-5, 900e6, 0.012, 1.5  # VG 68 at 38 C, 12 mm hose
A_SOUND = math.sqrt(BE / RHO)
T_LINE = LENGTH / A_SOUND
R_LAM = 128.0 * RHO * NU * LENGTH / (math.pi * BORE ** 4)


def _hose(h: float, **kw) -> tlm.Line:
    return tlm.hose("test", LENGTH, BORE, RHO, BE, h, viscosity=NU, **kw)


@pytest.mark.parametrize("factor", [1.0, 3.0])
def test_steady_pressure_drop_is_r_q(factor):
    q = 20.0 / 60e3  # 20 L/min
    h = 1e-4
    line = _hose(h, resistance_factor=factor)
    assert line.resistance == pytest.approx(factor * R_LAM, rel=1e-12)
    out = simulate(line, 8000, flow_source(lambda k: q), pressure_source(lambda k: 50e5),
                   p0=50e5)
    dp = out["ea"][-1] - out["eb"][-1]
    assert dp == pytest.approx(factor * R_LAM * q, rel=1e-6)
    assert -out["fb"][-1] == pytest.approx(-q, rel=1e-9)  # all of q leaves at b


def _decay(y: np.ndarray, h: float, t_from: float, t_to: float) -> tuple[float, float]:
    """(decay rate [1/s], frequency [rad/s]) of the dominant oscillation of ``y``: the slope
    of the log of its peak per quarter-wave period, and the mean period of its zero
    crossings."""
    t = (np.arange(y.size) + 1) * h
    period = 4.0 * T_LINE
    peaks, times = [], []
    for i in range(int(t_from / period), int(t_to / period)):
        m = (t >= i * period) & (t < (i + 1) * period)
        j = int(np.argmax(np.abs(y[m])))
        peaks.append(abs(y[m][j]))
        times.append(t[m][j])
    sigma = -np.polyfit(times, np.log(peaks), 1)[0]
    sel = (t >= t_from) & (t < t_to)
    ts, ys = t[sel], y[sel]
    cross = ts[:-1][np.sign(ys[:-1]) != np.sign(ys[1:])]
    omega = math.pi / float(np.mean(np.diff(cross)))
    return float(sigma), omega


def _blocked_line_step(line: tlm.Line, h: float, duration: float) -> np.ndarray:
    """Closed-end pressure after a 1 bar step at the open end (a stiff volume)."""
    out = simulate(line, round(duration / h), pressure_source(lambda k: 1e5), closed())
    return out["eb"] - 1e5


def test_first_mode_decays_as_the_laminar_line():
    """Brown's laminar line: the first mode of a 1.5 m, 12 mm hose of VG 68 at 38 C from a
    stiff volume to a closed end, ``cosh(Gamma(s) L) = 0``, rings at 166 Hz and decays at
    34 1/s, four times the steady-resistance rate 16 nu / d^2. The TLM line with friction
    at a fine step holds both within 3 %; with the steady part only, it decays at the
    telegraph line's rate within 3 %."""
    s1 = tlm.quarter_wave_mode(LENGTH, BORE / 2, NU, A_SOUND)
    assert -s1.real == pytest.approx(34.08, rel=0.01)
    sigma_steady = 16.0 * NU / BORE ** 2
    for h in (1e-4, 5e-5):
        sigma, omega = _decay(_blocked_line_step(_hose(h), h, 0.2), h, 0.01, 0.2)
        assert sigma == pytest.approx(-s1.real, rel=0.03), h
        assert omega == pytest.approx(s1.imag, rel=0.01), h
    h = 1e-4
    sigma, omega = _decay(_blocked_line_step(_hose(h, frequency_factor=0.0), h, 0.3), h,
                          0.01, 0.3)
    assert sigma == pytest.approx(sigma_steady, rel=0.03)
    assert omega == pytest.approx(math.pi / (2 * T_LINE), rel=0.01)


def _ladder_step(n_seg: int, h: float, n_steps: int) -> np.ndarray:
    """Reference: the hose as ``n_seg`` lumped R-L-C sections (each L/n_seg long: inertance
    rho l / A, resistance R/n_seg, compliance A l / Be), open end at a stiff volume stepped
    by 1 bar, far end closed; the linear ODE integrated exactly (matrix exponential).
    Returns the closed-end pressure less the step at t = h, 2h, ..."""
    area = math.pi * BORE ** 2 / 4
    seg = LENGTH / n_seg
    inert, res, comp = RHO * seg / area, R_LAM / n_seg, area * seg / BE
    # state: flows q_1..q_n (into section i), pressures p_1..p_n (node after section i)
    n = n_seg
    a = np.zeros((2 * n, 2 * n))
    b = np.zeros(2 * n)
    for i in range(n):
        # inert dq_i/dt = p_{i-1} - p_i - res q_i  (p_0: the source)
        a[i, i] = -res / inert
        a[i, n + i] = -1.0 / inert
        if i > 0:
            a[i, n + i - 1] = 1.0 / inert
        else:
            b[i] = 1.0 / inert
        # comp_i dp_i/dt = q_i - q_{i+1} (the closed end's node holds half a section)
        c_i = comp if i + 1 < n else comp / 2
        a[n + i, i] = 1.0 / c_i
        if i + 1 < n:
            a[n + i, i + 1] = -1.0 / c_i
    big = np.zeros((2 * n + 1, 2 * n + 1))
    big[:2 * n, :2 * n] = a * h
    big[:2 * n, 2 * n] = b * h
    phi = scipy.linalg.expm(big)
    x = np.zeros(2 * n + 1)
    x[-1] = 1e5  # the step
    out = np.empty(n_steps)
    for k in range(n_steps):
        x = phi @ x
        out[k] = x[2 * n - 1] - 1e5
    return out


def test_steady_friction_line_against_a_segmented_line():
    """The TLM line with the steady laminar resistance only (``frequency_factor=0``) against
    120 lumped sections of the same hose, over the first 100 ms (16 periods), both seen
    through a 1 ms moving mean (the ladder's own ringing at its section frequency is not the
    hose's): the closed-end response to a 1 bar step agrees within 2 % of the step (RMS),
    its frequency within 1 % and its decay within 8 % (the ladder converges slowly: 7.44,
    7.66 1/s with 60, 120 sections; the telegraph line's rate is 8.11)."""
    h = 2e-5
    n_steps = round(0.1 / h)
    mean = np.ones(50) / 50
    ref = np.convolve(_ladder_step(120, h, n_steps), mean, "same")
    tlm_y = np.convolve(_blocked_line_step(_hose(h, frequency_factor=0.0), h, 0.1), mean,
                        "same")
    rms = float(np.sqrt(np.mean((tlm_y - ref) ** 2)))
    assert rms < 0.02 * 1e5, rms
    s_ref, w_ref = _decay(ref, h, 0.005, 0.095)
    s_tlm, w_tlm = _decay(tlm_y, h, 0.005, 0.095)
    assert w_tlm == pytest.approx(w_ref, rel=0.01)
    assert s_tlm == pytest.approx(s_ref, rel=0.08)


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_a_lossy_line_never_makes_energy(h):
    """Random flows forced into both ends: the energy the ends put into the line,
    sum h e (-f), is never negative (it starts at rest at 0 Pa), for the lossless line (only
    round-off, the energy in transit) and the lossy one, which keeps less."""
    rng = np.random.default_rng(3)
    n = 4000
    qa, qb = rng.normal(0.0, 1e-3, n), rng.normal(0.0, 1e-3, n)
    stored = {}
    for name, line in (("lossless", tlm.hose("l", LENGTH, BORE, RHO, BE, h)),
                       ("lossy", _hose(h, resistance_factor=3.0))):
        out = simulate(line, n, flow_source(lambda k: qa[k]), flow_source(lambda k: qb[k]))
        work = np.cumsum(h * (out["ea"] * -out["fa"] + out["eb"] * -out["fb"]))
        scale = np.max(np.abs(work))
        assert work.min() >= -1e-9 * scale, name
        # what is left in the line: its waves in transit, at most the work done
        stored[name] = work[-1]
    assert stored["lossy"] > 0.0
    assert stored["lossless"] > 0.0


def test_the_effect_sets_the_hoses_and_names_what_it_does():
    cfg = load_config(CONFIG_DIR / "thesis_ident.yaml", ["line_friction.enabled=true",
                                                          "line_friction.resistance_factor=2"])
    rig = build_rig(cfg)
    nu = rig.fluid.kinematic_viscosity
    for con in rig.connections:
        entry = next(e for e in cfg.raw["lines"] if f"{con.a[0]}.{con.a[1]}" == e["from"])
        r = 2 * 128 * rig.fluid.density * nu * entry["length"] / (math.pi * 0.012 ** 4)
        assert con.line.resistance == pytest.approx(r, rel=1e-9)
        assert con.line.zc - con.line.zs == pytest.approx(r, rel=1e-9)
        assert "R = " in con.line.summary()
    plain = build_rig(load_config(CONFIG_DIR / "thesis_ident.yaml"))
    assert all(c.line.resistance == 0.0 and c.line.zs == c.line.zc for c in plain.connections)
    with pytest.raises(ConfigError, match="resistance_factor"):
        build_rig(load_config(CONFIG_DIR / "thesis_ident.yaml",
                              ["line_friction.enabled=true",
                               "line_friction.resistance_factor=50"]))
