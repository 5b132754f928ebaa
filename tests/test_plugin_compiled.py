"""A user's plug-in effect with compiled laws runs in the compiled loop, with the numbers of
the same physics written as Python hooks (which run the Python loop, and say so)."""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics.effects import registry
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run

# the README's example (a friction band over part of the stroke), its Python-hook twin, and
# a stateful law (friction growing with the distance slid: advance_law) with its twin
PLUGIN_SOURCE = '''
import math
from dataclasses import dataclass

from hydraulic_sim_pkg.physics.effects.base import Effect
from hydraulic_sim_pkg.physics.layout import layout, pack, param_layout
from hydraulic_sim_pkg.physics.params import ParamSet, nonneg, positive


@dataclass(frozen=True)
class FrictionBandParams(ParamSet):
    force: float = positive(1500.0, "N", "extra friction inside the band")
    start: float = nonneg(0.15, "m", "where the band begins (piston position)")
    end: float = positive(0.22, "m", "where it ends")
    edge: float = positive(2e-3, "m", "width of the band's smoothed edges")
    slip_velocity: float = positive(1e-3, "m/s", "tanh regularisation of the sign")


BAND = param_layout("BandRow", FrictionBandParams)


def band_force(p, s, x, v, pa, pb):
    box = 0.5 * (math.tanh((x - p[BAND.start]) / p[BAND.edge])
                 - math.tanh((x - p[BAND.end]) / p[BAND.edge]))
    return -p[BAND.force] * box * math.tanh(v / p[BAND.slip_velocity])


def band_static(p, s, x, v, pa, pb):
    box = 0.5 * (math.tanh((x - p[BAND.start]) / p[BAND.edge])
                 - math.tanh((x - p[BAND.end]) / p[BAND.edge]))
    return p[BAND.force] * box


class FrictionBand(Effect):
    name = "test_band"
    target = "cylinder"
    explanation = "extra friction over part of the stroke"
    signature = "pressure raised in a position window while moving"
    Params = FrictionBandParams
    force_law = band_force
    static_law = band_static


class FrictionBandHooks(FrictionBand):
    name = "test_band_hooks"
    force_law = None
    static_law = None

    def force(self, x, v, pa, pb):
        return band_force(pack(BAND, self.params), None, x, v, pa, pb)

    def static_limit(self, pa, pb):  # the hook form has no position here: no static limit
        return 0.0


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
'''
NAMES = ("test_band", "test_band_hooks", "test_wear", "test_wear_hooks")
IDENT = CONFIG_DIR / "thesis_ident.yaml"


@pytest.fixture(scope="module")
def plugins(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plugins")
    (tmp / "hydrig_law_plugin.py").write_text(PLUGIN_SOURCE)
    dist = tmp / "hydrig_law_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hydrig-law-plugin\n"
                                   "Version: 0.1\n")
    classes = ("FrictionBand", "FrictionBandHooks", "Wear", "WearHooks")
    (dist / "entry_points.txt").write_text("[hydraulic_sim.effects]\n" + "".join(
        f"{n} = hydrig_law_plugin:{c}\n" for n, c in zip(NAMES, classes, strict=True)))
    sys.path.insert(0, str(tmp))
    importlib.invalidate_caches()
    registry.available.cache_clear()
    yield
    sys.path.remove(str(tmp))
    registry.available.cache_clear()
    sys.modules.pop("hydrig_law_plugin", None)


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
    ("test_wear", "test_wear_hooks", {"rate": 4.0e4})])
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
    if law == "test_wear":  # (the band's hook form has no static limit: the next test)
        _close(compiled, python)
    # it acts: the chamber pressure rises while the piston slides through it
    plain = run(base)
    dp = compiled.signals["cylinder.p_a"] - plain.signals["cylinder.p_a"]
    assert float(np.max(dp)) > 0.5e5


def test_the_band_force_law_equals_its_python_hook(plugins):
    # force only (the static law is what the hook form cannot have: its hook has no x)
    import hydrig_law_plugin as m

    class ForceOnly(m.FrictionBand):
        name = "test_band_force_only"
        static_law = None

    registry.available()["test_band_force_only"] = ForceOnly
    base = load_config(IDENT, ["duration=2.2"])
    kw = {"force": 3000.0, "start": 0.01, "end": 0.03}
    a = run(base.with_effect("test_band_force_only", True, **kw))
    b = run(base.with_effect("test_band_hooks", True, **kw))
    assert (a.info["engine"], b.info["engine"]) == ("compiled", "python")
    _close(a, b)


def test_laws_beside_python_hooks_run_the_python_loop_with_both(plugins):
    cfg = load_config(IDENT, ["duration=1.1"]).with_effect("test_wear", True).with_effect(
        "test_band_hooks", True)
    res = run(cfg)
    assert res.info["engine"] == "python" and "test_band_hooks" in res.info["python_because"]
    assert res.rig.components["cylinder"]._hook_laws.count == 1

