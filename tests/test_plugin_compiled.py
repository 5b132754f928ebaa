"""A user's plug-in effect with compiled laws runs in the compiled loop, with the numbers of
the same physics written as Python hooks (which run the Python loop, and say so)."""

from __future__ import annotations

import importlib
import sys
import warnings

import numpy as np
import pytest
from conftest import CONFIG_DIR, REPO
from hydraulic_sim_pkg.physics.effects import registry
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

# the README's example (bringup_scripts/example_effects/friction_band.py, a friction band
# over part of the stroke) with a static law added and its Python-hook twin, a stateful law
# (friction growing with the distance slid: advance_law) and a leak (leak_a_law, leak_b_law),
# each with its twin
PLUGIN_SOURCE = '''
import math
from dataclasses import dataclass

from friction_band import BAND, FrictionBand, band_force

from hydraulic_sim_pkg.physics.effects.base import Effect
from hydraulic_sim_pkg.physics.layout import layout, pack, param_layout
from hydraulic_sim_pkg.physics.params import ParamSet, nonneg


def band_static(p, s, x, v, pa, pb):
    box = 0.5 * (math.tanh((x - p[BAND.start]) / p[BAND.edge])
                 - math.tanh((x - p[BAND.end]) / p[BAND.edge]))
    return p[BAND.force] * box


class StickyBand(FrictionBand):
    name = "test_band"
    static_law = band_static


class FrictionBandHooks(FrictionBand):
    name = "test_band_hooks"
    force_law = None

    def force(self, x, v, pa, pb):
        return band_force(pack(BAND, self.params), None, x, v, pa, pb)


@dataclass(frozen=True)
class WearParams(ParamSet):
    rate: float = nonneg(2.0e4, "N/m", "friction per metre slid")


WEAR = param_layout("WearRow", WearParams)
WEAR_STATE = layout("WearState", ("slid",))


def wear_force(p, s, x, v, pa, pb):
    return -p[WEAR.rate] * s[WEAR_STATE.slid] * math.tanh(v / 1e-3)


def wear_advance(p, s, dt, x, v):
    s[WEAR_STATE.slid] += abs(v) * dt


class Wear(Effect):
    name = "test_wear"
    target = "cylinder"
    explanation = "friction growing with the distance slid"
    signature = "pressure rising along the stroke"
    Params = WearParams
    force_law = wear_force
    advance_law = wear_advance
    state_names = WEAR_STATE._fields


class WearHooks(Wear):
    name = "test_wear_hooks"
    force_law = None
    advance_law = None

    def __init__(self, params, **kw):
        super().__init__(params, **kw)
        self.slid = 0.0

    def force(self, x, v, pa, pb):
        return -self.params.rate * self.slid * math.tanh(v / 1e-3)

    def advance(self, dt, x, v):
        self.slid += abs(v) * dt


@dataclass(frozen=True)
class SeepParams(ParamSet):
    conductance: float = nonneg(2e-11, "m^3/(s Pa)", "leak above the opening pressure")
    opening: float = nonneg(5e5, "Pa", "gauge pressure above which it opens")


SEEP = param_layout("SeepRow", SeepParams)


def seep_a(p, s, x, v, pa, pb):
    return p[SEEP.conductance] * max(pa - 101325.0 - p[SEEP.opening], 0.0)


def seep_b(p, s, x, v, pa, pb):
    return 0.5 * p[SEEP.conductance] * (pb - pa)


class Seep(Effect):
    name = "test_seep"
    target = "cylinder"
    explanation = "a leak from A that opens above a pressure, and one from B to A"
    signature = "pressure falling at hold"
    Params = SeepParams
    leak_a_law = seep_a
    leak_b_law = seep_b


class SeepHooks(Seep):
    name = "test_seep_hooks"
    leak_a_law = None
    leak_b_law = None

    def leakage(self, x, pa, pb):
        row = pack(SEEP, self.params)
        return seep_a(row, None, x, 0.0, pa, pb), seep_b(row, None, x, 0.0, pa, pb)
'''
PLUGINS = {"friction_band": "friction_band:FrictionBand",  # the example as it stands
           "test_band": "hydrig_law_plugin:StickyBand",
           "test_band_hooks": "hydrig_law_plugin:FrictionBandHooks",
           "test_wear": "hydrig_law_plugin:Wear", "test_wear_hooks": "hydrig_law_plugin:WearHooks",
           "test_seep": "hydrig_law_plugin:Seep", "test_seep_hooks": "hydrig_law_plugin:SeepHooks"}
EXAMPLES = REPO / "bringup_scripts" / "example_effects"
IDENT = CONFIG_DIR / "thesis_ident.yaml"


@pytest.fixture(scope="module")
def plugins(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plugins")
    (tmp / "hydrig_law_plugin.py").write_text(PLUGIN_SOURCE)
    dist = tmp / "hydrig_law_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hydrig-law-plugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text("[hydraulic_sim.effects]\n" + "".join(
        f"{n} = {v}\n" for n, v in PLUGINS.items()))
    sys.path[:0] = [str(tmp), str(EXAMPLES)]
    importlib.invalidate_caches()
    registry.available.cache_clear()
    yield
    sys.path.remove(str(tmp))
    sys.path.remove(str(EXAMPLES))
    registry.available.cache_clear()
    sys.modules.pop("hydrig_law_plugin", None)
    sys.modules.pop("friction_band", None)


def _close(a, b, rtol=1e-9) -> None:
    assert set(a.signals) == set(b.signals)
    for key in a.signals:
        scale = max(float(np.max(np.abs(b.signals[key]))), 1e-30)
        assert float(np.max(np.abs(a.signals[key] - b.signals[key]))) <= rtol * scale, key
    for key in a.samples:
        np.testing.assert_allclose(a.samples[key], b.samples[key], rtol=rtol, atol=1e-4,
                                   err_msg=key)


@pytest.mark.parametrize("law, hooks, params", [
    ("test_band", "test_band_hooks", {"force": 3000.0, "start": 0.01, "end": 0.03}),
    ("test_wear", "test_wear_hooks", {"rate": 4.0e4}),
    ("test_seep", "test_seep_hooks", {"conductance": 4e-11, "opening": 5e5})])
def test_a_plugin_with_laws_runs_compiled_with_the_python_hooks_numbers(plugins, law, hooks,
                                                                        params):
    base = load_config(IDENT, ["duration=2.2"])
    compiled = run(base.with_effect(law, True, **params))
    assert compiled.info["engine"] == "compiled", compiled.info.get("python_because")
    python = run(base.with_effect(hooks, True, **params))
    assert python.info["engine"] == "python"
    assert hooks in python.info["python_because"] and "compiled laws" in \
        python.info["python_because"]
    # the same laws stepped by the Python loop (Component.step: the same kernel)
    same = run(base.with_effect(law, True, **params), engine="python")
    _close(compiled, same, rtol=1e-12)
    if law != "test_band":  # (the band's hook form has no static limit: the next test)
        _close(compiled, python)
    # it acts: friction raises the chamber pressure while the piston slides (by 0.5 bar or
    # more), the leak lowers it (4.2 kPa at the end of this short run)
    plain = run(base)
    dp = compiled.signals["cylinder.p_a"] - plain.signals["cylinder.p_a"]
    assert float(np.max(dp)) > 0.5e5 if law != "test_seep" else float(np.max(-dp)) > 2e3


def test_the_readme_example_band_equals_its_python_hook(plugins):
    # the example file as it stands: force only (a static law is what the hook form cannot
    # have: its hook has no x)
    base = load_config(IDENT, ["duration=2.2"])
    kw = {"force": 3000.0, "start": 0.01, "end": 0.03}
    a = run(base.with_effect("friction_band", True, **kw))
    b = run(base.with_effect("test_band_hooks", True, **kw))
    assert (a.info["engine"], b.info["engine"]) == ("compiled", "python")
    _close(a, b)


def test_laws_beside_python_hooks_run_the_python_loop_with_both(plugins):
    cfg = load_config(IDENT, ["duration=1.1"]).with_effect("test_wear", True).with_effect(
        "test_band_hooks", True)
    res = run(cfg)
    assert res.info["engine"] == "python" and "test_band_hooks" in res.info["python_because"]
    assert res.rig.components["cylinder"]._hook_laws.count == 1
    # a leak law called from Python beside a hook gives the leak hook's numbers
    hooks = load_config(IDENT, ["duration=1.1"]).with_effect("test_band_hooks", True)
    kw = {"conductance": 4e-11, "opening": 5e5}
    a = run(hooks.with_effect("test_seep", True, **kw))
    b = run(hooks.with_effect("test_seep_hooks", True, **kw))
    assert a.rig.components["cylinder"]._hook_laws.count == 1
    _close(a, b)



def test_numbas_first_class_function_warning_is_not_shown(plugins):
    # the laws are first-class functions by design: numba's "experimental" warning about
    # them is filtered where they are compiled, also after a catch_warnings() (as pytest
    # wraps each test) dropped the filters; other warnings still show
    base = load_config(IDENT, ["duration=0.05"])
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        res = run(base.with_effect("test_seep", True))
        warnings.warn("another warning", UserWarning, stacklevel=1)
    assert res.info["engine"] == "compiled"
    shown = [str(w.message) for w in got]
    assert "another warning" in shown and not any("First-class" in m for m in shown), shown
