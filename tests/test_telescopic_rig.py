"""The telescopic rig (config/telescopic_rig.yaml): the seed 000 pump and valve driving the
three-stage telescopic cylinder, and every registered cylinder effect on it either acting or
refused (no effect that is accepted and changes nothing)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.effects import registry
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.runner import run
from hydraulic_sim_pkg.units import P_ATM, G

RIG = CONFIG_DIR / "telescopic_rig.yaml"


@pytest.fixture(scope="module")
def lift_and_lower():
    return run(load_config(RIG))


def _stages_in_order(area: np.ndarray, moving: np.ndarray) -> list[float]:
    """The active stage areas while moving, each run of at least 20 ms once, in order."""
    seq: list[float] = []
    idx = np.flatnonzero(moving)
    runs = np.split(idx, np.flatnonzero(np.diff(area[idx]) != 0) + 1)
    for r in runs:
        if r.size >= 20 and (not seq or seq[-1] != area[r[0]]):
            seq.append(float(area[r[0]]))
    return seq


def test_the_stages_extend_largest_first_and_give_way_smallest_first(lift_and_lower):
    res = lift_and_lower
    tele = res.rig.components["tele"].p
    area, v, x = (res.signals[f"tele.{k}"] for k in ("active_area", "v", "x"))
    areas = sorted(tele.stage_areas, reverse=True)
    assert _stages_in_order(area, v > 1e-3) == areas  # lift: 9.5, 2.5, 2.0e-3 m^2
    assert _stages_in_order(area, v < -1e-3) == areas[::-1]  # lowered by the load
    assert x.max() == pytest.approx(sum(tele.stage_strokes), abs=1e-6)
    assert x[-1] == pytest.approx(0.0, abs=1e-6)


def test_each_stage_lifts_at_the_pump_flow_with_its_own_pressure(lift_and_lower):
    res = lift_and_lower
    tele = res.rig.components["tele"].p
    pump = res.rig.components["pump"].p
    q = pump.displacement * pump.speed / (2 * np.pi)
    fric = {e.name: e.params for e, _ in res.rig.effects}
    f_c = fric["coulomb_friction"].coulomb_force
    b = fric["viscous_friction"].coefficient
    area, v, pa = (res.signals[f"tele.{k}"] for k in ("active_area", "v", "p_a"))
    levels = []
    for a_k in sorted(tele.stage_areas, reverse=True):
        idx = np.flatnonzero((v > 1e-3) & (area == a_k))
        core = idx[len(idx) // 4: 3 * len(idx) // 4]
        v_k = q / a_k  # the whole pump flow goes into the moving stage
        assert np.median(v[core]) == pytest.approx(v_k, rel=0.01)
        # p_k A_k = m g + F_c + b v_k  (gauge, the rod vertical)
        p_k = (tele.mass * G + f_c + b * v_k) / a_k
        assert np.median(pa[core] - P_ATM) == pytest.approx(p_k, rel=0.01)
        levels.append(p_k)
    assert levels == sorted(levels)  # the pressure steps up at each stage change


CYLINDER_EFFECTS = sorted(n for n, c in registry.available().items() if c.target == "cylinder")


@pytest.fixture(scope="module")
def near_the_top():
    """0.4 s from 3 cm below the top: the smallest stage lifts into the end cushion."""
    return ["duration=0.4", "components.pump.start_time=0.0",
            "components.command.times=[0.0, 0.0, 10.5, 11.5]",
            "components.tele.initial_extension=0.37", "effects.coulomb_friction.enabled=false",
            "effects.viscous_friction.enabled=false"]


@pytest.mark.parametrize("effect", CYLINDER_EFFECTS)
def test_a_cylinder_effect_on_the_telescopic_acts_or_is_refused(effect, near_the_top):
    base = load_config(RIG, near_the_top)
    cfg = base.with_effect(effect, True)
    try:
        res = run(cfg)
    except ConfigError as exc:
        assert effect in str(exc) and "tele" in str(exc)
        return
    ref = run(base)
    changed = [k for k in ("tele.p_a", "tele.x", "tele.v")
               if not np.array_equal(res.signals[k], ref.signals[k])]
    assert changed, f"{effect} is accepted on the telescopic cylinder and changes nothing"


def test_lugre_bristles_carry_the_coulomb_level_on_the_telescopic(near_the_top):
    # sigma1 = sigma2 = 0: all of the LuGre force is sigma0 z; in steady sliding z -> g(v)/sigma0
    # and the force -> F_c (v >> v_s), so the lift pressure rises by F_c / A_k. The rig's own
    # viscous friction stays on in both runs: without any damping the load rings on the hose's
    # oil spring (swings of ~5 MPa) and there is no steady sliding to measure
    base = load_config(RIG, [*near_the_top, "effects.viscous_friction.enabled=true"])
    lugre = base.with_effect("lugre_friction", True, bristle_damping=0.0,
                             viscous_coefficient=0.0, coulomb_force=300.0, static_force=300.0)
    ref, res = run(base), run(lugre)
    late = slice(len(ref.t) // 2, None)
    assert np.all(ref.signals["tele.active_area"][late] == 2.0e-3)
    dp = np.median(res.signals["tele.p_a"][late] - ref.signals["tele.p_a"][late])
    assert dp == pytest.approx(300.0 / 2.0e-3, rel=0.05)


def test_telescopic_coupling_on_the_telescopic_itself_is_refused_naming_both():
    cfg = load_config(RIG).with_effect("telescopic_coupling", True)
    with pytest.raises(ConfigError, match=r"telescopic_coupling.*tele"):
        run(cfg, 0.01)
