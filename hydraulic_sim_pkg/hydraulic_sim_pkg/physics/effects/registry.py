"""The effect registry: built-in effects plus those that users add through entry points.

A third-party package adds an effect by declaring, in its ``pyproject.toml``::

    [project.entry-points."hydraulic_sim.effects"]
    my_effect = "my_package.my_module:MyEffect"

where ``MyEffect`` subclasses :class:`~hydraulic_sim_pkg.physics.effects.base.Effect`. It is
then switched on in a rig YAML like any built-in one (``effects: {my_effect: {enabled: true}}``)
and becomes a candidate of ``hydrig diagnose``.
"""

from __future__ import annotations

import importlib
from functools import cache
from importlib.metadata import entry_points

from ...errors import ConfigError
from .base import Effect

ENTRY_POINT_GROUP = "hydraulic_sim.effects"

# name -> module (inside this package) that defines it; one effect per module
_BUILTIN = {
    "coulomb_friction": "friction_coulomb",
    "viscous_friction": "friction_viscous",
    "stribeck_friction": "friction_stribeck",
    "lugre_friction": "friction_lugre",
    "seal_pressure_friction": "friction_seal_pressure",
    "internal_leakage": "leakage_internal",
    "external_leakage": "leakage_external",
    "pump_volumetric_efficiency": "pump_volumetric_efficiency",
    "pump_dead_time": "pump_dead_time",  # variable_pump (seed 004)
    "pump_displacement_dynamics": "pump_displacement_dynamics",
    "valve_time_constant": "valve_time_constant",
    "valve_dead_time": "valve_dead_time",
    "valve_overlap": "valve_overlap",
    "entrained_air": "entrained_air",
    "hose_compliance": "hose_compliance",
    "line_friction": "line_friction",
    "telescopic_coupling": "telescopic_coupling",
    "end_cushion": "end_cushion",
    "sensor_offset": "sensor_offset",
    "sensor_gain": "sensor_gain",
    "sensor_lag": "sensor_lag",
    "oil_temperature": "oil_temperature",
}
#: names of the effects shipped with this package (the rest come from entry points)
BUILTIN = frozenset(_BUILTIN)


@cache
def available() -> dict[str, type[Effect]]:
    """name -> class of every registered effect (built-in first, then entry points)."""
    out: dict[str, type[Effect]] = {}
    for name, modname in _BUILTIN.items():
        mod = importlib.import_module(f"{__package__}.{modname}")
        cls = mod.EFFECT
        if cls.name != name:
            raise RuntimeError(f"{modname}: EFFECT.name is {cls.name!r}, expected {name!r}")
        out[name] = cls
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        cls = ep.load()
        if not (isinstance(cls, type) and issubclass(cls, Effect)):
            raise ConfigError(f"entry point {ep.name} = {ep.value} is not an Effect subclass",
                              key=ENTRY_POINT_GROUP)
        if ep.name in out and out[ep.name] is not cls:
            raise ConfigError(f"entry point {ep.name} clashes with a registered effect",
                              key=ENTRY_POINT_GROUP)
        out[ep.name] = cls
    return out


def get(name: str, *, source: str | None = None) -> type[Effect]:
    effects = available()
    if name not in effects:
        raise ConfigError(f"unknown effect '{name}'; registered: {', '.join(sorted(effects))}",
                          source=source, key=f"effects.{name}")
    return effects[name]
