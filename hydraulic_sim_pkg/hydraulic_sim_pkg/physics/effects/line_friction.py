"""line_friction: laminar wall friction in the hoses, steady and frequency dependent.

The law and its sources are in ``physics.line`` (module docstring, "Laminar wall friction"):
each hose gets the steady Hagen-Poiseuille resistance ``R = f_R * 128 mu L / (pi d^4)`` as
``R/2`` at each end of its TLM core (steady drop ``R Q`` exactly), and a passive first-order
filter on its waves (Krus, Jansson and Palmberg 1994) that adds ``f_F`` times the part of the
laminar attenuation at the line's first quarter-wave frequency that the steady resistance
does not give (Brown 1962). With ``f_R = f_F = 1`` it is laminar flow of the run's oil
(viscosity at the run temperature, ``physics.fluid``) in a smooth hose of the configured bore;
``f_R > 1`` stands for fittings, bends and couplings on the way.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamSet, param
from .base import Effect


@dataclass(frozen=True)
class LineFrictionParams(ParamSet):
    resistance_factor: float = param(1.0, "-", "factor on the steady laminar resistance "
                                     "128 mu L / (pi d^4) of every hose", lo=0.1, hi=10.0)
    frequency_factor: float = param(1.0, "-", "factor on the frequency-dependent part of the "
                                    "laminar wall friction (0: steady resistance only)",
                                    lo=0.0, hi=3.0)


class LineFriction(Effect):
    name = "line_friction"
    target = "hose"
    explanation = ("viscous wall friction in the hoses: a pressure drop along each hose "
                   "and damped water hammer")
    signature = ("pressure drop between pump, valve and cylinder growing with flow; line "
                 "ringing after valve switches and end stops decaying within a few periods")
    Params = LineFrictionParams
    fit_params = ("resistance_factor", "frequency_factor")
    #: every hose has it; a lossless line model lacks it on any rig (Effect.structural)
    structural = True

    def hose_friction(self) -> tuple[float, float]:
        """(resistance_factor, frequency_factor) for ``physics.line.hose``."""
        return self.params.resistance_factor, self.params.frequency_factor


EFFECT = LineFriction
