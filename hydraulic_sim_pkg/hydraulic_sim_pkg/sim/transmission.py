"""Seed 003 figures of a master-slave run: efficiencies (eq. 19-21, 26) and the energy balance.

The *input* cylinder is the ram cylinder whose load loses potential energy, the *output*
the other one. The end of actuation is when the input reaches the bottom of its stroke (or,
if it never does, when its descent ends). At that instant, with PE = m g h and
KE = m v^2 / 2 of each load:

    efficiency          = (KE_1 + KE_2 + PE_2) / PE_1                      seed 003, eq. 21
    efficiency_mean_velocity: the same with KE from the mean velocity of the motion (eq. 19,
                          the seed's pneumatic analysis: a line fitted to x(t)); for a
                          uniformly accelerated mass it is a quarter of the true KE
    efficiency_final    = PE_2 / PE_1 at the end of the run: the work integral of 4.1.b
                          carried on through the end stops, where the kinetic energies are
                          lost (the input's counted as input, the output's not)
    efficiency_work     = W_out / W_in,  W_in = PE_1 - KE_1 = int m1 v1 (g - a1) dt,
                          W_out = PE_2 + KE_2 = int m2 v2 (g + a2) dt     seed 003, 4.1.b
                          (the seed's hydraulic analysis; the measured 0.168 and 0.371)

Per component (seed 003, eq. 26: eta_sys = eta_cyl1 eta_cyl2 eta_conduit^2), with E_1 the
hydraulic energy the input cylinder delivers and E_2 the one the output cylinder receives,
both against the pressure on the piston's other side (``int (p - p_ref) q dt``; p_ref the
ambient for a vented cylinder, the pre-charge for a double-acting one whose rod-side loop
is held at it), and X_i the work of the remaining constant forces on each piston (the
pre-charge on the rod's cross-section of a double-acting cylinder, a load):

    eta_master = E_1 / (W_in + X_1),  eta_conduit = E_2 / E_1,  eta_slave = W_out / (E_2 + X_2)

With no such forces (the vented rolling diaphragm) the product is ``efficiency_work``
exactly; the pre-charge on the rod's cross-section is a load on the master and a help to
the slave (X_1 = -X_2), so their product then differs from it; where that force exceeds a
light slave's weight, the cap loop carries energy from the slave back (relative to the
pre-charge) and the split is not defined (None). The seed squares
eta_conduit; here the conduit is the whole tube with both lines, so it enters once.

What the model says about the seed's measurements (``bringup_scripts/bench_master_slave.py``,
rolling diaphragm, 50 g carriages): the efficiency rises as the loads match (eq. 21: 0.11 at
21:1, 0.45 at 2.6:1) because the conduit's losses grow with the speed that the mismatch
gives: the 1/8 in tube runs turbulent (Re ~ 1e4) and its water column, reflected to the
piston as rho L A^2 / A_tube ~ 2 kg, takes kinetic energy that never reaches the slave
(conduit efficiency 0.06-0.42; each cylinder 0.96-1.0). A fixed seal friction hardly moves
the figures (a slower stroke loses less in the tube); a pressure-proportional one lowers
the better-matched, higher-pressure case more. The measured 0.168 and 0.371 are matched
together within about one standard deviation only by eq. 21 with no fitting losses and
k_p = 6-8e-5 N/Pa, a third of the pressure force, which is not credible for a diaphragm;
the measured 0.371 at 2.5:1 equals the potential-energy ratio with full strokes (0.379),
and the 0.168 at 20:1 is above any work ratio the model gives, so the seed's two numbers
are probably not the same reading of its efficiency. A pre-charge cancels in a closed liquid
loop of equal areas; it raises the efficiency only by compressing undissolved air.

Energy balance (:func:`energy_balance`), from the run's start to its end, all in J:

    sum_i (-dPE_i + W_const_i) = sum KE + E_friction + E_stop + E_tube + E_leak + E_stored

W_const: work of the constant pressure forces on the pistons (ambient, back pressure);
E_stored: the compression energy of the water, ``int p V / Be(p) dp`` from p0 to the final
pressure of each chamber and line, plus vapour cavities at the vapour pressure (the state at
the end should be at rest for this to be complete).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..physics import kernels as K
from ..physics.ram_cylinder import RamCylinder
from .runner import Result

#: Table 6 of seed 003: the cylinders tested with water (10 in of 0.125 in tube) and their
#: mass pairs [master, slave] in kg, pre-charges in psi gauge. Friction, gap and land
#: length are not in the seed: assumed, typical of each seal type (see ``notes``).
CYLINDERS: dict[str, dict[str, Any]] = {
    "rolling_diaphragm": {
        "model": "ControlAir 349-180-00",
        "params": {"bore": 0.700 * 0.0254, "stroke": 0.70 * 0.0254, "seal_force": 0.02,
                   "static_force": 0.0, "clearance": 0.0, "back_area": 0.0},
        "masses": [(1.0, 0.2), (1.4, 0.2), (1.4, 0.5), (1.0, 0.0)],
        "precharge_psi": [0.0, 5.0],
        "notes": "single-acting; rolling resistance assumed 0.02 N",
    },
    "contact_seal": {
        "model": "Bimba CM-043-DXPW",
        "params": {"bore": 0.750 * 0.0254, "stroke": 3.00 * 0.0254, "seal_force": 1.5,
                   "static_force": 2.0, "clearance": 0.0,
                   "back_area": math.pi / 4 * (0.750 ** 2 - 0.250 ** 2) * 0.0254 ** 2},
        "masses": [(1.0, 0.0), (1.0, 0.2)],
        "precharge_psi": [0.0, 20.0, 30.0, 40.0],
        "notes": "double-acting, 1/4 in rod, rod-side loop at the pre-charge; O-ring "
                 "friction assumed 1.5 N sliding, 2.0 N breakaway",
    },
    "gap_seal": {
        "model": "Airpel E16D2.0U",
        "params": {"bore": 0.627 * 0.0254, "stroke": 2.00 * 0.0254, "seal_force": 0.05,
                   "static_force": 0.05, "clearance": 5e-6, "land_length": 0.01,
                   "back_area": math.pi / 4 * (0.627 ** 2 - 0.187 ** 2) * 0.0254 ** 2},
        "masses": [(0.5, 0.0), (0.5, 0.2), (1.0, 0.2), (1.0, 0.5)],
        "precharge_psi": [0.0, 20.0, 30.0, 40.0],
        "notes": "double-acting graphite piston in a glass bore, 3/16 in rod; radial "
                 "clearance 5 um over a 10 mm land assumed",
    },
}

#: Seed 003, section 4.3.a (Fig. 23): rolling diaphragm, measured hydraulic efficiency at a
#: master/slave mass ratio (mean, one standard deviation).
MEASURED = {20.0: (0.168, 0.044), 2.5: (0.371, 0.024)}


def _rams(res: Result) -> tuple[str, str]:
    rams = [n for n, c in res.rig.components.items() if isinstance(c, RamCylinder)]
    if len(rams) != 2:
        raise ValueError(f"a master-slave run has two ram cylinders, this one {len(rams)}")
    drop = {n: res.rig.components[n].weight * (res[f"{n}.x"][0] - res[f"{n}.x"].min())
            for n in rams}
    master = max(rams, key=lambda n: drop[n])
    return master, next(n for n in rams if n != master)


def end_of_actuation(res: Result, master: str, slave: str, tol: float = 1e-6) -> int:
    """Index of the end of actuation: the last sample before the input reaches the bottom
    of its stroke or the output the top of its own, else the input's lowest point."""
    x1, x2 = res[f"{master}.x"], res[f"{slave}.x"]
    stroke = res.rig.components[slave].p.stroke
    ended = np.flatnonzero((x1 <= tol) | (x2 >= stroke - tol))
    return max(int(ended[0]) - 1, 0) if ended.size else int(np.argmin(x1))


def efficiencies(res: Result) -> dict[str, Any]:
    """The module docstring's efficiencies at the end of actuation."""
    master, slave = _rams(res)
    cm, cs = res.rig.components[master], res.rig.components[slave]
    k = end_of_actuation(res, master, slave)
    t = res.t
    x1, x2 = res[f"{master}.x"], res[f"{slave}.x"]
    v1, v2 = res[f"{master}.v"][k], res[f"{slave}.v"][k]
    pe1 = cm.weight * (x1[0] - x1[k])
    pe2 = cs.weight * (x2[k] - x2[0])
    ke1, ke2 = 0.5 * cm.p.mass * v1 ** 2, 0.5 * cs.p.mass * v2 ** 2
    moving = np.flatnonzero(np.abs(res[f"{master}.v"][: k + 1]) > 1e-4)
    t0 = float(t[moving[0]]) if moving.size else 0.0
    span = max(float(t[k]) - t0, 1e-12)
    vm1, vm2 = (x1[0] - x1[k]) / span, (x2[k] - x2[0]) / span
    ke1_m, ke2_m = 0.5 * cm.p.mass * vm1 ** 2, 0.5 * cs.p.mass * vm2 ** 2
    # hydraulic energies against the pressure of the piston's other side (the ambient, or a
    # pre-charged rod-side loop); the remaining constant forces do work X = extra * dx
    def reference(c: RamCylinder) -> float:
        return c.back_pressure if c.p.back_area > 0.0 else c.p.ambient_pressure

    e1 = -(res[f"{master}.energy_port"][k] - reference(cm) * res[f"{master}.volume_in"][k])
    e2 = res[f"{slave}.energy_port"][k] - reference(cs) * res[f"{slave}.volume_in"][k]
    extra1 = (cm.constant_force + reference(cm) * cm.p.area) * (x1[k] - x1[0])
    extra2 = (cs.constant_force + reference(cs) * cs.p.area) * (x2[k] - x2[0])
    w_in, w_out = pe1 - ke1, pe2 + ke2

    def ratio(a: float, b: float) -> float | None:
        return float(a / b) if b > 0.0 else None

    def share(a: float, b: float) -> float | None:
        """A component efficiency: None where energy does not flow master -> slave."""
        r = ratio(a, b)
        return r if r is not None and 0.0 <= r <= 1.0 + 1e-9 else None

    return {
        "efficiency": ratio(ke1 + ke2 + pe2, pe1),
        "efficiency_mean_velocity": ratio(ke1_m + ke2_m + pe2, pe1),
        "efficiency_work": ratio(w_out, w_in),
        "efficiency_final": ratio(cs.weight * (x2[-1] - x2[0]), cm.weight * (x1[0] - x1[-1])),
        "efficiency_components": {"master": share(e1, w_in + extra1),
                                  "conduit": share(e2, e1),
                                  "slave": share(w_out, e2 + extra2)},
        "actuation_s": {"start": t0, "end": float(t[k])},
        "mass_ratio": cm.p.mass / cs.p.mass,
        "energies_J": {"pe_in": pe1, "pe_out": pe2, "ke_in": ke1, "ke_out": ke2,
                       "hydraulic_out_of_master": e1, "hydraulic_into_slave": e2},
        "displacement_m": {"master": float(x1[0] - x1[k]), "slave": float(x2[k] - x2[0])},
        "input": master,
        "output": slave,
    }


def _compression(p0: float, p1: float, volume: float, terms: np.ndarray | None,
                 be: float) -> float:
    """int_{p0}^{p1} p V / Be(p) dp [J] (Be from the cylinder's terms: entrained air)."""
    if p1 == p0:
        return 0.0
    p = np.linspace(p0, p1, 401)
    if terms is None:
        comp = volume / be * np.ones_like(p)
    else:
        comp = np.array([volume / K.bulk_modulus(terms, float(pi), be) for pi in p])
    return float(np.trapezoid(p * comp, p))


def energy_balance(res: Result) -> dict[str, float]:
    """The module docstring's balance from the start to the end of ``res`` (its components
    hold their end state)."""
    rig = res.rig
    terms: dict[str, float] = {"input": 0.0, "kinetic": 0.0, "potential_gain": 0.0,
                               "friction": 0.0, "stops": 0.0, "tube": 0.0, "leakage": 0.0,
                               "stored": 0.0}
    for name, c in rig.components.items():
        if isinstance(c, RamCylinder):
            x = res[f"{name}.x"]
            dx = float(x[-1] - x[0])
            d_pe = c.weight * dx
            w_const = c.constant_force * dx
            if d_pe < 0.0:
                terms["input"] += -d_pe
            else:
                terms["potential_gain"] += d_pe
            terms["input"] += w_const
            terms["kinetic"] += c.kinetic_energy()
            terms["friction"] += c.energy_friction
            terms["stops"] += c.energy_stop
            terms["leakage"] += c.energy_leak
            volume = c.p.dead_volume + c.p.area * c.x
            terms["stored"] += _compression(c.initial_pressure, c.pressure, volume, c.terms,
                                            c.bulk_modulus)
            terms["stored"] += c.vapour_pressure * c.cavity_volume + c.stop_energy()
        elif c.kind == "tube":
            terms["tube"] += c.energy_dissipated
    for con in rig.connections:
        pa, pb = rig.port(con.a), rig.port(con.b)
        capacitance = con.line.delay_steps * rig.exchange_step / con.line.zc  # m^3/Pa
        p_end = 0.5 * (pa.e + pb.e)
        be = rig.fluid.bulk_modulus
        terms["stored"] += _compression(rig.initial_pressure, p_end, capacitance * be, None, be)
        terms["stored"] += rig.fluid.vapour_pressure * (pa.void + pb.void)
    out_total = sum(v for k, v in terms.items() if k != "input")
    terms["output_total"] = out_total
    terms["residual"] = terms["input"] - out_total
    terms["relative_residual"] = terms["residual"] / terms["input"] if terms["input"] else 0.0
    return terms


def summarize(res: Result) -> dict[str, Any]:
    """The ``hydrig simulate --json`` block of a master-slave run."""
    out = efficiencies(res)
    bal = energy_balance(res)
    out["energy_balance_J"] = {k: round(v, 9) for k, v in bal.items()}
    return out
