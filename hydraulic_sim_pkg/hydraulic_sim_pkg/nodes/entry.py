"""The executables of the node suite: each says it is starting at once, then imports.

Importing the physics (numpy, scipy, numba) and building the rig takes seconds on a loaded
machine; every entry point here first prints one start-up line (the ROS log format, on
stderr), then imports its node module. The lockstep executables pick the rig's only
component of their kind unless ``-p component:=NAME`` (or ``-p components:=a,b``) says
otherwise; a node is named after its type unless remapped (``-r __node:=cylinder``, which
the launcher and the launch file do).
"""

from __future__ import annotations

import importlib
import os
import sys
import time
from collections.abc import Sequence


def announce(prog: str, argv: Sequence[str] | None = None) -> None:
    """One line within well under a second of the process start (before heavy imports)."""
    args = list(sys.argv if argv is None else argv)
    head = args[1:args.index("--ros-args")] if "--ros-args" in args else args[1:]
    if "-h" in head or "--help" in head:
        return
    print(f"[INFO] [{time.time():.9f}] [{prog}]: starting (pid {os.getpid()}, "
          f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}): loading the rig model",
          file=sys.stderr, flush=True)


def _lockstep(node: str, kinds: tuple[str, ...], args: Sequence[str] | None) -> int:
    announce(f"{node}_node", args)
    from .lockstep import main_for

    return main_for(node, kinds, args)


def _observer(prog: str, module: str, args: Sequence[str] | None) -> int:
    announce(prog, args)
    return importlib.import_module(f"{__package__}.{module}").main(args)


def lockstep_node(args: Sequence[str] | None = None) -> int:
    return _lockstep("lockstep", (), args)


def pump_node(args: Sequence[str] | None = None) -> int:
    return _lockstep("pump", ("pump",), args)


def valve_node(args: Sequence[str] | None = None) -> int:
    return _lockstep("valve", ("valve",), args)


def actuator_node(args: Sequence[str] | None = None) -> int:
    """A double-acting or a telescopic cylinder, whichever the config has (or names)."""
    return _lockstep("actuator", ("cylinder", "telescopic"), args)


def pressure_sensor_node(args: Sequence[str] | None = None) -> int:
    """The transducer emulator: 10 kHz model in, FluidPressure at the output rate out."""
    return _lockstep("pressure_sensor", ("sensor",), args)


def impact_node(args: Sequence[str] | None = None) -> int:
    return _lockstep("impact", ("impact",), args)


def command_node(args: Sequence[str] | None = None) -> int:
    """The valve command source; the clock master (publishes /clock) by default."""
    return _lockstep("command", ("command",), args)


def tank_node(args: Sequence[str] | None = None) -> int:
    return _lockstep("tank", ("tank",), args)


def residual_monitor_node(args: Sequence[str] | None = None) -> int:
    return _observer("residual_monitor_node", "residual", args)


def bag_recorder(args: Sequence[str] | None = None) -> int:
    return _observer("bag_recorder", "recorder", args)


def bag_player(args: Sequence[str] | None = None) -> int:
    return _observer("bag_player", "player", args)


def pressure_replay_driver(args: Sequence[str] | None = None) -> int:
    return _observer("pressure_replay_driver", "replay_driver", args)
