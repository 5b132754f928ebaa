"""valve_time_constant: the spool's real response, slower than seed 000's 0.1 ms.

``dU/dt = (U_in - U)/tau`` with the solenoid valve's tau (typically 10-50 ms).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class ValveTauParams(ParamSet):
    time_constant: float = param(0.03, "s", "spool time constant", lo=1e-4, hi=1.0)


class ValveTimeConstant(Effect):
    name = "valve_time_constant"
    target = "valve"
    explanation = "solenoid and spool inertia: the valve opens over tens of milliseconds"
    signature = "slower pressure build-up and start of motion after each command step"
    Params = ValveTauParams

    def configure_valve(self, valve) -> None:
        valve.tau = self.params.time_constant


EFFECT = ValveTimeConstant
