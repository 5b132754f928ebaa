"""The proposed term: an effect the library lacks, hidden in independent data, is named by
the sparse regression of the residual force/flow, and the model with the generated plug-in
falls to within 2x of the no-effect mismatch (bench_propose.py --propose: all three hidden
effects, several seeds). Also: the Savitzky-Golay derivative against an analytic one, and
the generated plug-in file as a user would load it."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from conftest import REPO

if str(REPO) not in sys.path:  # the generator is imported as tests.truthgen (numba caches)
    sys.path.insert(0, str(REPO))

from hydraulic_sim_pkg.analysis.propose import ProposeOptions, Term, propose, write_plugin
from hydraulic_sim_pkg.analysis.residual import savgol, savgol_coeffs
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.effects import registry
from hydraulic_sim_pkg.physics.layout import pack, param_layout
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

from tests.propose_helpers import IDENT, baseline, dataset


@pytest.fixture(autouse=True)
def _registry_as_it_was():
    """Effects registered by a test (load_file) do not outlive it."""
    with registry.scope():
        yield


def test_savitzky_golay_differentiates_a_cubic_exactly_and_states_its_noise_gain():
    dt = 1e-3
    t = np.arange(0.0, 1.0, dt)
    y = 2.0 + 3.0 * t - 4.0 * t ** 2 + 5.0 * t ** 3
    n = 41
    d1 = savgol(y, n, 3, 1, dt)
    d2 = savgol(y, n, 3, 2, dt)
    inner = slice(n, -n)
    assert np.allclose(d1[inner], (3.0 - 8.0 * t + 15.0 * t ** 2)[inner], atol=1e-8)
    assert np.allclose(d2[inner], (-8.0 + 30.0 * t)[inner], atol=1e-5)
    # white noise through the derivative filter: sigma * ||c||
    rng = np.random.default_rng(1)
    noise = rng.normal(0.0, 1.0, 200_000)
    gain = float(np.linalg.norm(savgol_coeffs(n, 3, 1, dt)))
    assert np.std(savgol(noise, n, 3, 1, dt)[n:-n]) == pytest.approx(gain, rel=0.02)


def test_a_generated_plugin_loads_as_an_effect_and_acts_as_its_equation(tmp_path):
    t = Term("force", "band_friction", 1500.0, {"x1": 0.15, "x2": 0.22})
    q = Term("flow_a", "threshold_leak", 2e-11, {"p0": 60e5})
    path = write_plugin([t, q], tmp_path / "proposed_test_band.py", "proposed_test_band",
                        "a test")
    cls = registry.load_file(path)
    assert registry.get("proposed_test_band") is cls
    # compiled laws (the force on the rod, the flow leaving A; none for B) on its row
    row, s = pack(param_layout("Row", cls.Params), cls.Params()), np.zeros(0)
    assert getattr(cls, "leak_b_law", None) is None
    assert cls.force_law(row, s, 0.18, 0.1, 2e5, 1e5) == pytest.approx(
        -1500.0 * math.tanh(0.1 / 5e-3))
    assert cls.force_law(row, s, 0.30, 0.1, 2e5, 1e5) == 0.0
    p_a = 101325.0 + 100e5
    assert cls.leak_a_law(row, s, 0.1, 0.0, p_a, 1e5) == pytest.approx(2e-11 * 40e5)
    assert cls.leak_a_law(row, s, 0.1, 0.0, 101325.0 + 50e5, 1e5) == 0.0
    text = path.read_text()
    assert "0.150 m <= x <= 0.220 m" in text and "t1_coef" in text
    # the model with it runs in the compiled loop and the terms act there: the leak out of A
    # lowers p_a once it is above 60 bar, the band raises it only while x is in the window
    cfg = load_config(IDENT, ["duration=2.5"])
    plain = run(cfg)
    res = run(cfg.with_effect("proposed_test_band", True))
    assert res.info["engine"] == "compiled", res.info.get("python_because")
    same = run(cfg.with_effect("proposed_test_band", True), engine="python")
    assert np.allclose(res.signals["cylinder.p_a"], same.signals["cylinder.p_a"], rtol=1e-12)
    dp = res.signals["cylinder.p_a"] - plain.signals["cylinder.p_a"]
    assert float(np.max(np.abs(dp))) > 0.5e5


def test_a_proposal_is_registered_for_its_own_comparisons_only(tmp_path):
    # propose() registers each trial plug-in inside registry.scope(): afterwards the
    # registry is as it was, so a second diagnosis in this process has the same candidates
    before = set(registry.available())
    comp = baseline(dataset(tmp_path / "band", {"friction_band": {
        "force": 1600.0, "start": 0.12, "end": 0.20}}, seed=1))
    prop = propose(comp, tmp_path / "out", ProposeOptions(polish=0, max_terms=1))
    assert prop.name and prop.name.startswith("proposed")
    assert prop.comparison.evaluation.result.info["engine"] == "compiled"
    assert set(registry.available()) == before
    assert not any(k.startswith("hydrig_effect_file_") for k in sys.modules)
    # the kept file is registered again by naming it, and then runs as written
    cls = registry.load_file(prop.plugin)
    assert cls.name == prop.name and prop.name in registry.available()


@pytest.mark.slow
def test_a_hidden_friction_band_is_named_with_its_region_and_the_error_falls(tmp_path):
    none = baseline(dataset(tmp_path / "none", {}, seed=1)).metrics["error"]
    band = {"force": 1600.0, "start": 0.12, "end": 0.20}
    comp = baseline(dataset(tmp_path / "band", {"friction_band": band}, seed=1))
    prop = propose(comp, tmp_path / "out", ProposeOptions(polish=0))
    assert prop.error_before > 1.5 * none  # the band is worth finding
    force = [t for t in prop.terms if t.target == "force"]
    assert [t.kind for t in force] == ["band_friction"]
    term = force[0]
    assert term.shape["x1"] == pytest.approx(0.12, abs=0.005)
    assert term.shape["x2"] == pytest.approx(0.20, abs=0.005)
    assert term.coef == pytest.approx(1600.0, rel=0.2)
    assert "opposite to the motion" in term.words()
    assert prop.error_after <= 2.0 * none
    # the plug-in file and the config with it enabled are written
    cfg_text = open(prop.config).read()
    assert prop.name in cfg_text and open(prop.plugin).read().startswith(f'"""{prop.name}')


def test_an_effect_file_named_in_the_environment_is_registered(tmp_path, monkeypatch):
    path = write_plugin([Term("force", "constant", -200.0)], tmp_path / "proposed_env.py",
                        "proposed_env", "a test")
    monkeypatch.setenv("HYDRIG_EFFECT_FILES", str(path))
    registry.available.cache_clear()
    try:
        cls = registry.get("proposed_env")
        row = pack(param_layout("Row", cls.Params), cls.Params())
        assert cls.force_law(row, row, 0.1, 0.0, 1e5, 1e5) == pytest.approx(-200.0)
        monkeypatch.setenv("HYDRIG_EFFECT_FILES", str(tmp_path / "missing.py"))
        registry.available.cache_clear()
        with pytest.raises(ConfigError, match=r"missing\.py does not exist"):
            registry.available()
    finally:
        monkeypatch.delenv("HYDRIG_EFFECT_FILES")
        registry.available.cache_clear()
