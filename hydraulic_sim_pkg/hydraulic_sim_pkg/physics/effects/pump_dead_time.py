"""pump_dead_time: the pump's displacement answers its command late (seed 004, eq. 1).

The stroking of a variable-displacement pump goes through its control valve and the swash
plate's servo piston, and seed 004 measured a transport delay before the displacement
starts to follow a command step:

    D(s) = exp(-T_d s) / ((s/w_n)^2 + 2 zeta (s/w_n) + 1) * D_cmd(s),   T_d = 0.06-0.08 s

This effect sets T_d of the ``variable_pump`` it acts on (replacing the pump's own
``dead_time``); a fraction of an exchange step is interpolated (``physics.variable_pump``).
In a pressure or flow loop the delay shows as a later rise after a set-point step and as
the phase lag that limits the loop's bandwidth.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class PumpDeadTimeParams(ParamSet):
    dead_time: float = param(0.07, "s", "delay T_d from command to displacement (seed 004: "
                             "0.06-0.08 s)", lo=0.0, hi=0.5)


class PumpDeadTime(Effect):
    name = "pump_dead_time"
    target = "variable_pump"
    explanation = ("the pump's displacement starts to follow its command late (control "
                   "valve and swash-plate servo)")
    signature = ("the pressure or flow answers each controller command later by a constant "
                 "time; a closed loop rings at a lower frequency")
    Params = PumpDeadTimeParams

    def configure_pump(self, pump) -> None:
        pump.dead_time = self.params.dead_time


EFFECT = PumpDeadTime
