"""pump_displacement_dynamics: the swash plate follows its command with another lag.

The second-order part of seed 004's pump model (eq. 1, fitted to the measured displacement
response):

    D(s) = exp(-T_d s) / ((s/w_n)^2 + 2 zeta (s/w_n) + 1) * D_cmd(s),
    w_n = 24.85 rad/s, 2 zeta = 1.63

This effect sets w_n and zeta of the ``variable_pump`` it acts on (replacing the pump's own
``natural_frequency`` and ``damping_ratio``): a pump that strokes more slowly (a weaker
servo, a smaller control pressure) or rings (less damping) than the model.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class PumpDynamicsParams(ParamSet):
    natural_frequency: float = param(24.85, "rad/s", "w_n of the displacement response "
                                     "(seed 004, eq. 1)", lo=1.0, hi=500.0)
    damping_ratio: float = param(0.815, "1", "zeta of the displacement response (seed 004: "
                                 "2 zeta = 1.63)", lo=0.1, hi=3.0)


class PumpDisplacementDynamics(Effect):
    name = "pump_displacement_dynamics"
    target = "variable_pump"
    explanation = ("the pump's displacement follows its command faster or slower, or "
                   "better or worse damped, than the model's G_P")
    signature = ("a pressure or flow rise after each command that is more gradual (or "
                 "steeper, with overshoot) from its start on; no pure delay")
    Params = PumpDynamicsParams

    def configure_pump(self, pump) -> None:
        pump.natural_frequency = self.params.natural_frequency
        pump.damping_ratio = self.params.damping_ratio


EFFECT = PumpDisplacementDynamics
