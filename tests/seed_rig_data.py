"""Measurements of the seed 003 and 004 rigs for the diagnosis tests and the bench
(tests/test_seed_diagnose.py, bringup_scripts/bench_seed_diagnose.py).

The data are made by the model itself (``sim.runner.run`` with a hidden effect enabled),
then put through what the rigs measure: seed 003's drawstring encoders (0.002 in counts,
half a count of jitter) and a chamber pressure transducer (200 Pa of noise) on the master,
seed 004's supply pressure transducer (0.2 bar of noise) and the logged valve command.
They test that the seed rigs join the effect library, the candidate selection and the
search, not the model's form. For seed 003, :func:`master_slave_independent` makes the
same measurement from code that shares nothing with the model (a rigid water column); for
seed 004 there is no such generator yet (the thesis rig's is tests/truthgen).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from hydraulic_sim_pkg.analysis.compare import CompareOptions
from hydraulic_sim_pkg.analysis.diagnose import DiagnoseOptions
from hydraulic_sim_pkg.analysis.measurement import MeasuredRun, Series
from hydraulic_sim_pkg.sim.config import RigConfig, load_config
from hydraulic_sim_pkg.sim.runner import Result

P_ATM = 101325.0  # Pa

CONFIGS = Path(__file__).resolve().parents[1] / "hydraulic_sim_pkg" / "config"

# -- seed 003: master_slave.yaml ---------------------------------------------------------------
#: the master mass is let go at 0.15 s (the seed's runs start at rest, and compare takes its
#: noise floors from the quiet start); the record ends before the master reaches its bottom
#: stop (the actuation, over which the seed takes its efficiency; the stop's impact is a
#: transient that compare's phases do not yet mark on a ram cylinder)
MS_SETS = ["duration=0.45", "master.release_time=0.15"]
MS_END = 0.315  # s
#: the config's rig signals (its ``measured_signals``, as the command line reads them)
MS_SIGNALS = dict(load_config(CONFIGS / "master_slave.yaml").get("measured_signals"))
ENCODER_COUNT = 0.002 * 0.0254  # m, seed 003: 2048 CPR on a 1.39 in pulley
MS_COMPARE = CompareOptions(model_signals=MS_SIGNALS, check_step=False, skip_start=0.0)
#: small search settings (CI): 0.17 s of motion in 20 ms blocks
MS_OPTIONS = DiagnoseOptions(scan=7, local_scan=3, refine=3, steps=2, polish=3,
                             polish_rounds=1, max_nfev=6, simplex=0, lhs=4, block=0.02,
                             event_window=0.03, second=2, max_effects=2, bootstrap=500)


def master_slave_config() -> RigConfig:
    return load_config(CONFIGS / "master_slave.yaml", MS_SETS)


def master_slave_measurement(res: Result, seed: int = 3) -> MeasuredRun:
    rng = np.random.default_rng(seed)
    t = res.t[1:]
    keep = t < MS_END

    def encoder(x: np.ndarray) -> np.ndarray:
        return np.round(x / ENCODER_COUNT + rng.normal(0.0, 0.5, x.size)) * ENCODER_COUNT

    return MeasuredRun("synthetic: master_slave.yaml through encoders and a transducer", {
        "master/port_a": Series(t[keep], res["master.p"][1:][keep]
                                + rng.normal(0.0, 200.0, keep.sum()), "Pa"),
        "master/position": Series(t[keep], encoder(res["master.x"][1:][keep]), "m"),
        "slave/position": Series(t[keep], encoder(res["slave.x"][1:][keep]), "m")})


# -- seed 004: hil_testbed.yaml ----------------------------------------------------------------
#: the valve opens at 0.2 s and the supply set point steps to 15 MPa at 0.5 s; 1.2 s of it
HIL_SETS = ["valve_command.times=[0.2]", "valve_command.values=[4.0]", "duration=1.2"]
HIL_COMPARE = CompareOptions(model_signals=dict(load_config(
    CONFIGS / "hil_testbed.yaml").get("measured_signals")), check_step=False)
#: the candidates on the supply side (the pump's dynamics and the valve's timing), for CI;
#: the rig's full list adds the emulated cylinder's friction laws, the valve's overlap, the
#: hoses and the fluid (the bench)
HIL_SUPPLY_SIDE = ("pump_dead_time", "pump_displacement_dynamics", "valve_time_constant",
                   "valve_dead_time")
HIL_OPTIONS = DiagnoseOptions(scan=5, local_scan=3, refine=2, steps=2, polish=3,
                              polish_rounds=1, max_nfev=6, simplex=0, lhs=3, block=0.25,
                              event_window=0.1, second=2, max_effects=2, bootstrap=500,
                              candidates=HIL_SUPPLY_SIDE)


def hil_config() -> RigConfig:
    return load_config(CONFIGS / "hil_testbed.yaml", HIL_SETS)


def hil_measurement(res: Result, seed: int = 1) -> MeasuredRun:
    rng = np.random.default_rng(seed)
    t = res.t[1:]
    return MeasuredRun("synthetic: hil_testbed.yaml, supply pressure and valve command", {
        "supply/pressure": Series(t, res["supply_pump.p"][1:] + rng.normal(0, 2e4, t.size),
                                  "Pa"),
        "valve/command": Series(t, res["valve_command.u"][:-1], "V")})


# -- seed 003 from an independent generator ----------------------------------------------------
def _inch(value) -> float:
    """A length of the rig YAML in m: a number (m) or a string in inches ("0.700 in")."""
    if isinstance(value, str):
        number, unit = value.split()
        if unit != "in":
            raise ValueError(f"unexpected unit in {value!r}")
        return float(number) * 0.0254
    return float(value)


def churchill_friction(re: float) -> float:
    """Darcy friction factor of a smooth pipe over all regimes (Churchill, 1977)."""
    re = max(re, 1e-9)
    a = (2.457 * math.log(1.0 / (7.0 / re) ** 0.9)) ** 16
    b = (37530.0 / re) ** 16
    return 8.0 * ((8.0 / re) ** 12 + (a + b) ** -1.5) ** (1.0 / 12.0)


def master_slave_independent(master_seal: float = 0.0, release: float = 0.15,
                             end: float = MS_END, rate: float = 1e4, seed: int = 3
                             ) -> MeasuredRun:
    """Seed 003's rig made by code that shares nothing with the model: the water column
    rigid (incompressible, equal bores: the slave rises as the master falls), one degree of
    freedom from the release on,

        a (m1 + m2 + rho L A^2 / A_t) = A dp_tube(Q) - (m1 - m2) g + f_1 - f_2,
        Q = -A v,  dp_tube = (f_Churchill(Re) L / d + K) rho u |u| / 2,

    the seal frictions f_i = -F_i tanh(v_i / 1 mm/s) (the config's diaphragm force on each,
    plus ``master_seal`` on the master), the master's chamber pressure from its own force
    balance p_1 = p_atm + (m1 (a + g) - f_1) / A (while the latch holds the master, the
    loop carries the slave's weight: p_atm + m2 g / A); then the encoders and the transducer of
    :func:`master_slave_measurement`. The model differs: TLM lines with the water's
    compressibility and a 1 mL dead volume, Blasius/Poiseuille in the tube, Karnopp
    stiction, bumper stops (not reached here)."""
    from scipy.integrate import solve_ivp

    raw = yaml.safe_load((CONFIGS / "master_slave.yaml").read_text())
    comps, fluid = raw["components"], raw["fluid"]
    m, s, tube = comps["master"], comps["slave"], comps["tube"]
    area = math.pi * _inch(m["bore"]) ** 2 / 4.0
    length, bore = _inch(tube["length"]), _inch(tube["bore"])
    a_t = math.pi * bore ** 2 / 4.0
    rho, nu = float(fluid["density"]), float(fluid["kinematic_viscosity"])
    m1 = float(m["load_mass"]) + float(m["moving_mass"])
    m2 = float(s["load_mass"]) + float(s["moving_mass"])
    f1, f2 = float(m["seal_force"]) + master_seal, float(s["seal_force"])
    x1_0, g = _inch(m["initial_position"]), 9.80665
    inertia = m1 + m2 + rho * length * area ** 2 / a_t

    def accel(v: float) -> float:
        u = -v * area / a_t  # tube velocity, master -> slave positive
        re = abs(u) * bore / nu
        dp = (churchill_friction(re) * length / bore + float(tube["minor_loss"])) * \
            0.5 * rho * u * abs(u)
        fr1, fr2 = -f1 * math.tanh(v / 1e-3), -f2 * math.tanh(-v / 1e-3)
        return (area * dp - (m1 - m2) * g + fr1 - fr2) / inertia

    sol = solve_ivp(lambda t, y: [y[1], accel(y[1])], (release, end), [x1_0, 0.0],
                    method="RK45", max_step=1e-4, rtol=1e-9, atol=1e-12, dense_output=True)
    t = np.arange(0.0, end, 1.0 / rate)
    moving = t >= release
    x1 = np.full(t.shape, x1_0)
    v1 = np.zeros(t.shape)
    x1[moving], v1[moving] = sol.sol(t[moving])
    a1 = np.array([accel(v) if k else 0.0 for v, k in zip(v1, moving, strict=True)])
    f1_t = -f1 * np.tanh(v1 / 1e-3)
    # latched, the closed loop carries the slave's weight (it rests on the water)
    p1 = np.where(moving, P_ATM + (m1 * (a1 + g) - f1_t) / area, P_ATM + m2 * g / area)
    x2 = float(_inch(s["initial_position"])) + (x1_0 - x1)
    rng = np.random.default_rng(seed)

    def encoder(x: np.ndarray) -> np.ndarray:
        return np.round(x / ENCODER_COUNT + rng.normal(0.0, 0.5, x.size)) * ENCODER_COUNT

    return MeasuredRun("synthetic: seed 003 rig, independent rigid-column generator", {
        "master/port_a": Series(t, p1 + rng.normal(0.0, 200.0, t.size), "Pa"),
        "master/position": Series(t, encoder(x1), "m"),
        "slave/position": Series(t, encoder(x2), "m")})
