"""The independent truth generator (tests/truthgen) holds to physics, and to the model where
both should agree.

Conservation (integrated flows against the oil held), the steady extension speed Q/A, the
steady pressure levels against the project's own model with nothing hidden, the MOC line's
laminar pressure drop ``128 mu L Q / (pi d^4)`` and its decaying water hammer, every hidden
effect moving the output the way its physics says, and the logger export read back by the
project's reader.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from conftest import CONFIG_DIR, REPO

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen (numba caches)
    sys.path.insert(0, str(REPO))

from tests.truthgen import initial_state, lumped, make, pinet, simulate
from tests.truthgen import parts as P
from tests.truthgen.moc import single_line
from tests.truthgen.rigspec import load_rig, si

IDENT = CONFIG_DIR / "thesis_ident.yaml"
BAR = 1e5


@pytest.fixture(scope="module")
def spec():
    return load_rig(IDENT)


@pytest.fixture(scope="module")
def base(spec):
    return simulate("lumped", {}, spec=spec)


def at(trace, t: float, slot: int) -> float:
    return float(np.interp(t, trace.t, trace.y[:, slot]))


def test_unit_parser_reads_the_config_forms():
    assert si("200 bar gauge") == pytest.approx(200e5 + 101325.0)
    assert si("1440 rpm") == pytest.approx(1440 * 2 * math.pi / 60)
    assert si("12 mm") == pytest.approx(0.012)
    assert si("38 °C") == pytest.approx(311.15)
    assert si("900 MPa") == 900e6
    with pytest.raises(ValueError, match="unknown unit"):
        si("3 furlong", "x")


def test_lumped_conserves_the_oil(spec):
    # leaks, pump slip, relief and tank flows all active; content from the pressures
    hidden = {"internal_leakage": {"coefficient": 4e-12}, "external_leakage":
              {"coefficient_a": 3e-12, "coefficient_b": 2e-12},
              "pump_volumetric_efficiency": {"efficiency_at_rated": 0.85},
              "entrained_air": {"air_fraction": 0.02}}
    tr = simulate("lumped", hidden, spec=spec)
    k = tr.k
    m0 = lumped.content(tr.y[0], k)
    pumped = tr.y[-1, P.Y_MPUMP]
    assert pumped > 3e-3  # about 4 L through the run
    for i in np.linspace(0, tr.t.size - 1, 9).astype(int)[1:]:
        y = tr.y[i]
        stored = lumped.content(y, k) - m0
        through = y[P.Y_MPUMP] - y[P.Y_MRELIEF] - y[P.Y_MSLIP] - y[P.Y_MTANK] - y[P.Y_MEXT]
        assert stored == pytest.approx(through, abs=1e-9 * pumped), tr.t[i]
    assert tr.y[-1, P.Y_MEXT] > 0.0 and tr.y[-1, P.Y_MRELIEF] > 0.0


def test_steady_extension_speed_is_pump_flow_over_area(spec, base):
    q = spec.pump_flow
    v = at(base, 3.0, P.Y_V)
    assert v == pytest.approx(q / spec.area_a, rel=0.01)
    moc = simulate("moc", {}, spec=spec, duration=4.0)
    assert at(moc, 3.0, P.Y_V) == pytest.approx(q / spec.area_a, rel=0.01)
    # mass through the MOC hoses in steady motion: what the pump sends is what fills A, what
    # reaches the tank is what leaves B
    for tr in (base, moc):
        dx = at(tr, 4.0, P.Y_X) - at(tr, 2.0, P.Y_X)
        pumped = at(tr, 4.0, P.Y_MPUMP) - at(tr, 2.0, P.Y_MPUMP)
        drained = at(tr, 4.0, P.Y_MTANK) - at(tr, 2.0, P.Y_MTANK)
        assert pumped == pytest.approx(spec.area_a * dx, rel=3e-3), tr.truth
        assert drained == pytest.approx(spec.area_b * dx, rel=3e-3), tr.truth


@pytest.fixture(scope="module")
def model_run():
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    res = run(load_config(IDENT))
    return res


def _model_at(res, t: float, key: str) -> float:
    return float(np.interp(t, res.t, res.signals[key]))


@pytest.mark.parametrize("truth", ["lumped", "moc-nofriction"])
def test_steady_levels_agree_with_the_model(truth, spec, base, model_run):
    tr = base if truth == "lumped" else simulate(truth, {}, spec=spec)
    # extension (3 s), hold against the relief (5.2 s), retraction (7 s)
    for t in (3.0, 5.2, 7.0):
        for slot, key in ((P.Y_PA, "cylinder.p_a"), (P.Y_PB, "cylinder.p_b")):
            mine = at(tr, t, slot) - P.P_ATM
            theirs = _model_at(model_run, t, key) - P.P_ATM
            if abs(theirs) > 1.0 * BAR:
                assert mine == pytest.approx(theirs, rel=0.02), (truth, t, key)
            else:  # the B side at the end stop: near zero in both
                assert abs(mine - theirs) < 1.0 * BAR, (truth, t, key)
        v_model = _model_at(model_run, t, "cylinder.v")
        assert at(tr, t, P.Y_V) == pytest.approx(v_model, rel=0.02, abs=1e-4), (truth, t)


def test_moc_line_laminar_steady_drop():
    length, bore, rho, nu, be = 1.5, 0.012, 853.0, 7.4e-5, 9e8
    dt = 1e-4
    q = 4e-4
    n = int(1.5 / dt)
    ramp = np.minimum(np.arange(n) * dt / 0.05, 1.0) * q
    p_end, q_start = single_line(length, bore, rho, nu, be, 50 * BAR, ramp, dt)
    expected = 128 * rho * nu * length * q / (math.pi * bore**4)
    assert expected == pytest.approx(0.744 * BAR, rel=0.01)  # ~0.74 bar for this hose
    last = slice(-int(0.1 / dt), None)  # ~17 periods of the line's ringing
    assert 50 * BAR - np.mean(p_end[last]) == pytest.approx(expected, rel=0.01)
    assert np.mean(q_start[last]) == pytest.approx(q, rel=1e-3)
    off, _ = single_line(length, bore, rho, nu, be, 50 * BAR, ramp, dt, friction=False)
    assert abs(50 * BAR - np.mean(off[last])) < 0.02 * expected


def test_moc_water_hammer_decays_faster_with_unsteady_friction():
    length, bore, rho, nu, be = 1.5, 0.012, 853.0, 7.4e-5, 9e8
    dt = 2e-5
    q0 = 4e-4
    n = int(0.3 / dt)
    closed = np.zeros(n)  # the valve at the end shuts at t = 0

    def swing(p: np.ndarray, t0: float, t1: float) -> float:
        seg = p[int(t0 / dt): int(t1 / dt)]
        return float(seg.max() - seg.min())

    a = math.sqrt(be / rho)
    joukowsky = rho * a * q0 / (math.pi * bore**2 / 4)
    period = 4 * length / a
    amp = {}
    for name, kw in {"none": {"friction": False}, "steady": {"unsteady": False},
                     "unsteady": {}}.items():
        p, _ = single_line(length, bore, rho, nu, be, 60 * BAR, closed, dt, q_init=q0, **kw)
        first = swing(p, 0.0, 2 * period)
        assert first == pytest.approx(2 * joukowsky, rel=0.08), name
        amp[name] = swing(p, 0.25, 0.25 + 2 * period) / first
    assert amp["none"] > 0.9  # lossless: it rings on
    assert amp["steady"] < 0.8 * amp["none"]
    assert amp["unsteady"] < 0.8 * amp["steady"]  # Zielke: faster than steady friction


# -- hidden effects move the output the way their physics says ---------------------------
def _p1(tr, t):  # the P1 transducer's state, gauge
    slot = P.Y_S3 if tr.k[P.K_TAU_LAG] > 0 else P.Y_S1
    return at(tr, t, slot)


def _first_time(tr, slot, level):
    idx = np.flatnonzero(tr.y[:, slot] > level)
    return float(tr.t[idx[0]]) if idx.size else math.inf


CHECKS = {
    # effect: (hidden values, check(base, trace) -> bool)
    "internal_leakage": ({"coefficient": 5e-12},
                         lambda b, h: at(h, 5.2, P.Y_PA) < at(b, 5.2, P.Y_PA) - 0.5 * BAR),
    "external_leakage": ({"coefficient_a": 5e-12},
                         lambda b, h: at(h, 5.2, P.Y_PA) < at(b, 5.2, P.Y_PA) - 0.5 * BAR),
    "coulomb_friction": ({"coulomb_force": 900.0, "static_force": 1000.0},
                         lambda b, h: at(h, 3, P.Y_PA) > at(b, 3, P.Y_PA) + 0.8 * BAR),
    "viscous_friction": ({"coefficient": 8000.0},
                         lambda b, h: at(h, 3, P.Y_PA) > at(b, 3, P.Y_PA) + 1.2 * BAR),
    "stribeck_friction": ({"coulomb_force": 300.0},
                          lambda b, h: at(h, 3, P.Y_PA) > at(b, 3, P.Y_PA) + 0.5 * BAR),
    "lugre_friction": ({}, lambda b, h: at(h, 3, P.Y_PA) > at(b, 3, P.Y_PA) + 0.5 * BAR),
    "seal_pressure_friction": ({}, lambda b, h: at(h, 7, P.Y_PB) > at(b, 7, P.Y_PB) + 0.2 * BAR),
    "pump_volumetric_efficiency": ({"efficiency_at_rated": 0.8},
                                   lambda b, h: at(h, 4, P.Y_X) < at(b, 4, P.Y_X) - 1e-3),
    # a slow spool: more pressure drop while it opens; a slower meter-out retraction
    "valve_time_constant": ({"time_constant": 0.05},
                            lambda b, h: at(h, 1.03, P.Y_PP) > at(b, 1.03, P.Y_PP) + 2 * BAR
                            and at(h, 6, P.Y_X) > at(b, 6, P.Y_X) + 3e-3),
    "valve_dead_time": ({"dead_time": 0.08},
                        lambda b, h: at(h, 1.1, P.Y_X) < at(b, 1.1, P.Y_X) - 3e-3
                        and at(h, 6, P.Y_X) > at(b, 6, P.Y_X) + 5e-3),
    "valve_overlap": ({"overlap": 3.0},
                      lambda b, h: at(h, 3, P.Y_PP) > at(b, 3, P.Y_PP) + 2 * BAR),
    "entrained_air": ({"air_fraction": 0.03},
                      lambda b, h: _first_time(h, P.Y_PA, 100 * BAR)
                      > _first_time(b, P.Y_PA, 100 * BAR) + 2e-3),
    "telescopic_coupling": ({}, lambda b, h: at(h, 4.5, P.Y_X) < at(b, 4.5, P.Y_X) - 0.02
                            and at(h, 2, P.Y_PA) > at(b, 2, P.Y_PA) + 10 * BAR),
    "end_cushion": ({"damping": 3e5},
                    lambda b, h: _first_time(h, P.Y_X, 0.3995) > _first_time(b, P.Y_X, 0.3995)
                    + 5e-3),
    "sensor_lag": ({"time_constant": 0.03},
                   lambda b, h: _p1(h, 1.02) < _p1(b, 1.02) - 0.3 * BAR),
    "friction_band": ({"force": 1500.0, "start": 0.15, "end": 0.22},
                      lambda b, h: at(h, 2.7, P.Y_PA) > at(b, 2.7, P.Y_PA) + 2.5 * BAR
                      and abs(at(h, 3.5, P.Y_PA) - at(b, 3.5, P.Y_PA)) < 0.05 * BAR),
    "threshold_leak": ({"coefficient": 2e-11, "threshold": 60e5},
                       lambda b, h: at(h, 5.2, P.Y_PA) < at(b, 5.2, P.Y_PA) - 0.5 * BAR
                       and abs(at(h, 3, P.Y_PA) - at(b, 3, P.Y_PA)) < 0.05 * BAR),
    "position_load": ({"rate": 4e4, "start": 0.1},
                      lambda b, h: at(h, 3.5, P.Y_PA) - at(b, 3.5, P.Y_PA)
                      > at(h, 2.5, P.Y_PA) - at(b, 2.5, P.Y_PA) + 3 * BAR),
}


#: how long each check needs to run [s] (the checks' latest time, plus a little)
DURATION = {"internal_leakage": 5.3, "external_leakage": 5.3, "coulomb_friction": 3.1,
            "viscous_friction": 3.1, "stribeck_friction": 3.1, "lugre_friction": 3.1,
            "seal_pressure_friction": 7.1, "pump_volumetric_efficiency": 4.1,
            "valve_time_constant": 6.1, "valve_dead_time": 6.1, "valve_overlap": 3.1,
            "entrained_air": 5.0, "telescopic_coupling": 4.6, "end_cushion": 5.0,
            "sensor_lag": 1.1, "friction_band": 3.6, "threshold_leak": 5.3,
            "position_load": 3.6}


@pytest.mark.parametrize("effect", sorted(CHECKS))
def test_hidden_effect_moves_the_output_as_its_physics_says(effect, spec, base):
    values, check = CHECKS[effect]
    tr = simulate("lumped", {effect: values}, spec=spec, duration=DURATION[effect])
    assert check(base, tr), effect


def test_export_reads_back_through_the_projects_reader(tmp_path):
    from hydraulic_sim_pkg.analysis.measurement import from_hydac

    ds = make("lumped", {"sensor_offset": {"offset": 1.5e5},
                         "sensor_gain": {"gain_error": -0.04}}, seed=4, analog_command=True)
    paths = ds.write(tmp_path)
    run = from_hydac(paths["export"], paths["map"])
    assert set(run.signals) == {"cylinder/port_a", "cylinder/port_b", "cylinder/position",
                                "valve/command"}
    assert "SYNTHETIC" in open(paths["export"], encoding="utf-8").read(600)
    off = ds.recording.offset
    assert abs(off - round(off, 3)) > 1e-5  # off the 1 ms grid
    pa = run.signals["cylinder/port_a"]
    assert pa.rate == pytest.approx(1e4)
    # at rest: the offset; in the hold: gain and offset on the relief pressure
    rest = pa.values[(pa.t > 0.2) & (pa.t < 0.7)] - P.P_ATM
    assert np.mean(rest) == pytest.approx(1.5e5, abs=0.03e5)
    hold = pa.values[(pa.t > 5.0 - off) & (pa.t < 5.25 - off)] - P.P_ATM
    truth_hold = at(ds.trace, 5.1, P.Y_PA) - P.P_ATM
    assert np.mean(hold) == pytest.approx(0.96 * truth_hold + 1.5e5, abs=0.1e5)
    u = run.signals["valve/command"].values
    t_u = run.signals["valve/command"].t
    ext = u[(t_u > 2.0 - off) & (t_u < 4.0 - off)]
    assert np.median(ext) == pytest.approx(10.005, abs=0.003)  # over the 10 V range
    assert 1e-3 < np.std(u[:2000]) < 4e-3  # a noisy analogue channel


def test_pi_form_runs_and_agrees_with_the_other_forms(spec, base):
    # the third form (hoses as R-L-C pi-segments, Murnaghan oil, second-order spool, pump
    # ripple, poppet relief, BDF2): the same steady levels as the lumped form where the
    # hoses' laminar drop (~1 bar at 33 L/min, which the lumped form lacks) is small beside
    # them, and the same extension and retraction speeds
    tr = simulate("pi", {}, spec=spec)
    assert tr.extra["unconverged_steps"] == 0
    for t in (3.0, 5.2, 7.0):
        for slot in (P.Y_PA, P.Y_PB):
            mine, theirs = at(tr, t, slot) - P.P_ATM, at(base, t, slot) - P.P_ATM
            if abs(theirs) > 50 * BAR:
                assert mine == pytest.approx(theirs, rel=0.02), (t, slot)
            else:  # extension (2-3 bar) and the B side at the end stop
                assert abs(mine - theirs) < 1.5 * BAR, (t, slot)
        assert at(tr, t, P.Y_V) == pytest.approx(at(base, t, P.Y_V), rel=0.02, abs=1e-4), t

    def reach(trace, x):
        return trace.t[np.argmax(trace.y[:, P.Y_X] >= x)]

    full = 0.999 * spec.stroke
    assert reach(tr, full) - reach(tr, 0.01) == pytest.approx(
        reach(base, full) - reach(base, 0.01), rel=0.005)
    # the nine-piston ripple: the supply's pressure at the relief swings at 2 z n (432 Hz)
    hold = (tr.t > 5.0) & (tr.t < 5.2)
    pp = tr.y[hold, P.Y_PP]
    spectrum = np.abs(np.fft.rfft(pp - pp.mean()))
    freq = np.fft.rfftfreq(pp.size, tr.dt)
    assert freq[np.argmax(spectrum)] == pytest.approx(2 * 9 * spec.pump_speed / (2 * math.pi),
                                                      rel=0.02)


def test_pi_form_conserves_the_oil(spec):
    # as the lumped form's: the oil held in the hose nodes and chambers against the flows
    # integrated through the pump, relief, slip, tank and leaks, through the extension and the
    # hold (the valve's switchings at 5.3 and 5.7 s cavitate the hoses' valve ends, where the
    # vapour floor adds up to ~6e-5 of the pumped volume)
    hidden = {"internal_leakage": {"coefficient": 4e-12}, "external_leakage":
              {"coefficient_a": 3e-12, "coefficient_b": 2e-12},
              "pump_volumetric_efficiency": {"efficiency_at_rated": 0.85},
              "entrained_air": {"air_fraction": 0.02}}
    from tests.truthgen.hidden import parameter_vector

    k = parameter_vector(spec, hidden)
    dt = 5e-5
    out, extra = pinet.run_pi(spec, initial_state(spec, k), k, np.asarray(spec.command_times),
                              np.asarray(spec.command_values), dt, round(5.25 / dt),
                              full=True)
    e = extra["coefficients"]
    m0 = pinet.content(out[0], k, e)
    pumped = out[-1, P.Y_MPUMP]
    assert pumped > 2e-3
    for i in np.linspace(0, out.shape[0] - 1, 8).astype(int)[1:]:
        y = out[i]
        stored = pinet.content(y, k, e) - m0
        through = y[P.Y_MPUMP] - y[P.Y_MRELIEF] - y[P.Y_MSLIP] - y[P.Y_MTANK] - y[P.Y_MEXT]
        assert stored == pytest.approx(through, abs=1e-6 * pumped), i * dt
    assert out[-1, P.Y_MEXT] > 0.0 and out[-1, P.Y_MRELIEF] > 0.0


def test_each_hidden_effect_of_a_case_has_its_own_draw():
    # the bench drew every effect of a case from the case's one stream: the hidden Stribeck
    # and LuGre laws of a seed had the same F_c and F_s (seed 6: 350 / 1316 N both), so
    # any rule gave both the same answer; each effect now has its own stream of the seed
    from hydraulic_sim_pkg.analysis.identify import effect_rng

    from tests.truthgen.hidden import draw

    for seed in (108, 613, 714, 815):  # bench_identify's run seeds (seed * 101 + 7)
        s = draw("stribeck_friction", effect_rng(seed, "stribeck_friction"))
        g = draw("lugre_friction", effect_rng(seed, "lugre_friction"))
        assert s["coulomb_force"] != g["coulomb_force"]
        assert s["static_force"] != g["static_force"]
        # the same stream whatever else the case hides (a pair draws each as a single)
        assert draw("stribeck_friction", effect_rng(seed, "stribeck_friction")) == s
