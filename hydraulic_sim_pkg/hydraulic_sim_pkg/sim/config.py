"""Rig configs: YAML files that name components, lines, signals and effects.

A config is a net list::

    name: thesis_rig
    exchange_step: 1.0e-3          # s, the TLM exchange step (= the lines' delay)
    duration: 20.0                 # s
    initial_pressure: 1.01325e5    # Pa absolute, every line at rest at t = 0
    fluid: {density: 851.8, bulk_modulus: 900 MPa, temperature: 38 °C}
    components:
      pump: {type: fixed_pump, displacement: 7.5e-6, relief_pressure: 201 bar}
      ...
    lines:
      - {from: pump.P, to: valve.P, kind: hose, length: 2.0, bore: 12 mm}
    signals:
      - {from: command.u, to: valve.command}
      - {from: cylinder.p_a, to: sensor.pressure, samples: true}
    effects:
      coulomb_friction: {enabled: true, component: cylinder, coulomb_force: 400}

Numbers are SI; a string with a unit (``"200 bar"``) is converted at load time. Every value
is checked against its declaration (``physics.params``) when the rig is built, and errors
name the file and the key. ``--set a.b=value`` overrides any key (``apply_overrides``).
"""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..errors import ConfigError

_TOP_KEYS = {"name", "description", "source", "model", "exchange_step", "duration",
             "initial_pressure", "fluid", "components", "lines", "signals", "effects",
             "metrics", "servo", "notes", "fractional_delays",
             "measured_signals"}  # rig signal -> model output, for compare (analysis.cli)


@dataclass
class RigConfig:
    """A parsed config: the raw mapping plus where it came from."""

    raw: dict[str, Any]
    source: str = "<memory>"
    overrides: list[str] = field(default_factory=list)
    set_keys: dict[str, str] = field(default_factory=dict)  # full dotted key -> its --set

    @property
    def name(self) -> str:
        return str(self.raw.get("name", Path(self.source).stem))

    @property
    def model(self) -> str:
        return str(self.raw.get("model", "network"))

    def get(self, key: str, default: Any = None) -> Any:
        return self.raw.get(key, default)

    def enabled_effects(self) -> list[str]:
        return sorted(n for n, d in (self.raw.get("effects") or {}).items()
                      if (d or {}).get("enabled", False))

    def digest(self) -> str:
        """Short hash of the effective config (for the error ledger)."""
        text = json.dumps(self.raw, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def copy(self) -> RigConfig:
        return RigConfig(copy.deepcopy(self.raw), self.source, list(self.overrides),
                         dict(self.set_keys))

    def override_of(self, key: str | None) -> str | None:
        """The ``--set`` item that gave ``key`` (or a mapping above it) its value, if any."""
        while key:
            if key in self.set_keys:
                return self.set_keys[key]
            key = key.rpartition(".")[0]
        return None

    def with_effect(self, name: str, enabled: bool = True, **params: Any) -> RigConfig:
        """A copy with effect ``name`` switched and its parameters set."""
        new = self.copy()
        effects = new.raw.setdefault("effects", {}) or {}
        new.raw["effects"] = effects
        entry = dict(effects.get(name) or {})
        entry["enabled"] = enabled
        entry.update(params)
        effects[name] = entry
        return new

    def dump(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.raw, sort_keys=False))


def load_config(path: str | Path, overrides: list[str] | None = None) -> RigConfig:
    """Read a rig YAML; ``overrides`` are ``dotted.key=value`` strings (YAML values)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("no such config file", source=str(path))
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"not valid YAML{where}: {getattr(exc, 'problem', exc)}",
                          source=str(path)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not UTF-8 text ({exc})", source=str(path)) from None
    if not isinstance(raw, dict):
        raise ConfigError("expected a mapping at the top level", source=str(path))
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f"unknown top-level key(s) {', '.join(unknown)}; known: "
                          f"{', '.join(sorted(_TOP_KEYS))}", source=str(path))
    cfg = RigConfig(raw, str(path))
    for item in overrides or []:
        apply_override(cfg, item)
    return cfg


def apply_override(cfg: RigConfig, item: str) -> None:
    """Apply ``a.b.c=value``. Effects may be named directly: ``coulomb_friction.enabled=true``.

    A first segment that is neither a top-level key nor a component is taken as an effect
    name, and a second segment naming a component parameter goes under ``components``.
    """
    if "=" not in item:
        raise ConfigError(f"--set expects key=value, got {item!r}", source=cfg.source)
    key, text = item.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ConfigError(f"--set has an empty key in {item!r}", source=cfg.source)
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    raw = cfg.raw
    head = parts[0]
    if head in (raw.get("components") or {}):
        parts = ["components", *parts]
    elif head not in _TOP_KEYS:
        from ..physics.effects import registry

        if head not in registry.available():
            raise ConfigError(f"--set {key}: '{head}' is not a top-level key, a component "
                              f"or a registered effect", source=cfg.source)
        parts = ["effects", *parts]
    node = raw
    for part in parts[:-1]:
        nxt = node.get(part)
        if nxt is None:
            nxt = {}
            node[part] = nxt
        if not isinstance(nxt, dict):
            raise ConfigError(f"--set {key}: '{part}' is not a mapping", source=cfg.source)
        node = nxt
    node[parts[-1]] = value
    cfg.overrides.append(item)
    cfg.set_keys[".".join(parts)] = item
