"""telescopic_coupling: the telescopic cylinder of the seed 000 rig, pushed in by the rod.

In the reference rig, the main cylinder's rod pushes a telescopic cylinder in as it extends
(seed 000, section 4: "as the main hydraulic cylinder extends, the telescopic cylinder
contracts"). Its stages give way smallest first (``physics.telescopic.StagePack``); the oil
they displace leaves through the telescopic cylinder's port and hose, a restriction with
conductance K_r, to tank. On the main rod, from the contact position on:

    Q_t = A_k * v                                        flow out of the telescopic cylinder
    p_t = p_back + (Q_t / K_r)^2                         its pressure (turbulent restriction)
    F   = -(A_k * p_t + F_seal,k) * tanh(v / v_r)        for v > 0 (pushing), else 0

so each stage change (A_k stepping up) raises the force, and the main cylinder's pressure,
by a step. When the largest stage needs more than the relief setting allows, the pump's flow
splits over the relief valve and the extension slows: the 11 s model against 13 s measured,
and the pressure rise at 9.3 s, of seed 000.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import ParamSet, nonneg, positive
from ..telescopic import StagePack
from .base import Effect


@dataclass(frozen=True)
class CouplingParams(ParamSet):
    contact_position: float = nonneg(0.04, "m", "main-cylinder position where the push starts")
    stage_areas: tuple = positive((9.5e-3, 4.0e-3, 3.0e-3), "m^2", "telescopic stage areas")
    stage_strokes: tuple = positive((0.1, 0.15, 0.15), "m", "stroke of each stage, as areas")
    return_conductance: float = positive(2.4e-7, "m^3/(s Pa^0.5)", "restriction K_r of the "
                                         "telescopic cylinder's return path")
    back_pressure: float = nonneg(1.0e5, "Pa", "tank back pressure on the telescopic (gauge)")
    seal_force: float = nonneg(200.0, "N", "seal friction of a stage, per m^2 scaled: "
                               "F_seal,k = seal_force * A_k / A_max")
    regularisation_velocity: float = positive(1e-3, "m/s", "v_r of the tanh")


class TelescopicCoupling(Effect):
    name = "telescopic_coupling"
    target = "cylinder"
    explanation = "a coupled telescopic cylinder pushed in by the rod: a load that steps up " \
        "at each of its stage changes"
    signature = "pressure steps at fixed stroke positions; slower extension after the last"
    Params = CouplingParams
    fit_params = ("contact_position", "return_conductance", "seal_force")

    def __init__(self, params: CouplingParams, **kw) -> None:
        super().__init__(params, **kw)
        p = params
        self.stages = StagePack(p.stage_areas, p.stage_strokes, sum(p.stage_strokes))
        self._a_max = max(p.stage_areas)
        self._pushed = 0.0

    def active_area(self) -> float | None:
        i = self.stages.retracting_stage()
        return None if i is None else self.stages.areas[i]

    def force(self, x: float, v: float, pa: float, pb: float) -> float:
        p = self.params
        travel = x - p.contact_position
        if v <= 0.0 or travel < self._pushed - 1e-9:
            return 0.0
        area = self.active_area()
        if area is None:
            return 0.0
        q = area * v
        p_t = p.back_pressure + (q / p.return_conductance) ** 2
        f_seal = p.seal_force * area / self._a_max
        return -(area * p_t + f_seal) * math.tanh(v / p.regularisation_velocity)

    def advance(self, dt: float, x: float, v: float) -> None:
        travel = x - self.params.contact_position
        if travel > self._pushed:
            self.stages.extend_by(-(travel - self._pushed))
            self._pushed = travel


EFFECT = TelescopicCoupling
