"""The rig as plain SI numbers, read from the project's rig YAML with ``yaml`` alone.

The truth generator shares no code with the model: this module has its own small unit
parser and its own fluid-property laws, and reads only the physical parameters (the rig
YAML is the one thing both sides are allowed to share, as a real rig's data sheet is).

Fluid properties at the run temperature (own choices, textbook forms):

- density, linear thermal expansion: ``rho = rho_ref * (1 - 7e-4 (T - T_ref))``
- kinematic viscosity, exponential (Reynolds) law with a VG 68 mineral-oil slope near
  40 C: ``nu = nu_ref * exp(-0.04 (T - T_ref))`` (the model uses the Walther/ASTM D341 form;
  the two differ by well under 1 % over the 2 K of the thesis run)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

P_ATM = 101325.0  # Pa, standard atmosphere (gauge readings are relative to it)
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
_SCALE = {  # unit -> (factor, offset) to SI
    "": (1.0, 0.0), "pa": (1.0, 0.0), "kpa": (1e3, 0.0), "mpa": (1e6, 0.0), "gpa": (1e9, 0.0),
    "bar": (1e5, 0.0), "mbar": (1e2, 0.0), "psi": (6894.757, 0.0),
    "m": (1.0, 0.0), "cm": (1e-2, 0.0), "mm": (1e-3, 0.0), "um": (1e-6, 0.0),
    "s": (1.0, 0.0), "ms": (1e-3, 0.0), "us": (1e-6, 0.0),
    "rpm": (2.0 * math.pi / 60.0, 0.0), "rad/s": (1.0, 0.0), "hz": (1.0, 0.0),
    "k": (1.0, 0.0), "°c": (1.0, 273.15), "degc": (1.0, 273.15), "c": (1.0, 273.15),
    "l/min": (1e-3 / 60.0, 0.0), "m^3/s": (1.0, 0.0), "m^3": (1.0, 0.0), "l": (1e-3, 0.0),
    "cm^3": (1e-6, 0.0), "m^2": (1.0, 0.0), "mm^2": (1e-6, 0.0),
    "v": (1.0, 0.0), "n": (1.0, 0.0), "kn": (1e3, 0.0), "kg": (1.0, 0.0), "deg": (1.0, 0.0),
    "kg/m^3": (1.0, 0.0), "m^2/s": (1.0, 0.0), "cst": (1e-6, 0.0), "n s/m": (1.0, 0.0),
}


class RigSpecError(ValueError):
    """A value in the rig YAML that this reader cannot use (names file and key)."""


def si(value: Any, where: str = "?") -> float:
    """A config value in SI: a number, or a string ``"<number> <unit> [gauge]"``."""
    if isinstance(value, bool):
        raise RigSpecError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise RigSpecError(f"{where}: expected a number or '<number> <unit>', got {value!r}")
    m = _NUMBER.match(value)
    if not m:
        raise RigSpecError(f"{where}: cannot read {value!r} as '<number> <unit>'")
    number, unit = float(m.group(1)), m.group(2).strip().lower()
    gauge = unit.endswith(" gauge") or unit == "gauge"
    unit = unit.removesuffix("gauge").strip()
    if unit not in _SCALE:
        raise RigSpecError(f"{where}: unknown unit {unit!r} in {value!r}")
    factor, offset = _SCALE[unit]
    out = number * factor + offset
    return out + P_ATM if gauge else out


@dataclass
class Hose:
    length: float  # m
    bore: float  # m

    @property
    def area(self) -> float:
        return math.pi * self.bore**2 / 4.0

    @property
    def volume(self) -> float:
        return self.area * self.length


@dataclass
class RigSpec:
    """The thesis_ident rig: pump with relief, 4/3 valve, four hoses, cylinder, sensors."""

    source: str
    duration: float
    # fluid at the run temperature
    density: float
    kinematic_viscosity: float
    bulk_modulus: float
    temperature: float
    # command: piecewise constant (times [s], values [V])
    command_times: list[float]
    command_values: list[float]
    # pump
    pump_flow: float  # m^3/s at full speed (displacement * speed * eta_v)
    relief_pressure: float  # Pa absolute
    relief_gradient: float  # m^3/(s Pa)
    pump_start: float  # s
    pump_ramp: float  # s
    tank_pressure: float  # Pa absolute
    # valve
    flow_coefficient: float  # m^3/(s V Pa^0.5)
    spool_time_constant: float  # s
    max_command: float  # V
    # cylinder
    area_a: float
    area_b: float
    stroke: float
    dead_volume_a: float
    dead_volume_b: float
    mass: float
    angle: float  # deg
    initial_pressure: float  # Pa absolute
    initial_position: float
    load_force: float
    # hoses
    hose_p: Hose
    hose_t: Hose
    hose_a: Hose
    hose_b: Hose
    # friction and effects enabled in the config (name -> params)
    enabled: dict[str, dict[str, Any]] = field(default_factory=dict)
    sensor_noise: float = 0.05e5  # Pa
    sample_rate: float = 1.0e4  # Hz
    pump_speed: float = 150.8  # rad/s (the pi form's flow ripple)

    @property
    def dynamic_viscosity(self) -> float:
        return self.density * self.kinematic_viscosity


def _get(d: dict, key: str, default: Any, where: str) -> float:
    return si(d.get(key, default), f"{where}.{key}")


def load_rig(path: str | Path) -> RigSpec:
    """Read the rig YAML at ``path`` (the thesis_ident layout: one pump, valve, tank, cylinder,
    hoses P, T, A, B between them)."""
    path = Path(path)
    raw = yaml.safe_load(path.read_text())
    src = str(path)
    comps = raw.get("components") or {}
    by_type: dict[str, tuple[str, dict]] = {}
    for name, entry in comps.items():
        by_type.setdefault(entry.get("type", ""), (name, entry))
    for need in ("command", "fixed_pump", "valve_4_3", "tank", "cylinder"):
        if need not in by_type:
            raise RigSpecError(f"{src}: the truth generator needs a component of type {need}")
    _, cmd = by_type["command"]
    if cmd.get("profile") != "sequence":
        raise RigSpecError(f"{src}: components.command: only the 'sequence' profile is handled")
    _, pump = by_type["fixed_pump"]
    valve_name, valve = by_type["valve_4_3"]
    tank_name, tank = by_type["tank"]
    cyl_name, cyl = by_type["cylinder"]
    pump_name = by_type["fixed_pump"][0]
    fl = raw.get("fluid") or {}
    t_ref = _get(fl, "reference_temperature", 313.15, "fluid")
    t_run = _get(fl, "temperature", 311.15, "fluid")
    rho = _get(fl, "density", 851.8, "fluid") * (1.0 - 7.0e-4 * (t_run - t_ref))
    nu = _get(fl, "kinematic_viscosity", 6.83e-5, "fluid") * math.exp(-0.04 * (t_run - t_ref))
    hoses: dict[tuple[str, str], Hose] = {}
    for i, ln in enumerate(raw.get("lines") or []):
        a, b = ln["from"], ln["to"]
        hoses[(a, b)] = Hose(si(ln.get("length", 1.0), f"lines[{i}].length"),
                             si(ln.get("bore", 0.012), f"lines[{i}].bore"))

    def hose(end1: str, end2: str) -> Hose:
        for (a, b), h in hoses.items():
            if {a, b} == {end1, end2}:
                return h
        raise RigSpecError(f"{src}: no hose between {end1} and {end2}")

    sensor = by_type.get("pressure_transducer", ("", {}))[1]
    disp = _get(pump, "displacement", 7.5e-6, "pump")
    speed = _get(pump, "speed", 150.8, "pump")
    enabled = {k: {kk: vv for kk, vv in (v or {}).items() if kk != "enabled"}
               for k, v in (raw.get("effects") or {}).items() if (v or {}).get("enabled")}
    return RigSpec(
        source=src,
        duration=_get(raw, "duration", 10.0, "duration"),
        density=rho, kinematic_viscosity=nu, bulk_modulus=_get(fl, "bulk_modulus", 900e6, "fluid"),
        temperature=t_run,
        command_times=[si(t, "command.times") for t in cmd["times"]],
        command_values=[si(v, "command.values") for v in cmd["values"]],
        pump_flow=disp * speed / (2.0 * math.pi) * _get(pump, "volumetric_efficiency", 1.0,
                                                          "pump"),
        relief_pressure=_get(pump, "relief_pressure", 200e5 + P_ATM, "pump"),
        relief_gradient=_get(pump, "relief_gradient", 1e-9, "pump"),
        pump_start=_get(pump, "start_time", 0.0, "pump"),
        pump_ramp=_get(pump, "ramp_time", 0.05, "pump"),
        tank_pressure=_get(tank, "pressure", P_ATM, "tank"),
        flow_coefficient=_get(valve, "flow_coefficient", 7e-8, "valve"),
        spool_time_constant=_get(valve, "time_constant", 1e-4, "valve"),
        max_command=_get(valve, "max_command", 10.0, "valve"),
        area_a=_get(cyl, "area_a", 5.027e-3, "cylinder"),
        area_b=_get(cyl, "area_b", 3.063e-3, "cylinder"),
        stroke=_get(cyl, "stroke", 0.4, "cylinder"),
        dead_volume_a=_get(cyl, "dead_volume_a", 8e-4, "cylinder"),
        dead_volume_b=_get(cyl, "dead_volume_b", 8e-4, "cylinder"),
        mass=_get(cyl, "mass", 30.0, "cylinder"),
        angle=_get(cyl, "angle", 0.0, "cylinder"),
        initial_pressure=_get(cyl, "initial_pressure", P_ATM, "cylinder"),
        initial_position=_get(cyl, "initial_position", 0.0, "cylinder"),
        load_force=_get(cyl, "load_force", 0.0, "cylinder"),
        hose_p=hose(f"{pump_name}.P", f"{valve_name}.P"),
        hose_t=hose(f"{valve_name}.T", f"{tank_name}.T"),
        hose_a=hose(f"{valve_name}.A", f"{cyl_name}.A"),
        hose_b=hose(f"{valve_name}.B", f"{cyl_name}.B"),
        enabled=enabled,
        sensor_noise=_get(sensor, "noise_std", 0.05e5, "sensor"),
        sample_rate=_get(sensor, "sample_rate", 1e4, "sensor"),
        pump_speed=speed,
    )
