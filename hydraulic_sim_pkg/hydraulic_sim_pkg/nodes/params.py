"""Rig YAML -> the graph's processes and a ROS 2 params file (``rig_params``).

    rig_params hydraulic_sim_pkg/config/thesis_rig.yaml -o thesis_params.yaml [--realtime]

One process per component, named after it, with the executable of its kind; a tank (a
boundary condition with one line) is hosted in the node of the component it connects to,
which saves a process and a DDS hop per step on a 2-core machine (``--separate-tanks`` gives it
its own). ``--layout coupled``: components joined by lines shorter than two exchange steps
or by scalar signals (their nodes would exchange every step) share one ``lockstep_node`` process
(:func:`coupled_groups`). ROS-free: the launcher and this command share it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..errors import HydrigError
from ..sim.config import load_config
from ..sim.rig import Rig, build_rig

EXECUTABLE_OF_KIND = {
    "command": "command_node",
    "pump": "pump_node",
    "valve": "valve_node",
    "cylinder": "actuator_node",
    "telescopic": "actuator_node",
    "sensor": "pressure_sensor_node",
    "impact": "impact_node",
    "tank": "tank_node",
}


@dataclass
class ProcessSpec:
    """One lockstep process: its node name, executable and parameters."""

    name: str
    executable: str
    components: list[str]
    parameters: dict[str, Any] = field(default_factory=dict)


LAYOUTS = ("separate", "coupled")


def coupled_groups(rig: Rig, absent: Sequence[str] = ()) -> list[list[str]]:
    """The components joined, directly or through others, by lines of fewer than two whole
    delay steps (``line.delay_steps`` < 2: a lookahead of one step, ``plan.lookahead``) or
    by scalar signals (a source and its consumer), as groups of two or more in the rig's
    order; tanks are left to their host.

    Such nodes exchange every step (two DDS messages per line, each ~50-100 us of CPU with
    rclpy and Fast DDS on this machine; a scalar signal is one step late, so its consumer
    waits for its source's output of every step whatever the step), so on a small machine
    they run faster in one process, where the lines and signals are stepped inside the
    node as in-process. Lines of two or more steps let the nodes run blocks between waits
    and stay apart; so do the command source (its scalar outputs are sent ahead) and the
    transducer (fed by a sample batch). The seed 004 testbed (hil_testbed.yaml) at 1 ms:
    its command and one process of the rest, where lines alone made 9 processes."""
    names = [n for n, c in rig.components.items() if n not in absent and c.kind != "tank"]
    parent = {n: n for n in names}

    def root(n: str) -> str:
        while parent[n] != n:
            n = parent[n]
        return n

    for con in rig.connections:
        a, b = con.a[0], con.b[0]
        if a in parent and b in parent and con.line.delay_steps < 2:
            parent[root(b)] = root(a)
    for sig in rig.signals:
        a, b = sig.src[0], sig.dst[0]
        if (a in parent and b in parent and not sig.samples
                and rig.components[a].kind != "command" and root(a) != root(b)):
            parent[root(b)] = root(a)
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(root(n), []).append(n)
    return [g for g in groups.values() if len(g) > 1]


def plan_processes(rig: Rig, *, absent: Sequence[str] = (), separate_tanks: bool = False,
                   groups: Sequence[Sequence[str]] = ()) -> list[ProcessSpec]:
    """The graph's processes. ``groups``: components hosted together in one
    ``lockstep_node`` process each, named after the group's first component (fewer
    processes and DDS hops on a small machine; the lines between them are stepped inside
    the node, as in-process); every other component as above."""
    grouped: dict[str, str] = {}
    for group in groups:
        for name in group:
            if name not in rig.components:
                raise HydrigError(f"group {','.join(group)}: the rig has no component "
                                  f"{name!r} (components: {', '.join(rig.components)})")
            if name in grouped or name in absent:
                raise HydrigError(f"group {','.join(group)}: {name} is "
                                  f"{'absent' if name in absent else 'in two groups'}")
            grouped[name] = group[0]
    host: dict[str, str] = {}
    if not separate_tanks:
        for name, comp in rig.components.items():
            if comp.kind != "tank":
                continue
            peers = [c.b[0] if c.a[0] == name else c.a[0] for c in rig.connections
                     if name in (c.a[0], c.b[0])]
            if len(set(peers)) == 1 and rig.components[peers[0]].kind != "tank":
                host[name] = peers[0]
    procs: dict[str, ProcessSpec] = {g[0]: ProcessSpec(g[0], "lockstep_node", list(g))
                                     for g in groups if g}
    host = {t: p for t, p in host.items() if t not in grouped}
    for name, comp in rig.components.items():
        if name in absent or name in host or name in grouped:
            continue
        exe = EXECUTABLE_OF_KIND.get(comp.kind, "lockstep_node")
        procs[name] = ProcessSpec(name, exe, [name])
    for tank, peer in host.items():
        peer = grouped.get(peer, peer)  # a tank beside a grouped component joins its group
        if peer in procs and tank not in absent:
            procs[peer].components.append(tank)
        elif tank not in absent:
            procs[tank] = ProcessSpec(tank, "tank_node", [tank])
    return list(procs.values())


def node_parameters(config: str | Path, spec: ProcessSpec, *, duration: float = 0.0,
                    realtime: bool = False, absent: Sequence[str] = (),
                    overrides: Sequence[str] = (), extra: dict[str, Any] | None = None
                    ) -> dict[str, Any]:
    params: dict[str, Any] = {
        "config": str(Path(config).resolve()),
        "components": ",".join(spec.components),
        "duration": float(duration),
        "realtime": bool(realtime),
        "absent": ",".join(absent),
        "overrides": ";".join(overrides),
    }
    params.update(extra or {})
    return params


def params_document(config: str | Path, procs: Sequence[ProcessSpec], *,
                    namespace: str = "", **kw: Any) -> dict[str, Any]:
    """The params-file mapping: ``{/ns/node: {ros__parameters: {...}}}``."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    doc: dict[str, Any] = {}
    extra = {"wait_for_nodes": ",".join(p.name for p in procs), **(kw.pop("extra", None) or {})}
    for spec in procs:
        spec.parameters = node_parameters(config, spec, extra=extra, **kw)
        doc[f"{ns}/{spec.name}"] = {"ros__parameters": spec.parameters}
    return doc


def write_params(path: str | Path, doc: dict[str, Any]) -> None:
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="rig_params", description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("-o", "--output", help="params file to write (default: stdout)")
    ap.add_argument("--duration", type=float, default=0.0, help="s (0: the config's)")
    ap.add_argument("--realtime", action="store_true")
    ap.add_argument("--namespace", default="")
    ap.add_argument("--absent", default="", help="components not run (comma separated)")
    ap.add_argument("--separate-tanks", action="store_true")
    ap.add_argument("--layout", choices=LAYOUTS, default="separate",
                    help="separate: one process per component (default); coupled: "
                         "components joined by lines shorter than two exchange steps or "
                         "by scalar signals in one process")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    try:
        absent = [s for s in a.absent.split(",") if s]
        rig = build_rig(load_config(a.config, a.overrides))
        groups = coupled_groups(rig, absent) if a.layout == "coupled" else []
        procs = plan_processes(rig, absent=absent, separate_tanks=a.separate_tanks,
                               groups=groups)
        doc = params_document(a.config, procs, namespace=a.namespace, duration=a.duration,
                              realtime=a.realtime, absent=absent, overrides=a.overrides)
    except HydrigError as exc:
        print(f"rig_params: error: {exc}", file=sys.stderr)
        return 1
    text = yaml.safe_dump(doc, sort_keys=False)
    if a.output:
        Path(a.output).write_text(text)
        for spec in procs:
            print(f"{spec.name}: {spec.executable} ({', '.join(spec.components)})",
                  file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
