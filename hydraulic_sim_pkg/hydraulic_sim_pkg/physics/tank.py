"""Tank (reservoir): a constant-pressure source/sink.

Port ``T``: ``p = p_tank`` whatever the flow; from the TLM boundary law ``p = c - Zc*q``,
the flow into the tank is ``q = (c - p_tank) / Zc``. Capacitive in Hopsan's terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..units import P_ATM
from .component import PORT, Component
from .jit import JIT, kernel
from .layout import layout, pack, param_layout
from .params import ParamSet, positive


@dataclass(frozen=True)
class TankParams(ParamSet):
    section = "tank"
    pressure: float = positive(P_ATM, "Pa", "absolute tank pressure")


TANK = param_layout("TankRow", TankParams)
TANK_STATE = layout("TankState", ("volume_in",))
TANK_OUT = layout("TankOut", ("q",))
#: port signals :func:`tank_step` sets to an output, to the bit (recorded once)
TANK_PORT_OUT = {"T.f": "q"}


def tank_step(pt: np.ndarray, i: int, prm: np.ndarray, st: np.ndarray, out: np.ndarray,
              h: float) -> None:
    """One exchange step of the tank at port row ``i``: ``p = p_tank``, ``q = (c - p)/Zc``."""
    p_tank = prm[TANK.pressure]
    q = (pt[i, PORT.c] - p_tank) / pt[i, PORT.zc] if pt[i, PORT.connected] > 0.0 else 0.0
    pt[i, PORT.e] = p_tank
    pt[i, PORT.f] = q
    st[TANK_STATE.volume_in] += q * h
    out[TANK_OUT.q] = q


if JIT:
    tank_step = kernel(tank_step)


class Tank(Component):
    kind = "tank"
    Params = TankParams

    def __init__(self, name: str, params: TankParams) -> None:
        super().__init__(name)
        self.p = params
        self.port = self.add_port("T", "hydraulic", "return to tank")
        self.param_row = pack(TANK, params)
        self.state_row = pack(TANK_STATE, volume_in=0.0)
        self._out = np.zeros(len(TANK_OUT))

    #: oil received since the start [m^3]
    volume_in = property(lambda self: float(self.state_row[TANK_STATE.volume_in]),
                         lambda self, x: self.state_row.__setitem__(TANK_STATE.volume_in, x))

    def initialize(self, t0: float) -> None:
        self.port.e = self.p.pressure
        self.port.f = 0.0
        self.outputs["q"] = 0.0

    def step(self, t: float, h: float) -> None:
        pt = self.ports_in()
        tank_step(pt, 0, self.param_row, self.state_row, self._out, h)
        self.ports_out()
        self.outputs["q"] = float(self._out[TANK_OUT.q])
