"""valve_dead_time: a pure delay between the command and the spool (solenoid pull-in,
manual operation): ``U_in(t) = U_cmd(t - T_d)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class DeadTimeParams(ParamSet):
    dead_time: float = param(0.05, "s", "delay of the command", lo=0.0, hi=2.0)


class ValveDeadTime(Effect):
    name = "valve_dead_time"
    target = "valve"
    explanation = "the valve answers the command late (solenoid pull-in, switching delay)"
    signature = "the whole response shifted later by a constant time after each command"
    Params = DeadTimeParams
    stepped_params = ("dead_time",)  # physics.valve: round(T_d / h) steps of the ring

    def configure_valve(self, valve) -> None:
        valve.dead_time = self.params.dead_time


EFFECT = ValveDeadTime
