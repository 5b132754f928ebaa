"""telescopic_coupling: the telescopic cylinder of the seed 000 rig, pushed in by the rod.

In the reference rig, the main cylinder's rod pushes a telescopic cylinder in as it extends
(seed 000, section 4: "as the main hydraulic cylinder extends, the telescopic cylinder
contracts"). Its stages give way smallest first (``physics.telescopic.StagePack``); the oil
they displace leaves through the telescopic cylinder's port and hose, a restriction with
conductance K_r, to tank. On the main rod, from the contact position on, each stage change
(A_k stepping up) raises the force, and the main cylinder's pressure, by a step. When the
largest stage needs more than the relief setting allows, the pump's flow splits over the
relief valve and the extension slows: the 11 s model against 13 s measured, and the
pressure rise at 9.3 s, of seed 000.

The telescopic chamber holds oil (with air, when ``entrained_air`` is on): its pressure p_t
(gauge) is a state (Merritt eq. 2-7 for a chamber, eq. 2-27 for Be_eff), filled by the
displaced oil and drained through the restriction (``compressible: true``, the default; the
thesis' algebraic law below is ``compressible: false``):

    V_t = V_t0 + sum_i A_i (e_i - max(pushed, e_i-1))    dead volume + stages not yet in
    dp_t/dt = Be_eff(p_t) / V_t * (A_k v - Q_r),          -dV_t/dt = A_k v while pushed
    Q_r = K_r sign(u) sqrt(|u|), u = p_t - p_back         (laminar below dp_t: K_r u / sqrt(dp_t))
    F   = -A_k p_t - F_seal,k tanh(v / v_r)               in contact (the rod pushing), else 0

integrated by backward Euler at the cylinder's sub-step (``kernels.coupling_pressure``, exact
for the orifice law, stable for any V_t), with the force implicit in the piston's velocity
(the orifice linearised). The rod only pushes: if the chamber would drive it back, it leaves
the telescopic (whose stages stay in). Closed chamber through the restriction, no push: the
analytic relaxation ``sqrt(u(t)) = sqrt(u0) - K_r Be t / (2 V_t)``; at a steady push,
``p_t -> p_back + (A_k v / K_r)^2``. ``compressible: false`` is the limit ``Be/V_t -> inf``,
the former algebraic law:

    p_t = p_back + (A_k v / K_r)^2,   F = -(A_k p_t + F_seal,k) tanh(v / v_r)   for v > 0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import kernels as K
from ..params import ParamSet, nonneg, param, positive
from .base import Effect


@dataclass(frozen=True)
class CouplingParams(ParamSet):
    contact_position: float = nonneg(0.02, "m", "main-cylinder position where the push starts")
    stage_areas: tuple = positive((9.5e-3, 2.5e-3, 2.0e-3), "m^2", "telescopic stage areas")
    stage_strokes: tuple = positive((0.1, 0.15, 0.15), "m", "stroke of each stage, as areas")
    return_conductance: float = positive(5.3e-8, "m^3/(s Pa^0.5)", "restriction K_r of the "
                                         "telescopic cylinder's return path")
    back_pressure: float = nonneg(1.0e5, "Pa", "tank back pressure on the telescopic (gauge)")
    seal_force: float = nonneg(200.0, "N", "seal friction of a stage, per m^2 scaled: "
                               "F_seal,k = seal_force * A_k / A_max")
    regularisation_velocity: float = positive(1e-3, "m/s", "v_r of the tanh")
    dead_volume: float = positive(2.0e-4, "m^3", "oil in the telescopic chamber with every "
                                  "stage in: its base, port and return hose (V_t0)")
    compressible: bool = param(True, "1", "the chamber's pressure is a state (false: the "
                               "algebraic limit of an incompressible chamber, the thesis' law)")
    transition_pressure: float = positive(2.0e3, "Pa", "laminar/turbulent transition dp_t of "
                                          "the return restriction")


class TelescopicCoupling(Effect):
    name = "telescopic_coupling"
    target = "cylinder"
    hosts = ("cylinder", "telescopic_cylinder")
    explanation = "a coupled telescopic cylinder pushed in by the rod: a load that steps up " \
        "at each of its stage changes"
    signature = "pressure steps at fixed stroke positions; slower extension after the last"
    Params = CouplingParams
    fit_params = ("contact_position", "return_conductance")

    @classmethod
    def fit_params_given(cls, unknown: tuple[str, ...]) -> tuple[str, ...]:
        """With the stage areas unknown, ``return_conductance`` keeps its entry's value: the
        steady push sees the areas and K_r only as ``F_k = A_k p_t = A_k^3 v^2 / K_r^2``
        (plus ``p_back``), so scaling every area by s and K_r by s^1.5 leaves every stage's
        force (and the creep speed at the relief, ``v = K_r sqrt(F / A_k) / A_k``) as it
        was; only the chamber's time constant ``2 V_t sqrt(u) / (Be K_r)`` moves, by 1/s.
        Fitting both leaves that flat valley to the search, which wanders along it into the
        areas' bounds and trades the contact position against them (on independent data:
        a 51 mm contact for 26 mm). The fitted areas then carry K_r (``A_k / K_r^(2/3)`` is
        what the data set)."""
        if "stage_areas" in unknown:
            return tuple(n for n in cls.fit_params if n != "return_conductance")
        return cls.fit_params

    #: the contact: where the push, and the first pressure step, begins (scanned 30 mm above
    #: the fit and the hint, at 1 mm, on the whole run: the V of its error is a few mm wide)
    placed_params: ClassVar[dict[str, tuple[float, float]]] = {
        "contact_position": (0.03, 1.0e-3)}

    @classmethod
    def placed(cls, params: dict, name: str, value: float,
               free: frozenset[str]) -> dict[str, float]:
        """The contact moved to ``value``. A stage's push ends at the rod position
        ``contact + sum of the strokes pushed in until then`` (smallest area first), and
        the later pressure steps sit there: with the strokes fitted (``free``), the stroke
        of the stage pushed in first takes up the move (``s_1' = s_1 + x_0 - x_0'``), so
        that the stage ends stay where the fit put them (the contact alone moves the first
        step; a fit that sees only the later steps leaves it on that valley)."""
        out = {name: value}
        if name != "contact_position":
            return out
        areas = [float(a) for a in params["stage_areas"]]
        first = min(range(len(areas)), key=lambda i: areas[i])
        key = f"stage_strokes[{first}]"
        if key in free:
            out[key] = float(params["stage_strokes"][first]) + \
                float(params["contact_position"]) - value
        return out

    def kernel_terms(self, t, component) -> bool:
        p = self.params
        t[K.T_TC_ON] = 1.0
        t[K.T_TC_X0], t[K.T_TC_KR], t[K.T_TC_PB] = (p.contact_position, p.return_conductance,
                                                   p.back_pressure)
        t[K.T_TC_SEAL], t[K.T_TC_VR] = p.seal_force, p.regularisation_velocity
        t[K.T_TC_AMAX] = max(p.stage_areas)
        t[K.T_TC_V0], t[K.T_TC_DPT] = p.dead_volume, p.transition_pressure
        t[K.T_TC_COMP] = 1.0 if p.compressible else 0.0
        state = getattr(component, "_state", None)
        if state is not None and state.size == K.N_STATE:
            state[K.S_PT] = p.back_pressure  # at rest: the tank's back pressure
        # pushed in smallest first: areas ascending, with the travel at which each ends
        order = sorted(range(len(p.stage_areas)), key=lambda i: p.stage_areas[i])
        component.coupling_area = np.array([p.stage_areas[i] for i in order])
        component.coupling_end = np.cumsum([p.stage_strokes[i] for i in order])
        return True


EFFECT = TelescopicCoupling
