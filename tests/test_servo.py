"""Seed 002 lever-feedback servo: final value, poles, step independence, the paper's claims."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.servo import (
    ServoParams,
    characteristics,
    final_position,
    params_from_config,
    report,
    settling_time,
    simulate,
    state_space,
)
from scipy import integrate


@pytest.fixture(scope="module")
def table_1() -> ServoParams:
    return ServoParams()


@pytest.fixture(scope="module")
def paper_report() -> dict:
    return report(ServoParams())


def test_config_loads_table_1(config_dir: Path) -> None:
    path = config_dir / "servo_lever.yaml"
    raw = yaml.safe_load(path.read_text())
    assert raw["name"] == "servo_lever" and raw["source"] == "seed 002"
    p = params_from_config(raw, source=str(path))
    assert p == dataclasses.replace(ServoParams(), duration=raw["duration"])
    assert p.bulk_modulus == 1.4e9 and p.flow_gain == 0.124 and p.total_volume == 0.00273


def test_negative_area_refused_with_file_and_key() -> None:
    raw = {"servo": {"area": -0.00268}}
    with pytest.raises(ConfigError) as err:
        params_from_config(raw, source="servo_lever.yaml")
    assert err.value.key == "servo.area"
    assert "servo_lever.yaml" in str(err.value) and "servo.area" in str(err.value)


def test_unknown_key_refused() -> None:
    with pytest.raises(ConfigError, match="unknown parameter"):
        params_from_config({"servo": {"omega": 3.0}}, source="x.yaml")


def test_final_value_is_lever_gain_minus_load_droop(table_1: ServoParams) -> None:
    # Steady state: v = 0 and dpL/dt = 0, so eq. (3) gives A pL = Ff and eq. (1)-(2) give
    # Kq x1 = (KL + Km) pL; with eq. (4), x1 = (b x - a y)/(a+b):
    #   y_final = (b/a) x_step - (a+b)/(a Kq) (KL + Km) Ff / A
    p = table_1
    kc = p.flow_pressure_coefficient + p.leakage_coefficient
    droop = (p.lever_a + p.lever_b) / (p.lever_a * p.flow_gain) * kc * p.friction_force / p.area
    expected = p.lever_b / p.lever_a * p.x_step - droop
    assert droop == pytest.approx(6.38e-5, rel=1e-3)
    assert final_position(p) == pytest.approx(expected, rel=1e-12)
    res = simulate(p)
    assert res["y"][-1] == pytest.approx(expected, rel=1e-6)
    assert res["pL"][-1] == pytest.approx(p.friction_force / p.area, rel=1e-5)
    assert abs(res["v"][-1]) < 1e-9
    # unequal arms: the static gain is b/a, not 1
    q = dataclasses.replace(p, lever_a=0.4, lever_b=0.6, friction_force=0.0)
    assert simulate(q)["y"][-1] == pytest.approx(1.5 * q.x_step, rel=1e-6)


def test_outputs_satisfy_the_equations(table_1: ServoParams) -> None:
    p = table_1
    res = simulate(p)
    t, y, v, pl, q, x1 = (res[k] for k in ("t", "y", "v", "pL", "Q", "x1"))
    ab = p.lever_a + p.lever_b
    np.testing.assert_allclose(x1, p.lever_b / ab * p.x_step - p.lever_a / ab * y, atol=1e-15)
    np.testing.assert_allclose(q, p.flow_gain * x1 - p.flow_pressure_coefficient * pl,
                               atol=1e-15)
    # eq. (2), with dpL/dt by finite differences, away from the step at t = 0
    dpl = np.gradient(pl, t)
    rhs = p.area * v + p.capacitance * dpl + p.leakage_coefficient * pl
    sl = slice(10, -10)
    assert np.max(np.abs(q[sl] - rhs[sl])) < 1e-3 * np.max(np.abs(q))


def test_characteristics_match_state_matrix_eigenvalues(table_1: ServoParams) -> None:
    ch = characteristics(table_1)
    eig = np.linalg.eigvals(state_space(table_1)[0])
    pair = eig[np.argmax(eig.imag)]
    real = eig[np.abs(eig.imag) < 1e-9].real
    assert ch["omega_n"] == pytest.approx(abs(pair), rel=1e-9)
    assert ch["zeta"] == pytest.approx(-pair.real / abs(pair), rel=1e-9)
    assert ch["real_pole"] == pytest.approx(real[0], rel=1e-9)
    np.testing.assert_allclose(sorted(np.abs(ch["poles"])), sorted(np.abs(eig)), rtol=1e-9)
    # the paper's omega_n = 26.9 and xi = 1.05 are not what these equations give
    assert ch["omega_n"] == pytest.approx(60.3, abs=0.1)
    assert ch["zeta"] == pytest.approx(0.272, abs=1e-3)
    assert ch["real_pole"] == pytest.approx(-23.4, abs=0.1)
    assert abs(ch["omega_n"] - ch["paper_omega_n"]) > 20.0


def test_settling_time_independent_of_step_and_integrator(table_1: ServoParams) -> None:
    p = table_1
    res = simulate(p)
    ts = settling_time(res["t"], res["y"])
    half = simulate(dataclasses.replace(p, time_step=p.time_step / 2))
    assert abs(settling_time(half["t"], half["y"]) - ts) < 0.01 * ts
    # an independent integrator of the same state space (RK45, tight tolerances)
    a_mat, b_mat, _, _ = state_space(p)
    u = np.array([p.x_step, p.friction_force])
    sol = integrate.solve_ivp(lambda _t, s: a_mat @ s + b_mat @ u, (0.0, p.duration),
                              np.zeros(3), t_eval=res["t"], rtol=1e-10,
                              atol=[1e-13, 1e-12, 1e-3])
    assert abs(settling_time(sol.t, sol.y[0]) - ts) < 0.01 * ts


def test_settling_time_on_a_known_first_order_response() -> None:
    t = np.linspace(0.0, 2.0, 2001)
    y = 1.0 - np.exp(-t / 0.1)
    # |y - 1| = 0.02 at t = 0.1 ln 50 (final value taken as 1: the last sample is 1 - 2e-9)
    assert settling_time(t, y) == pytest.approx(0.1 * np.log(50.0), abs=1e-5)


def test_table_1_settles_well_before_the_paper_says(paper_report: dict) -> None:
    cases = paper_report["cases"]
    base = cases["table_1"]
    # seed 002 claims 0.45 s; eq. (1)-(4) with Table I give about 0.17 s
    assert base["settling_time"] < 0.45
    assert base["settling_time"] == pytest.approx(0.166, abs=0.002)
    assert base["settling_time_coulomb"] < 0.45
    # nearly first order: the paper's "obvious oscillation" is < 1 % overshoot here
    assert 0.0 < base["overshoot"] < 0.01
    for row in cases.values():
        assert row["settling_time"] < row["paper_settling_time"]


def test_direction_of_parameter_changes(paper_report: dict) -> None:
    cases = paper_report["cases"]
    base = cases["table_1"]["settling_time"]
    # Smaller V0: the hydraulic capacitance V0/(2 beta) falls, the pair moves to a higher
    # omega_n and zeta (71.9 rad/s, 0.34) and the real pole stays near Kv: faster, as the
    # paper says (though 0.159 s, not 0.32 s).
    assert cases["v0_0.00191"]["settling_time"] < base
    assert cases["v0_0.00191"]["zeta"] > cases["table_1"]["zeta"]
    # Smaller Kq: the loop gain Kv = Kq a/((a+b) A) falls from 23.1 to 19.7 1/s and the real
    # pole with it (-23.4 -> -19.6 1/s), so the response is slower, opposite to the paper's
    # "significantly reduced" 0.36 s. Same sign with Ff as Coulomb friction.
    assert cases["kq_0.1054"]["settling_time"] > base
    assert cases["kq_0.1054"]["real_pole"] > cases["table_1"]["real_pole"]
    assert (cases["kq_0.1054"]["settling_time_coulomb"]
            > cases["table_1"]["settling_time_coulomb"])
    assert "slower" in paper_report["text"] and "0.45" in paper_report["text"]


def test_coulomb_friction_vanishes_at_rest(table_1: ServoParams) -> None:
    res = simulate(table_1, "coulomb")
    assert res["y"][-1] == pytest.approx(final_position(table_1, "coulomb"), rel=1e-4)
    with pytest.raises(ValueError):
        simulate(table_1, "stiction")  # type: ignore[arg-type]
