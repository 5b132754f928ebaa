"""chamber_air: air trapped in the cylinder chambers, beside entrained_air (air dispersed in
all the oil). Checked against Merritt's effective bulk modulus (eq. 2-27, isothermal air) and
by the physical difference between the two: trapped air makes the chambers compliant, but the
oil delivered is not aerated, so the pump's delivery and the rod's steady speed stay those of
plain oil; dispersed air takes ``1 - s(p)`` off the delivery (``physics.pump``)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.physics import kernels as K
from hydraulic_sim_pkg.sim.config import ConfigError, load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.sim.runner import run

IDENT = CONFIG_DIR / "thesis_ident.yaml"
P0 = 1.01325e5
AIR = 0.036
BE = 9e8


def _be_eff(p: float, x0: float) -> float:
    """Merritt eq. 2-27 written out: 1/Be_eff = 1/Be + x(p)/p, x(p) = (x0 p0/p)/s(p)."""
    x = x0 * P0 / p / (1.0 - x0 + x0 * P0 / p)
    return 1.0 / (1.0 / BE + x / p)


@pytest.mark.parametrize("p", [1.2e5, 3e5, 1e6, 2e7])
def test_trapped_air_gives_merritts_effective_bulk_modulus(p):
    tm = K.new_terms(P0, 0.4)
    tm[K.T_CAIR_X0], tm[K.T_CAIR_P0] = AIR, P0
    assert K.chamber_modulus(tm, p, BE, 1e-3, 0.0) == pytest.approx(_be_eff(p, AIR),
                                                                    rel=1e-12)
    # the hose volume is dispersed air's (entrained_air): without it, it changes nothing
    assert K.chamber_modulus(tm, p, BE, 1e-3, 2e-4) == pytest.approx(_be_eff(p, AIR),
                                                                     rel=1e-12)
    # at 3 bar the air dominates: Be_eff about 24 MPa, a fortieth of the oil's
    if p == 3e5:
        assert 2e7 < K.chamber_modulus(tm, p, BE, 1e-3, 0.0) < 3e7
    # with dispersed air as well the compliances add: C = V/Be + (V + V_h) x/p + V x_c/p
    tm[K.T_AIR_X0], tm[K.T_AIR_P0] = 0.01, P0
    x = 0.01 * P0 / p / (1.0 - 0.01 + 0.01 * P0 / p)
    c = 1e-3 / _be_eff(p, AIR) + (1e-3 + 2e-4) * x / p
    assert K.chamber_modulus(tm, p, BE, 1e-3, 2e-4) == pytest.approx(1e-3 / c, rel=1e-12)


def test_trapped_air_gives_no_steady_slow_down_where_dispersed_air_does():
    base = load_config(IDENT, ["duration=3.5"])
    plain = run(base, engine="compiled")
    trapped = run(base.with_effect("chamber_air", True, air_fraction=AIR), engine="compiled")
    dispersed = run(base.with_effect("entrained_air", True, air_fraction=AIR),
                    engine="compiled")
    mid = (plain.t > 2.0) & (plain.t < 3.5)  # extending, the relief closed
    # the chambers are softer: the extension's pressure differs by tenths of a bar
    dp = trapped.signals["cylinder.p_a"][mid] - plain.signals["cylinder.p_a"][mid]
    assert np.sqrt(np.mean(dp ** 2)) > 0.1e5
    # the pump delivers plain oil with trapped air, s(p) of it with dispersed air
    q0 = plain.signals["pump.q"][mid]
    np.testing.assert_allclose(trapped.signals["pump.q"][mid], q0, rtol=1e-3)
    s = K.free_air_volume(AIR, P0, dispersed.signals["pump.p"][mid])
    np.testing.assert_allclose(dispersed.signals["pump.q"][mid] / q0, s, rtol=2e-3)
    i0, i1 = np.flatnonzero(mid)[[0, -1]]
    run0, run_t, run_d = (r.signals["cylinder.x"][i1] - r.signals["cylinder.x"][i0]
                          for r in (plain, trapped, dispersed))
    # the rod: as fast as with plain oil (to what the chambers store over the window: the
    # soft chamber rings slowly about the steady speed), 3-4 % slower with dispersed air
    assert run_t / run0 == pytest.approx(1.0, abs=0.01)
    assert run_d / run0 == pytest.approx(float(np.mean(s)), abs=0.015)
    assert run_d / run0 < run_t / run0 - 0.02


def test_a_telescopic_cylinder_takes_it_and_a_ram_cylinder_refuses_it_by_name():
    cfg = load_config(CONFIG_DIR / "telescopic_rig.yaml").with_effect(
        "chamber_air", True, air_fraction=AIR)
    terms = build_rig(cfg).components["tele"].terms
    assert terms[K.T_CAIR_X0] == AIR and terms[K.T_AIR_X0] == 0.0
    ram = load_config(CONFIG_DIR / "master_slave.yaml").with_effect("chamber_air", True)
    with pytest.raises(ConfigError, match=r"chamber_air.*ram_cylinder") as refused:
        build_rig(ram)
    assert "set master.air_fraction" in str(refused.value)  # where a ram's air goes
