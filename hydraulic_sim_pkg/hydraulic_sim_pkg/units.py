"""Unit conversions at the edges. Inside, everything is SI: Pa, m^3/s, m, m^2, N, s, K.

Every conversion to or from an engineering unit goes through this module, so a factor
appears once. ``to_si(value, unit)`` and ``from_si(value, unit)`` take the unit as written in
files and on the command line (case-insensitive aliases such as ``l/min``, ``L/min``, ``lpm``).
"""

from __future__ import annotations

from typing import Final

import numpy as np

BAR: Final = 1.0e5  # Pa
PSI: Final = 6894.757293168  # Pa
LPM: Final = 1.0e-3 / 60.0  # m^3/s per L/min
MM: Final = 1.0e-3  # m
G: Final = 9.80665  # m/s^2, standard gravity
P_ATM: Final = 101325.0  # Pa
ZERO_CELSIUS: Final = 273.15  # K

# unit as written -> (SI unit, scale, offset): si = value * scale + offset
_UNITS: Final[dict[str, tuple[str, float, float]]] = {
    "pa": ("Pa", 1.0, 0.0),
    "kpa": ("Pa", 1.0e3, 0.0),
    "mpa": ("Pa", 1.0e6, 0.0),
    "gpa": ("Pa", 1.0e9, 0.0),
    "bar": ("Pa", BAR, 0.0),
    "mbar": ("Pa", 1.0e2, 0.0),
    "psi": ("Pa", PSI, 0.0),
    # explicit gauge (g) / absolute (a) marks, as logger files write them; same factor
    "barg": ("Pa", BAR, 0.0),
    "bar(g)": ("Pa", BAR, 0.0),
    "bara": ("Pa", BAR, 0.0),
    "bar(a)": ("Pa", BAR, 0.0),
    "barabs": ("Pa", BAR, 0.0),
    "psig": ("Pa", PSI, 0.0),
    "psia": ("Pa", PSI, 0.0),
    "pa(a)": ("Pa", 1.0, 0.0),
    "m^3/s": ("m^3/s", 1.0, 0.0),
    "m3/s": ("m^3/s", 1.0, 0.0),
    "l/min": ("m^3/s", LPM, 0.0),
    "lpm": ("m^3/s", LPM, 0.0),
    "l/s": ("m^3/s", 1.0e-3, 0.0),
    "gpm": ("m^3/s", 3.785411784e-3 / 60.0, 0.0),
    "m": ("m", 1.0, 0.0),
    "cm": ("m", 1.0e-2, 0.0),
    "mm": ("m", MM, 0.0),
    "in": ("m", 0.0254, 0.0),
    "m/s": ("m/s", 1.0, 0.0),
    "mm/s": ("m/s", MM, 0.0),
    "n": ("N", 1.0, 0.0),
    "kn": ("N", 1.0e3, 0.0),
    "s": ("s", 1.0, 0.0),
    "ms": ("s", 1.0e-3, 0.0),
    "µs": ("s", 1.0e-6, 0.0),
    "μs": ("s", 1.0e-6, 0.0),
    "us": ("s", 1.0e-6, 0.0),
    "min": ("s", 60.0, 0.0),
    "h": ("s", 3600.0, 0.0),
    "k": ("K", 1.0, 0.0),
    "°c": ("K", 1.0, ZERO_CELSIUS),
    "c": ("K", 1.0, ZERO_CELSIUS),
    "degc": ("K", 1.0, ZERO_CELSIUS),
    "°f": ("K", 5.0 / 9.0, ZERO_CELSIUS - 32.0 * 5.0 / 9.0),
    "f": ("K", 5.0 / 9.0, ZERO_CELSIUS - 32.0 * 5.0 / 9.0),
    "v": ("V", 1.0, 0.0),
    "ma": ("A", 1.0e-3, 0.0),
    "a": ("A", 1.0, 0.0),
    "%": ("1", 0.01, 0.0),
    "1": ("1", 1.0, 0.0),
    "": ("1", 1.0, 0.0),
    "rpm": ("rad/s", 2.0 * np.pi / 60.0, 0.0),
    "1/min": ("rad/s", 2.0 * np.pi / 60.0, 0.0),
    "hz": ("Hz", 1.0, 0.0),
    "khz": ("Hz", 1.0e3, 0.0),
    "l/h": ("m^3/s", 1.0e-3 / 3600.0, 0.0),
}


def _lookup(unit: str) -> tuple[str, float, float]:
    key = unit.strip().lower().replace(" ", "").replace("³", "^3")
    if key not in _UNITS:
        known = ", ".join(sorted({k for k in _UNITS if k}))
        raise KeyError(f"unknown unit {unit!r} (known: {known})")
    return _UNITS[key]


def is_known(unit: str) -> bool:
    """True when ``unit`` can be converted to SI."""
    try:
        _lookup(unit)
    except KeyError:
        return False
    return True


def si_unit(unit: str) -> str:
    """The SI unit that ``unit`` converts to (``'bar'`` -> ``'Pa'``)."""
    return _lookup(unit)[0]


def to_si(value, unit: str):
    """Convert ``value`` (float or array) from ``unit`` to SI."""
    _, scale, offset = _lookup(unit)
    return value * scale + offset


def from_si(value, unit: str):
    """Convert ``value`` (float or array) from SI to ``unit``."""
    _, scale, offset = _lookup(unit)
    return (value - offset) / scale


def bar(p_pa):
    """Pa -> bar."""
    return p_pa / BAR


def lpm(q_m3s):
    """m^3/s -> L/min."""
    return q_m3s / LPM
