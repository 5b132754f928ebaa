"""entrained_air in the hoses and the pump: the air of a hose's oil is lumped into the chamber
it feeds, and the pump draws aerated oil.

The check is physical: a cylinder fed through a 1.5 m hose with air in it must behave as one
fed through a short hose whose missing oil volume sits in the chamber's dead volume instead
(the air compliance is the hose's dominant one at low pressure), and not as the former
model, where the hose's oil had no air.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics import kernels as K
from hydraulic_sim_pkg.physics.effects import entrained_air as air_mod
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import run

IDENT = CONFIG_DIR / "thesis_ident.yaml"
BORE = 0.012
AIR = 0.036
DURATION = 1.6  # s: pressure build-up after the valve opens at 1 s, extension under way


def _cfg(hose_a: float, dead_a: float):
    cfg = load_config(IDENT, [f"duration={DURATION}"]).with_effect(
        "entrained_air", True, air_fraction=AIR)
    line = cfg.raw["lines"][2]
    assert line["to"] == "cylinder.A"
    line["length"] = hose_a
    cfg.raw["components"]["cylinder"]["dead_volume_a"] = dead_a
    return cfg


def test_chamber_modulus_limits():
    tm = K.new_terms(1.0e5, 0.4)
    be = 9e8
    assert K.chamber_modulus(tm, 5e6, be, 1e-3, 2e-4) == be  # no air: the oil's
    tm[K.T_AIR_X0], tm[K.T_AIR_P0] = AIR, 1.01325e5
    for p in (1.2e5, 1e6, 2e7):
        # no hose: the chamber's own Be_eff (Merritt eq. 2-27), to the bit
        assert K.chamber_modulus(tm, p, be, 1e-3, 0.0) == K.bulk_modulus(tm, p, be)
        # capacitance: the chamber's oil and air plus the hose's air, summed
        x = AIR * 1.01325e5 / p / (1.0 - AIR + AIR * 1.01325e5 / p)
        c = 1e-3 / be + (1e-3 + 2e-4) * x / p
        assert K.chamber_modulus(tm, p, be, 1e-3, 2e-4) == pytest.approx(1e-3 / c, rel=1e-12)


def test_the_hose_volumes_reach_the_kernel_terms():
    rig = build_rig(_cfg(1.5, 8e-4))
    terms = rig.components["cylinder"].terms
    vol = 1.5 * math.pi * BORE ** 2 / 4.0
    assert terms[K.T_AIR_VHA] == pytest.approx(vol, rel=1e-12)
    assert terms[K.T_AIR_VHB] == pytest.approx(vol, rel=1e-12)  # the B hose: also 1.5 m


def test_air_in_a_long_hose_acts_as_the_same_volume_in_the_chamber(monkeypatch):
    vol = math.pi * BORE ** 2 / 4.0
    long_hose = run(_cfg(1.5, 8e-4), engine="compiled")
    # 5 cm of hose, the other 1.45 m of oil (and its air) in the chamber's dead volume
    lumped = run(_cfg(0.05, 8e-4 + 1.45 * vol), engine="compiled")
    orig = air_mod.EntrainedAir.kernel_terms

    def chamber_only(self, t, component):  # the former effect: no air in the hoses
        orig(self, t, component)
        t[K.T_AIR_VHA] = t[K.T_AIR_VHB] = 0.0
        return True

    monkeypatch.setattr(air_mod.EntrainedAir, "kernel_terms", chamber_only)
    former = run(_cfg(1.5, 8e-4), engine="compiled")
    for key, scale in (("cylinder.p_a", 1e5), ("cylinder.x", 1e-3)):
        a, b, c = (r.signals[key] for r in (long_hose, lumped, former))
        to_lumped = np.sqrt(np.mean((a - b) ** 2))
        to_former = np.sqrt(np.mean((a - c) ** 2))
        # the former model misses the hose's air by a clear margin (1.6 bar, 2.3 mm here)
        assert to_former > 0.1 * scale, (key, to_former)
        # the lumped hose air matches the equal chamber volume to a few per cent of that
        # (what is left: the short and the long line's own waves)
        assert to_lumped < 0.1 * to_former, (key, to_lumped, to_former)


def test_the_pump_delivers_its_swept_volume_of_aerated_oil_at_the_outlet_pressure():
    # the displacement fills at the inlet (1 atm) with oil and air, and the air is
    # compressed to the outlet pressure: the pump delivers s(p) of its swept volume
    base = load_config(IDENT, ["duration=3.0"])
    plain = run(base, engine="compiled")
    aerated = run(base.with_effect("entrained_air", True, air_fraction=AIR), engine="compiled")
    mid = (plain.t > 2.0) & (plain.t < 3.0)  # extending, the relief closed
    s = K.free_air_volume(AIR, 1.01325e5, aerated.signals["pump.p"][mid])
    assert np.all((s > 0.95) & (s < 0.99))
    q0, q1 = plain.signals["pump.q"][mid], aerated.signals["pump.q"][mid]
    np.testing.assert_allclose(q1 / q0, s, rtol=2e-3)
    # and the rod extends slower by as much (less what the rising pressure stores)
    i0, i1 = np.flatnonzero(mid)[[0, -1]]
    run0, run1 = (r.signals["cylinder.x"][i1] - r.signals["cylinder.x"][i0]
                  for r in (plain, aerated))
    assert run1 / run0 == pytest.approx(float(np.mean(s)), abs=0.015)
