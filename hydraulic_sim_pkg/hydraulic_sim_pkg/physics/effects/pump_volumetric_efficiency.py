"""pump_volumetric_efficiency: gear-pump slip flow that grows with the delivery pressure.

    Q_out = Q_geo - K_s * (p - p_tank)       eta_v(p) = 1 - K_s (p - p_tank) / Q_geo

given as the efficiency at a rated pressure: ``K_s = (1 - eta_rated) Q_geo / (p_rated - p_tank)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import ParamSet, param, positive
from .base import Effect


@dataclass(frozen=True)
class PumpEfficiencyParams(ParamSet):
    efficiency_at_rated: float = param(0.9, "1", "volumetric efficiency at the rated pressure",
                                       lo=0.3, hi=1.0)
    rated_pressure: float = positive(200e5, "Pa", "rated pressure (gauge)")


class PumpVolumetricEfficiency(Effect):
    name = "pump_volumetric_efficiency"
    target = "pump"
    explanation = "internal slip in the pump: delivered flow falls as the pressure rises"
    signature = "speed falls when the pressure rises; timing drift under load"
    fit_params = ("efficiency_at_rated",)
    complement_params = ("efficiency_at_rated",)  # searched as the slip 1 - eta (log)
    Params = PumpEfficiencyParams

    def configure_pump(self, pump) -> None:
        prm = pump.p
        q_geo = prm.displacement * prm.speed / (2.0 * math.pi) * prm.volumetric_efficiency
        pump.leak_conductance = (1.0 - self.params.efficiency_at_rated) * q_geo / \
            self.params.rated_pressure


EFFECT = PumpVolumetricEfficiency
