"""The effect library: declarations, each effect acting on the thesis rig, user plug-ins."""

from __future__ import annotations

import importlib
import sys
import textwrap

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics.effects import registry
from hydraulic_sim_pkg.physics.effects.base import Effect
from hydraulic_sim_pkg.physics.params import ParamSet
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM

RIG = CONFIG_DIR / "thesis_rig.yaml"
SHORT = 3.0  # s: the piston is at 0.09 m, moving
TARGETS = {"fluid", "hose", "pump", "valve", "cylinder", "sensor", "variable_pump"}
#: the effects that have something to act on in the thesis rig (those of the seed 004
#: variable pump act on hil_testbed.yaml: tests/test_seed_diagnose.py)
ON_THESIS_RIG = sorted(n for n, c in registry.available().items() if c.target != "variable_pump")
# parameters chosen so that the effect acts within the short run
EXTRA = {"end_cushion": {"length": 0.35}}


@pytest.fixture(scope="module")
def base_cfg():
    return load_config(RIG, ["coulomb_friction.enabled=false"])


@pytest.fixture(scope="module")
def baseline(base_cfg):
    return run(base_cfg, duration=SHORT)


def test_every_effect_is_declared():
    effects = registry.available()
    assert len(effects) >= 19
    for name, cls in effects.items():
        assert issubclass(cls, Effect)
        assert cls.name == name
        assert cls.target in TARGETS, name
        assert len(cls.explanation) > 20, name
        assert len(cls.signature) > 10, name
        specs = cls.Params.specs()
        assert specs, f"{name} has no parameters"
        for pname, (spec, default) in specs.items():
            assert spec.unit, f"{name}.{pname} has no unit"
            assert spec.description, f"{name}.{pname} has no description"
            if isinstance(default, (int, float)) and not isinstance(default, bool):
                assert spec.lo is not None or spec.hi is not None, \
                    f"{name}.{pname} has no bounds"
                spec.check(pname, default, source=None, key=pname)  # default within them
        for pname in cls.fit_params:
            assert pname in specs, f"{name}: fit parameter {pname} is not declared"


@pytest.mark.parametrize("name", ON_THESIS_RIG)
def test_each_effect_changes_the_run_and_stays_finite(name, base_cfg, baseline):
    cls = registry.available()[name]
    res = run(base_cfg.with_effect(name, True, **EXTRA.get(name, {})), duration=SHORT)
    for key, arr in res.signals.items():
        assert np.all(np.isfinite(arr)), f"{name}: {key} not finite"
    for key, arr in res.samples.items():
        assert np.all(np.isfinite(arr)), f"{name}: {key} not finite"
    dx = np.max(np.abs(res.signals["cylinder.x"] - baseline.signals["cylinder.x"]))
    dp = np.max(np.abs(res.signals["cylinder.p_a"] - baseline.signals["cylinder.p_a"]))
    ds = np.max(np.abs(res.samples["sensor.out"] - baseline.samples["sensor.out"]))
    if cls.target == "sensor":
        # acts on the reading only: the oil does not notice
        assert dx == 0.0 and dp == 0.0
        assert ds > 0.01e5, f"{name}: sensor.out moved by {ds:.3g} Pa only"
    else:
        assert dx > 1e-6 or dp > 100.0, f"{name}: dx {dx:.3g} m, dp {dp:.3g} Pa"
        assert ds > 0.0


# -- a user plug-in through the entry-point group -------------------------------------------

PLUGIN_SOURCE = '''
from dataclasses import dataclass

from hydraulic_sim_pkg.physics.effects.base import Effect
from hydraulic_sim_pkg.physics.params import ParamSet, nonneg


@dataclass(frozen=True)
class PushParams(ParamSet):
    force: float = nonneg(5000.0, "N", "constant force opposing the motion")


class ConstantOpposingForce(Effect):
    name = "test_constant_push"
    target = "cylinder"
    explanation = "a test plug-in: a constant force against the extension"
    signature = "pressure offset F/A while extending"
    Params = PushParams

    def force(self, x, v, pa, pb):
        return -self.params.force if v > 0.0 else 0.0

    def static_limit(self, pa, pb):
        return 0.0
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    (tmp_path / "hydrig_test_plugin.py").write_text(PLUGIN_SOURCE)
    dist = tmp_path / "hydrig_test_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: hydrig-test-plugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text(textwrap.dedent("""\
        [hydraulic_sim.effects]
        test_constant_push = hydrig_test_plugin:ConstantOpposingForce
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    registry.available.cache_clear()
    yield "test_constant_push"
    registry.available.cache_clear()
    sys.modules.pop("hydrig_test_plugin", None)


def test_plugin_is_listed(plugin):
    effects = registry.available()
    assert plugin in effects
    cls = effects[plugin]
    assert cls.__module__ == "hydrig_test_plugin"
    assert issubclass(cls.Params, ParamSet)
    # the built-ins are all still there
    assert set(registry._BUILTIN) <= set(effects)


def test_plugin_acts_through_the_python_hooks(plugin, base_cfg, baseline):
    force = 5000.0
    cfg = base_cfg.with_effect(plugin, True, force=force)
    res = run(cfg, duration=SHORT)
    cyl = res.rig.components["cylinder"]
    assert [type(e).__name__ for e in cyl._plugins] == ["ConstantOpposingForce"]
    x = res.signals["cylinder.x"]
    mid = (res.t > 1.5) & (x > 0.03)
    dp = np.median(res.signals["cylinder.p_a"][mid]) - np.median(
        baseline.signals["cylinder.p_a"][mid])
    area = cyl.p.area_a
    print(f"plug-in {force:.0f} N: chamber A +{dp / 1e5:.3f} bar (F/A = "
          f"{force / area / 1e5:.3f} bar)")
    assert dp == pytest.approx(force / area, rel=0.01)
    # the flow source keeps the speed
    v = res.signals["cylinder.v"][mid]
    assert np.median(v) == pytest.approx(np.median(baseline.signals["cylinder.v"][mid]),
                                         rel=5e-3)
    assert np.median(res.signals["cylinder.p_a"][mid]) > P_ATM + force / area


def test_plugin_can_be_switched_on_with_set(plugin):
    cfg = load_config(RIG, [f"{plugin}.enabled=true", f"{plugin}.force=100"])
    assert cfg.raw["effects"][plugin] == {"enabled": True, "force": 100}
