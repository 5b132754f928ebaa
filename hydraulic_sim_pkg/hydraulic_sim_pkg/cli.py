"""``hydrig``: the command line of the hydraulic rig twin.

Each subcommand lives beside the code it drives and registers itself here through a
``register(subparsers)`` function, so this file only lists them.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import HydrigError

# module path -> registers these subcommands
_SUBCOMMANDS = (
    "hydraulic_sim_pkg.sim.cli",  # simulate, effects, params
    "hydraulic_sim_pkg.io.hydac_cli",  # hydac inspect | to-bag | ...
    "hydraulic_sim_pkg.analysis.cli",  # compare, diagnose, report
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hydrig",
        description="Digital twin of a hydraulic test rig: simulate it, hold it against "
        "measurements (rosbag2 or HYDAC logger exports), find the missing physics.",
        epilog="Run 'hydrig COMMAND --help' for the options of one command.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for modname in _SUBCOMMANDS:
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue  # that part of the tool is not built yet
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return code
    except HydrigError as exc:
        print(f"hydrig {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"hydrig {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``hydrig simulate --json | head``): stop quietly, as a shell
        # tool does on SIGPIPE; the rest of the output goes nowhere instead of a traceback
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
