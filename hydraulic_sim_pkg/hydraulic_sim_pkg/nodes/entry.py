"""The per-type executables: thin entry points around the one lockstep node class.

Each picks the rig's only component of its kind unless ``-p component:=NAME`` (or
``-p components:=a,b``) says otherwise; the node is named after its type unless remapped
(``-r __node:=cylinder``, which the launcher does).
"""

from __future__ import annotations

from collections.abc import Sequence

from .lockstep import main_for


def pump_node(args: Sequence[str] | None = None) -> int:
    return main_for("pump", ("pump",), args)


def valve_node(args: Sequence[str] | None = None) -> int:
    return main_for("valve", ("valve",), args)


def actuator_node(args: Sequence[str] | None = None) -> int:
    """A double-acting or a telescopic cylinder, whichever the config has (or names)."""
    return main_for("actuator", ("cylinder", "telescopic"), args)


def pressure_sensor_node(args: Sequence[str] | None = None) -> int:
    """The transducer emulator: 10 kHz model in, FluidPressure at the output rate out."""
    return main_for("pressure_sensor", ("sensor",), args)


def impact_node(args: Sequence[str] | None = None) -> int:
    return main_for("impact", ("impact",), args)


def command_node(args: Sequence[str] | None = None) -> int:
    """The valve command source; the clock master (publishes /clock) by default."""
    return main_for("command", ("command",), args)


def tank_node(args: Sequence[str] | None = None) -> int:
    return main_for("tank", ("tank",), args)
