"""Transmission lines: the couplings between components (TLM).

Hydraulic hose, lossless (Krus, Jansson and Palmberg; Hopsan ``HydraulicTLMlossless``):

    a   = sqrt(Be_eff / rho)                speed of sound [m/s]
    Zc  = rho * a / A_line                  characteristic impedance [Pa s/m^3]
    T   = L / a                             transit time [s]
    c1(t) = p2(t - T) - Zc * q2(t - T),     p1 = c1 - Zc * q1     (q positive into the component)

and the same with 1 and 2 exchanged. The transit time becomes the communication delay between
the two components, an integer number ``n`` of exchange steps ``h``: ``n = max(1, round(T/h))``.
When the hose is shorter than ``a*h`` the delay is lengthened to one step and the line holds
``A_line * a * n*h`` of oil instead of ``A_line * L`` (its capacitance ``n*h/Zc``); this is the
usual TLM trade and is reported by :meth:`Hose.summary`.

Mechanical rod link: the same law for force and velocity, with ``Zc = A_rod * sqrt(E * rho)``
(a steel rod as an elastic wave guide) and ``T = L / sqrt(E / rho)``; lengthened to ``n*h`` in
the same way, which makes the link's stiffness ``Zc / (n*h)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .component import Port


@dataclass
class Line:
    """A lossless TLM line between two ports, with a delay of ``delay_steps`` exchange steps."""

    name: str
    zc: float
    delay_steps: int
    physical_delay: float

    def __post_init__(self) -> None:
        if not (self.zc > 0.0 and math.isfinite(self.zc)):
            raise ValueError(f"line {self.name}: characteristic impedance must be > 0")
        if self.delay_steps < 1:
            raise ValueError(f"line {self.name}: delay must be at least one exchange step")

    def attach(self, end_a: Port, end_b: Port, initial_effort: float) -> None:
        """Set both ends' impedance and a quiescent initial state (e = p0, f = 0)."""
        for port in (end_a, end_b):
            port.zc = self.zc
            port.c = initial_effort
            port.e = initial_effort
            port.f = 0.0
            port.connected = True


def hose(name: str, length: float, bore: float, density: float, bulk_modulus: float,
         exchange_step: float) -> Line:
    """A hydraulic hose of ``length`` [m] and inner diameter ``bore`` [m]."""
    if length <= 0.0 or bore <= 0.0:
        raise ValueError(f"hose {name}: length and bore must be > 0 (got {length}, {bore})")
    a = math.sqrt(bulk_modulus / density)
    area = math.pi * bore * bore / 4.0
    zc = density * a / area
    t_phys = length / a
    n = max(1, round(t_phys / exchange_step))
    return Line(name, zc, n, t_phys)


def rod_link(name: str, length: float, diameter: float, exchange_step: float,
             youngs_modulus: float = 210e9, density: float = 7850.0) -> Line:
    """A steel rod as a mechanical TLM link."""
    if length <= 0.0 or diameter <= 0.0:
        raise ValueError(f"rod {name}: length and diameter must be > 0")
    area = math.pi * diameter * diameter / 4.0
    zc = area * math.sqrt(youngs_modulus * density)
    t_phys = length / math.sqrt(youngs_modulus / density)
    n = max(1, round(t_phys / exchange_step))
    return Line(name, zc, n, t_phys)
