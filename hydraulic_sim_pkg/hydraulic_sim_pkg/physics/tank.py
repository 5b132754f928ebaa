"""Tank (reservoir): a constant-pressure source/sink.

Port ``T``: ``p = p_tank`` whatever the flow; from the TLM boundary law ``p = c - Zc*q``,
the flow into the tank is ``q = (c - p_tank) / Zc``. Capacitive in Hopsan's terms.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..units import P_ATM
from .component import Component
from .params import ParamSet, positive


@dataclass(frozen=True)
class TankParams(ParamSet):
    section = "tank"
    pressure: float = positive(P_ATM, "Pa", "absolute tank pressure")


class Tank(Component):
    kind = "tank"
    Params = TankParams

    def __init__(self, name: str, params: TankParams) -> None:
        super().__init__(name)
        self.p = params
        self.port = self.add_port("T", "hydraulic", "return to tank")
        self.volume_in = 0.0  # m^3 received since start

    def initialize(self, t0: float) -> None:
        self.port.e = self.p.pressure
        self.port.f = 0.0
        self.outputs["q"] = 0.0

    def step(self, t: float, h: float) -> None:
        port = self.port
        q = (port.c - self.p.pressure) / port.zc if port.connected else 0.0
        port.e = self.p.pressure
        port.f = q
        self.volume_in += q * h
        self.outputs["q"] = q
