"""The effect registry: built-in effects plus those that users add through entry points.

A third-party package adds an effect by declaring, in its ``pyproject.toml``::

    [project.entry-points."hydraulic_sim.effects"]
    my_effect = "my_package.my_module:MyEffect"

where ``MyEffect`` subclasses :class:`~hydraulic_sim_pkg.physics.effects.base.Effect`. It is
then switched on in a rig YAML like any built-in one (``effects: {my_effect: {enabled: true}}``)
and becomes a candidate of ``hydrig diagnose``.

An effect in a single file (such as the one ``hydrig diagnose --propose`` writes) is
registered without installing it by :func:`load_file`, or by naming the file in the
environment variable ``HYDRIG_EFFECT_FILES`` (several separated by ``os.pathsep``).
Registered inside ``with scope():``, it is registered for that block only (the proposal's
trial effects: a later diagnosis in the same process does not take them for candidates).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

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
    "chamber_air": "chamber_air",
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
_FILE_MODULE = "hydrig_effect_file_"  # module name prefix of an effect file
#: effects registered at run time (:func:`register`, :func:`load_file`)
_REGISTERED: dict[str, type[Effect]] = {}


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
    from importlib.metadata import entry_points  # (~20 ms: only when scanning)

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        cls = ep.load()
        if not (isinstance(cls, type) and issubclass(cls, Effect)):
            raise ConfigError(f"entry point {ep.name} = {ep.value} is not an Effect subclass",
                              key=ENTRY_POINT_GROUP)
        if ep.name in out and out[ep.name] is not cls:
            raise ConfigError(f"entry point {ep.name} clashes with a registered effect",
                              key=ENTRY_POINT_GROUP)
        out[ep.name] = cls
    for path in filter(None, os.environ.get("HYDRIG_EFFECT_FILES", "").split(os.pathsep)):
        cls = _import_file(path)
        out.setdefault(cls.name, cls)
    for name, cls in _REGISTERED.items():
        out.setdefault(name, cls)
    return out


def _import_file(path: str | Path) -> type[Effect]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"effect file {path} does not exist", key="HYDRIG_EFFECT_FILES")
    spec = importlib.util.spec_from_file_location(f"{_FILE_MODULE}{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while it is built
    spec.loader.exec_module(mod)
    cls = getattr(mod, "EFFECT", None)
    if not (isinstance(cls, type) and issubclass(cls, Effect) and cls.name):
        raise ConfigError(f"{path}: EFFECT is not a named Effect subclass", source=str(path))
    return cls


def register(cls: type[Effect]) -> type[Effect]:
    """Register ``cls`` for this process (a built-in or installed one of the same name wins)."""
    if cls.name in BUILTIN:
        raise ConfigError(f"effect {cls.name} clashes with a built-in effect", key=cls.name)
    _REGISTERED[cls.name] = cls
    available.cache_clear()
    return cls


@contextmanager
def scope() -> Iterator[None]:
    """Effects registered (:func:`register`, :func:`load_file`) inside the block are
    unregistered at its end, and the modules of the files it loaded are dropped; those
    registered before it stay."""
    before = dict(_REGISTERED)
    modules = {k for k in sys.modules if k.startswith(_FILE_MODULE)}
    try:
        yield
    finally:
        _REGISTERED.clear()
        _REGISTERED.update(before)
        for k in [k for k in sys.modules if k.startswith(_FILE_MODULE) and k not in modules]:
            del sys.modules[k]
        available.cache_clear()


def load_file(path: str | Path) -> type[Effect]:
    """Import the effect module at ``path`` (its ``EFFECT`` class) and register it."""
    return register(_import_file(path))


def get(name: str, *, source: str | None = None) -> type[Effect]:
    """The class of effect ``name``. A built-in is imported alone: the scan of every
    installed distribution's entry points and the import of every other effect module
    (:func:`available`) were a tenth of a warm ``hydrig simulate``'s start-up, and no
    registered effect can replace a built-in (an installed one of the same name is refused
    by :func:`available`, which ``hydrig effects`` and the diagnosis call)."""
    if name in _BUILTIN:
        cls = importlib.import_module(f"{__package__}.{_BUILTIN[name]}").EFFECT
        if cls.name != name:
            raise RuntimeError(f"{_BUILTIN[name]}: EFFECT.name is {cls.name!r}, expected "
                               f"{name!r}")
        return cls
    effects = available()
    if name not in effects:
        hint = ("; an effect file written by hydrig diagnose --propose is registered by "
                "naming it in HYDRIG_EFFECT_FILES") if name.startswith("proposed") else ""
        raise ConfigError(f"unknown effect '{name}'; registered: {', '.join(sorted(effects))}"
                          + hint,
                          source=source, key=f"effects.{name}")
    return effects[name]
