"""Build a rig (components, lines, signals, effects) from a :class:`RigConfig`.

The builder is the one place that turns config mappings into objects, so the in-process
runner and every ROS node build the same rig from the same file and then step their own part.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError
from ..physics import line as tlm
from ..physics.component import Component, Port
from ..physics.effects import registry
from ..physics.effects.base import TARGET_TYPES, Effect
from ..physics.fluid import Fluid, FluidParams, fluid_from_params
from ..units import P_ATM
from .config import RigConfig

# component type -> (module under physics/, class); a module is imported only when a config
# uses its type (the seed 004 controllers pull in scipy.signal, seconds of start-up)
_COMPONENT_TYPES = {
    "command": ("command", "CommandSource"),
    "fixed_pump": ("pump", "FixedPump"),
    "valve_4_3": ("valve", "DirectionalValve43"),
    "tank": ("tank", "Tank"),
    "cylinder": ("cylinder", "Cylinder"),
    "telescopic_cylinder": ("telescopic", "TelescopicCylinder"),
    "pressure_transducer": ("transducer", "PressureTransducer"),
    "impact": ("impact", "ImpactLoad"),
    "ram_cylinder": ("ram_cylinder", "RamCylinder"),  # seed 003
    "tube": ("tube", "Tube"),
    "variable_pump": ("variable_pump", "VariablePump"),  # seed 004
    "sampled_sensor": ("sampled_sensor", "SampledSensor"),
    "pressure_controller": ("pressure_controller", "PressureController"),
    "flow_controller": ("flow_controller", "FlowController"),
    "emulated_cylinder": ("emulated_cylinder", "EmulatedCylinder"),
}


def _component_type(name: str) -> type[Component]:
    """The class of component type ``name`` (its module imported now)."""
    module, cls = _COMPONENT_TYPES[name]
    return getattr(importlib.import_module(f"..physics.{module}", __package__), cls)


def _component_types() -> dict[str, type[Component]]:
    """Every component type and its class (imports every component module)."""
    return {name: _component_type(name) for name in _COMPONENT_TYPES}


@dataclass
class Connection:
    """A line between two ports."""

    line: tlm.Line
    a: tuple[str, str]  # (component, port)
    b: tuple[str, str]
    kind: str


@dataclass
class Signal:
    """A scalar (one exchange step late) or high-rate (same step) signal between components."""

    src: tuple[str, str]
    dst: tuple[str, str]
    samples: bool = False


@dataclass
class Rig:
    name: str
    config: RigConfig
    fluid: Fluid
    exchange_step: float
    duration: float
    initial_pressure: float
    components: dict[str, Component]
    connections: list[Connection]
    signals: list[Signal]
    effects: list[tuple[Effect, str]] = field(default_factory=list)  # (effect, component)

    def port(self, ref: tuple[str, str]) -> Port:
        return self.components[ref[0]].ports[ref[1]]

    def neighbours(self, name: str) -> set[str]:
        out = {c.b[0] for c in self.connections if c.a[0] == name}
        out |= {c.a[0] for c in self.connections if c.b[0] == name}
        out |= {s.src[0] for s in self.signals if s.dst[0] == name}
        return out


def _ref(text: Any, what: str, source: str, index: int) -> tuple[str, str]:
    if not isinstance(text, str) or text.count(".") != 1:
        raise ConfigError(f"expected 'component.port', got {text!r}", source=source,
                          key=f"{what}[{index}]")
    comp, port = text.split(".")
    return comp, port


def _float(cfg: RigConfig, key: str, default: float, unit: str) -> float:
    from ..physics.params import ParamSpec

    spec = ParamSpec(unit, key, lo=0.0, lo_open=True)
    return float(spec.check(key, cfg.get(key, default), source=cfg.source, key=key))


def build_rig(cfg: RigConfig) -> Rig:
    """Validate ``cfg`` and build every component, line, signal and effect. An invalid value
    that a ``--set`` gave is blamed on that override, not on the file."""
    try:
        return _build_rig(cfg)
    except ConfigError as exc:
        if (item := cfg.override_of(exc.key)) is None:
            raise
        raise ConfigError(exc.message, source=f"--set {item} (over {cfg.source})",
                          key=exc.key) from exc


def _build_rig(cfg: RigConfig) -> Rig:
    src = cfg.source
    if cfg.model != "network":
        raise ConfigError(f"model '{cfg.model}' is not a component network; run it with "
                          "sim.simulate()", source=src, key="model")
    h = _float(cfg, "exchange_step", 1e-3, "s")
    duration = _float(cfg, "duration", 10.0, "s")
    p0 = _float(cfg, "initial_pressure", P_ATM, "Pa")

    # effects first: some act on the fluid or on the hoses
    effects: list[tuple[Effect, str | None]] = []
    for ename, entry in (cfg.get("effects") or {}).items():
        entry = dict(entry or {})
        enabled = entry.pop("enabled", False)
        target = entry.pop("component", None)
        cls = registry.get(ename, source=src)
        # parameters the user does not know: the diagnosis fits them (analysis.diagnose)
        for n in entry.pop("unknown", None) or ():
            if n not in cls.Params.specs():
                raise ConfigError(f"unknown: {ename} has no parameter {n!r}", source=src,
                                  key=f"effects.{ename}.unknown")
        if not isinstance(enabled, bool):
            raise ConfigError(f"enabled must be true or false, got {enabled!r}", source=src,
                              key=f"effects.{ename}.enabled")
        params = cls.Params.from_mapping(entry, source=src, section=f"effects.{ename}")
        if enabled:
            effects.append((cls(params), target))

    fparams = FluidParams.from_mapping(cfg.get("fluid"), source=src, section="fluid")
    for eff, _ in effects:
        if eff.target == "fluid":
            fparams = eff.apply_fluid(fparams)
    fluid = fluid_from_params(fparams)
    for eff, _ in effects:
        eff.fluid = fluid

    comps: dict[str, Component] = {}
    ctypes: dict[str, str] = {}  # component -> its type in the YAML
    for cname, entry in (cfg.get("components") or {}).items():
        if not isinstance(entry, dict) or "type" not in entry:
            raise ConfigError("each component needs a 'type'", source=src,
                              key=f"components.{cname}")
        entry = dict(entry)
        ctype = entry.pop("type")
        ctypes[cname] = ctype
        if ctype not in _COMPONENT_TYPES:
            raise ConfigError(f"unknown component type {ctype!r}; known: "
                              f"{', '.join(sorted(_COMPONENT_TYPES))}", source=src,
                              key=f"components.{cname}.type")
        cls = _component_type(ctype)
        params = cls.Params.from_mapping(entry, source=src, section=f"components.{cname}")
        try:
            comps[cname] = cls.build(cname, params, fluid) if hasattr(cls, "build") else \
                cls(cname, params)
        except ConfigError as exc:
            raise ConfigError(str(exc), source=src, key=f"components.{cname}") from None
        comps[cname].vapour_pressure = fluid.vapour_pressure
    if not comps:
        raise ConfigError("no components", source=src, key="components")

    attached: list[tuple[Effect, str]] = []
    for eff, target in effects:
        if eff.target in ("fluid", "hose"):
            attached.append((eff, eff.target))
            continue
        hosts = eff.hosts or TARGET_TYPES.get(eff.target, (eff.target,))
        names = [target] if target else [n for n in comps if ctypes[n] in hosts]
        if not names:  # a component of the target's kind the effect cannot host: name it
            names = [n for n in comps if ctypes[n] in TARGET_TYPES.get(eff.target, ())][:1]
        if not names or names[0] not in comps:
            raise ConfigError(f"effect {eff.name} acts on a {eff.target}, and the rig has "
                              f"none{f' named {target!r}' if target else ''}", source=src,
                              key=f"effects.{eff.name}")
        if ctypes[names[0]] not in hosts:
            hint = eff.instead.get(ctypes[names[0]])
            raise ConfigError(f"effect {eff.name} does not act on {names[0]!r}, a "
                              f"{ctypes[names[0]]} (it acts on: {', '.join(hosts)})"
                              f"{'; ' + hint.format(component=names[0]) if hint else ''}",
                              source=src, key=f"effects.{eff.name}.component")
        comps[names[0]].attach_effect(eff)
        attached.append((eff, names[0]))

    for eff, _ in attached:  # effects that act beyond their host (entrained_air: the pumps)
        eff.configure_rig(comps)
    hose_effects = [e for e, t in attached if t == "hose"]
    friction = [e.hose_friction() for e in hose_effects if hasattr(e, "hose_friction")]
    fractional = cfg.get("fractional_delays", True)
    if not isinstance(fractional, bool):
        raise ConfigError(f"fractional_delays must be true or false, got {fractional!r}",
                          source=src, key="fractional_delays")
    connections: list[Connection] = []
    used: set[tuple[str, str]] = set()
    for i, entry in enumerate(cfg.get("lines") or []):
        if not isinstance(entry, dict):
            raise ConfigError("expected a mapping", source=src, key=f"lines[{i}]")
        a = _ref(entry.get("from"), "lines", src, i)
        b = _ref(entry.get("to"), "lines", src, i)
        for ref in (a, b):
            if ref[0] not in comps or ref[1] not in comps[ref[0]].ports:
                known = ", ".join(f"{c}.{p}" for c, k in comps.items() for p in k.ports)
                raise ConfigError(f"no port {ref[0]}.{ref[1]} (ports: {known})", source=src,
                                  key=f"lines[{i}]")
            if ref in used:
                raise ConfigError(f"port {ref[0]}.{ref[1]} is connected twice", source=src,
                                  key=f"lines[{i}]")
            used.add(ref)
        kind = entry.get("kind", "hose")
        name = entry.get("name", f"{a[0]}.{a[1]}-{b[0]}.{b[1]}")
        from ..physics.params import ParamSpec

        def num(key: str, default: float, unit: str, _i: int = i, _e: dict = entry) -> float:
            spec = ParamSpec(unit, key, lo=0.0, lo_open=True)
            return float(spec.check(key, _e.get(key, default), source=src,
                                    key=f"lines[{_i}].{key}"))

        pa, pb = comps[a[0]].ports[a[1]], comps[b[0]].ports[b[1]]
        if pa.domain != pb.domain:
            raise ConfigError(f"{a[0]}.{a[1]} is {pa.domain} and {b[0]}.{b[1]} is "
                              f"{pb.domain}", source=src, key=f"lines[{i}]")
        if kind == "hose":
            bore = num("bore", 0.012, "m")
            be = fluid.bulk_modulus
            for eff in hose_effects:
                be = eff.apply_hose_bulk_modulus(be, bore)
            f_r, f_f = friction[0] if friction else (1.0, 1.0)
            try:
                line = tlm.hose(name, num("length", 1.0, "m"), bore, fluid.density, be, h,
                                fractional=fractional,
                                viscosity=fluid.kinematic_viscosity if friction else None,
                                resistance_factor=f_r, frequency_factor=f_f)
            except ValueError as exc:
                raise ConfigError(str(exc), source=src, key=f"lines[{i}]") from None
            init = p0
        elif kind == "rod":
            line = tlm.rod_link(name, num("length", 0.5, "m"), num("diameter", 0.05, "m"), h,
                                fractional=fractional)
            init = 0.0
        else:
            raise ConfigError(f"unknown line kind {kind!r}; hose or rod", source=src,
                              key=f"lines[{i}].kind")
        line.attach(pa, pb, init)
        connections.append(Connection(line, a, b, kind))

    signals: list[Signal] = []
    for i, entry in enumerate(cfg.get("signals") or []):
        s = _ref(entry.get("from"), "signals", src, i)
        d = _ref(entry.get("to"), "signals", src, i)
        for ref in (s, d):
            if ref[0] not in comps:
                raise ConfigError(f"no component {ref[0]!r}", source=src, key=f"signals[{i}]")
        signals.append(Signal(s, d, bool(entry.get("samples", False))))

    for name, comp in comps.items():  # a stepped producer makes whole samples every step
        for key, rate in comp.sample_rate.items():
            n = h * rate
            if not comp.deferrable and (round(n) < 1 or abs(n - round(n)) > 1e-6):
                raise ConfigError(f"{name} samples {key} at {rate:g} Hz, which is not a whole "
                                  f"number of samples per exchange step of {h:g} s (choose "
                                  f"exchange_step as a multiple of {1.0 / rate:g} s)",
                                  source=src, key="exchange_step")
    for sig in signals:
        if sig.samples and sig.src[0] in comps and sig.dst[0] in comps:
            rate_src = comps[sig.src[0]].sample_rate.get(sig.src[1])
            rate_dst = getattr(getattr(comps[sig.dst[0]], "p", None), "sample_rate", None)
            if rate_src and rate_dst and abs(rate_src - rate_dst) > 1e-6 * rate_src:
                raise ConfigError(f"{sig.src[0]}.{sig.src[1]} is sampled at {rate_src:g} Hz "
                                  f"but {sig.dst[0]} expects {rate_dst:g} Hz", source=src,
                                  key="signals")
    rig = Rig(cfg.name, cfg, fluid, h, duration, p0, comps, connections, signals, attached)
    for comp in comps.values():
        comp.initialize(0.0)
    for sig in signals:
        src_c, dst_c = comps[sig.src[0]], comps[sig.dst[0]]
        store = src_c.samples if sig.samples else src_c.outputs
        if sig.src[1] not in store:
            raise ConfigError(f"{sig.src[0]} has no {'sampled ' if sig.samples else ''}output "
                              f"{sig.src[1]!r} (has: {', '.join(store)})", source=src,
                              key="signals")
        inputs = dst_c.input_samples if sig.samples else dst_c.inputs
        if sig.dst[1] not in inputs:
            raise ConfigError(f"{sig.dst[0]} has no input {sig.dst[1]!r} (has: "
                              f"{', '.join(inputs)})", source=src, key="signals")
    return rig
