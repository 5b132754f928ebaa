"""Declared parameters: symbol, description, unit, default and physical bounds, once.

Every component and effect declares its parameters as a frozen dataclass whose fields are made
with :func:`param`, after Hopsan's one-line declarations (``"A_1", "Piston area 1", "m^2"``)::

    @dataclass(frozen=True)
    class OrificeParams(ParamSet):
        flow_coefficient: float = param(7e-8, "m^3/(s V Pa^0.5)", "Cv of one path", lo=0.0)

``OrificeParams.from_mapping(d, source="rig.yaml", section="valve")`` checks every value against
its bounds and refuses unknown keys, with an error that names the file, the key, the value and
the allowed range. The same declaration feeds the docs, ``--set`` and the diagnosis bounds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self

from .. import units
from ..errors import ConfigError


@dataclass(frozen=True)
class ParamSpec:
    """Metadata of one parameter."""

    unit: str
    description: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # True: the value must be strictly greater than lo
    hi_open: bool = False

    def check(self, name: str, value: Any, *, source: str | None, key: str) -> Any:
        if isinstance(value, bool) or not isinstance(value, (int, float, str, list, tuple)):
            if not isinstance(value, bool):
                raise ConfigError(f"expected a number in {self.unit}, got {value!r}", source=source,
                                  key=key)
            return value
        if isinstance(value, (list, tuple)):
            return tuple(self.check(name, v, source=source, key=f"{key}[{i}]")
                         for i, v in enumerate(value))
        if isinstance(value, str):
            value = parse_quantity(value, self.unit, source=source, key=key)
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"must be finite, got {value!r}", source=source, key=key)
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise ConfigError(f"{value!r} {self.unit} is out of range: {self.range_text()}",
                              source=source, key=key)
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            raise ConfigError(f"{value!r} {self.unit} is out of range: {self.range_text()}",
                              source=source, key=key)
        return value

    def range_text(self) -> str:
        lo = "-inf" if self.lo is None else repr(self.lo)
        hi = "inf" if self.hi is None else repr(self.hi)
        left = "(" if self.lo_open or self.lo is None else "["
        right = ")" if self.hi_open or self.hi is None else "]"
        return f"{left}{lo}, {hi}{right} {self.unit}"


def parse_quantity(text: str, unit: str, *, source: str | None = None, key: str = "") -> float:
    """``"200 bar"`` -> 2e7 for a parameter declared in Pa; a bare number is taken as SI.

    ``"200 bar gauge"`` adds the standard atmosphere: inside, pressures are absolute.

    The unit after the number is converted through :mod:`hydraulic_sim_pkg.units`; it must
    convert to the declared unit (``"20 mm"`` for a length in m, not for a pressure).
    """
    parts = text.strip().split(None, 1)
    try:
        number = float(parts[0].replace(",", "."))
    except (ValueError, IndexError):
        raise ConfigError(f"expected a number in {unit}, got {text!r}", source=source,
                          key=key) from None
    if len(parts) == 1:
        return number
    written = parts[1].strip()
    gauge = False
    if written.lower().endswith(" gauge"):
        written, gauge = written[: -len(" gauge")].strip(), True
    try:
        target = units.si_unit(written)
    except KeyError as exc:
        raise ConfigError(f"{text!r}: {exc.args[0]}", source=source, key=key) from None
    if unit == "deg" and written.lower() in ("deg", "°"):
        return number
    if target != unit:
        raise ConfigError(f"{text!r} is in {target}, but this parameter is in {unit}",
                          source=source, key=key)
    value = float(units.to_si(number, written))
    if gauge:
        if target != "Pa":
            raise ConfigError(f"{text!r}: 'gauge' applies to pressures only", source=source,
                              key=key)
        value += units.P_ATM
    return value


def param(
    default: Any,
    unit: str,
    description: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Any:
    """A dataclass field carrying a :class:`ParamSpec`."""
    spec = ParamSpec(unit, description, lo, hi, lo_open, hi_open)
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata={"spec": spec})
    return field(default=default, metadata={"spec": spec})


def positive(default: float, unit: str, description: str, **kw: Any) -> Any:
    """A parameter that must be strictly positive (areas, volumes, masses, moduli)."""
    return param(default, unit, description, lo=0.0, lo_open=True, **kw)


def nonneg(default: float, unit: str, description: str, **kw: Any) -> Any:
    """A parameter that must be zero or positive."""
    return param(default, unit, description, lo=0.0, **kw)


@dataclass(frozen=True)
class ParamSet:
    """Base of every parameter dataclass."""

    section: ClassVar[str] = ""

    @classmethod
    def specs(cls) -> dict[str, tuple[ParamSpec, Any]]:
        """name -> (spec, default) for every declared parameter."""
        out: dict[str, tuple[ParamSpec, Any]] = {}
        for f in dataclasses.fields(cls):
            spec = f.metadata.get("spec")
            if spec is not None:
                out[f.name] = (spec, f.default)
        return out

    @classmethod
    def from_mapping(
        cls,
        values: Mapping[str, Any] | None,
        *,
        source: str | None = None,
        section: str | None = None,
    ) -> Self:
        """Validate ``values`` against the declarations; unknown keys are refused."""
        values = dict(values or {})
        section = section or cls.section
        specs = cls.specs()
        unknown = sorted(set(values) - set(specs))
        if unknown:
            raise ConfigError(
                f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(sorted(specs))}",
                source=source,
                key=section or None,
            )
        checked: dict[str, Any] = {}
        for name, (spec, default) in specs.items():
            if name not in values:
                continue
            key = f"{section}.{name}" if section else name
            value = values[name]
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise ConfigError(f"expected true or false, got {value!r}", source=source,
                                      key=key)
                checked[name] = value
            elif isinstance(default, str):
                checked[name] = str(value)
            else:
                checked[name] = spec.check(name, value, source=source, key=key)
        return cls(**checked)

    def replace(self, **changes: Any) -> Self:
        """A copy with ``changes`` validated against the declarations."""
        merged = {**self.as_dict(), **changes}
        return type(self).from_mapping(merged, section=self.section)

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def describe(cls: type[ParamSet]) -> list[dict[str, Any]]:
    """Rows for docs and ``--help``: name, default, unit, range, description."""
    return [
        {"name": name, "default": default, "unit": spec.unit, "range": spec.range_text(),
         "description": spec.description}
        for name, (spec, default) in cls.specs().items()
    ]
