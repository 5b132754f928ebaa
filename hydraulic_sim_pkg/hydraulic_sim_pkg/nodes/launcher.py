"""Start the rig's node graph and stop it cleanly (a process per node or hose-coupled group).

    rig_launch CONFIG [--record BAG] [--realtime] [--duration S] [--namespace NS]
               [--absent sensor] [--monitor] [--set KEY=VALUE] [--log-dir DIR]
               [--group A,B,...] [--layout coupled|separate] [--lookahead N]

Layout (``nodes.params``): by default the components joined by lines shorter than two
exchange steps or by scalar signals share a process (at 1 ms the thesis rig's pump, valve,
cylinder and tank; the seed 004 testbed's all but its command: they would exchange a DDS
message per line or signal and step); ``--layout separate`` runs every
component in its own process, as ``rig_params`` writes it for ``ros2 run``.

Executables are resolved the way ``ros2 run`` does (``get_package_prefix`` then
``lib/hydraulic_sim_pkg/``); parameters go through one generated params file
(``nodes.params``). Order: the recorder (if any) and the residual monitor first, then the
lockstep nodes. The run ends when every lockstep node has ended; a node that fails makes its
neighbours stop by themselves (GraphError); what is left after ``--grace`` seconds is
stopped. Ctrl-C or SIGTERM stops the lockstep nodes first, then the recorder (which closes
the bag), escalating to SIGKILL after a timeout, so no process outlives the launcher.
Exit code: 0 if every node ended well, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ..errors import GraphError, HydrigError
from ..sim.config import load_config
from ..sim.rig import build_rig
from .params import (
    LAYOUTS,
    ProcessSpec,
    coupled_groups,
    params_document,
    plan_processes,
    write_params,
)
from .signals import killable

PACKAGE = "hydraulic_sim_pkg"


def executable(name: str) -> str:
    """``lib/hydraulic_sim_pkg/<name>`` under the package prefix, as ``ros2 run`` finds it."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(PACKAGE)
    except PackageNotFoundError:
        raise GraphError(f"package {PACKAGE} is not in the ament index (AMENT_PREFIX_PATH="
                         f"{os.environ.get('AMENT_PREFIX_PATH', '')!r}); source "
                         "ros_ws/install/setup.bash") from None
    path = Path(prefix) / "lib" / PACKAGE / name
    if not os.access(path, os.X_OK):
        raise GraphError(f"no executable {path} (re-run bringup_scripts/setup.sh)")
    return str(path)


@dataclass
class Child:
    name: str
    role: str  # lockstep | observer
    proc: subprocess.Popen
    log: Path
    handle: IO[bytes]


class Launcher:
    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.children: list[Child] = []
        self.stop_signal = 0

    def start(self, name: str, role: str, argv: list[str]) -> Child:
        log = self.log_dir / f"{name}.log"
        handle = log.open("wb")
        proc = subprocess.Popen(argv, stdout=handle, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        child = Child(name, role, proc, log, handle)
        self.children.append(child)
        return child

    def signal_all(self, role: str, sig: int) -> None:
        for c in self.children:
            if c.role == role and c.proc.poll() is None:
                try:
                    os.killpg(c.proc.pid, sig)
                except ProcessLookupError:
                    pass

    def wait_role(self, role: str, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while any(c.proc.poll() is None for c in self.children if c.role == role):
            if time.monotonic() > end:
                return False
            time.sleep(0.05)
        return True

    def stop_role(self, role: str, timeout: float = 10.0) -> None:
        self.signal_all(role, signal.SIGINT)
        if not self.wait_role(role, timeout):
            self.signal_all(role, signal.SIGTERM)
            if not self.wait_role(role, 3.0):
                self.signal_all(role, signal.SIGKILL)
                self.wait_role(role, 3.0)

    def close(self) -> None:
        for c in self.children:
            if c.proc.poll() is None:
                try:
                    os.killpg(c.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                c.proc.wait()
            c.handle.close()


def summaries(log_dir: Path) -> dict[str, dict[str, Any]]:
    """The ``HYDRIG_SUMMARY`` line of every node log in ``log_dir``."""
    out: dict[str, dict[str, Any]] = {}
    for log in sorted(log_dir.glob("*.log")):
        for line in log.read_text(errors="replace").splitlines():
            if line.startswith("HYDRIG_SUMMARY "):
                out[log.stem] = json.loads(line.split(" ", 1)[1])
    return out


def overrun_report(found: dict[str, dict[str, Any]]) -> str | None:
    """One line with every real-time node's overrun count (None: not a real-time run)."""
    rows = [(name, s["overruns"], s.get("overrun_threshold_ms", 0.0))
            for name, s in found.items() if isinstance(s.get("overruns"), int)]
    if not rows:
        return None
    total = sum(r[1] for r in rows)
    return (f"overruns: {total} step(s) in all published later than their wall-clock target "
            f"plus {max(r[2] for r in rows):.3g} ms (" + ", ".join(f"{n} {c}" for n, c, _ in rows)
            + ")")


def recorder_topics(procs: Sequence[ProcessSpec], rig: Any, *, absent: Sequence[str] = (),
                    publish_raw: bool = False, monitor: bool = False,
                    publish_hosted: bool = False) -> list[str]:
    """``topic:type:qos`` entries of everything the graph publishes, and the topic of each
    absent transducer (the real driver that takes its place); ``publish_hosted``: the nodes'
    parameter (the hosted components' ports too, as in the separate layout)."""
    from hydraulic_msgs_py import topics as t

    from .plan import is_pure_sink, read_remotely

    out = [f"{t.CLOCK}:{t.CLOCK_TYPE}:clock", f"{t.DIAGNOSTICS}:{t.DIAGNOSTIC_ARRAY}:diagnostics"]
    running = {c for p in procs for c in p.components}
    for proc in procs:
        for i, name in enumerate(proc.components):
            if is_pure_sink(rig, name) or (i > 0 and not publish_hosted and not read_remotely(
                    rig, name, set(proc.components))):
                continue  # publishes no JointState (see LockstepNode)
            out.append(f"{t.ports_topic(name)}:{t.JOINT_STATE}:exchange")
    for name, comp in rig.components.items():
        if comp.kind == "sensor" and (name in running or name in absent):
            out.append(f"{t.pressure_topic(name)}:{t.FLUID_PRESSURE}:sensor_publish")
            if publish_raw and name in running:
                out.append(f"{t.samples_topic(name, 'raw')}:{t.FLOAT64_MULTI_ARRAY}:exchange")
    proc_of = {c: p.name for p in procs for c in p.components}
    for s in rig.signals:
        if s.src[0] in running:  # published even when the consumer is absent
            if proc_of[s.src[0]] == proc_of.get(s.dst[0]):
                continue  # source and consumer in one process: nothing on the wire
            if s.samples:
                out.append(f"{t.samples_topic(*s.src)}:{t.FLOAT64_MULTI_ARRAY}:exchange")
            else:
                out.append(f"{s.dst[0]}/{s.dst[1]}:{t.FLOAT64}:sensor_publish")
    if monitor:
        out.append(f"{t.RESIDUAL}:{t.FLOAT64}:sensor_publish")
    return list(dict.fromkeys(out))


def step_topics(procs: Sequence[ProcessSpec], rig: Any) -> list[str]:
    """Headerless topics published once per exchange step: the scalar signals (valve
    command) between two running components."""
    proc_of = {c: p.name for p in procs for c in p.components}
    return [f"{s.dst[0]}/{s.dst[1]}" for s in rig.signals
            if not s.samples and s.src[0] in proc_of
            and proc_of[s.src[0]] != proc_of.get(s.dst[0])]


def build_parser() -> argparse.ArgumentParser:
    # the name it was started by: rig_launch (ros2 run, console script) or run_rig.sh
    name = os.path.basename(sys.argv[0] or "")
    prog = name if name and not name.endswith(".py") else "run_rig.sh"
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("config", help="rig YAML")
    ap.add_argument("--record", metavar="BAG",
                    help="record the graph's topics (and an absent sensor's driver) to this "
                         "rosbag2 (MCAP), losing nothing")
    ap.add_argument("--record-all", action="store_true",
                    help="with --record: every topic of the namespace, as it appears")
    ap.add_argument("--realtime", action="store_true", help="pace to the wall clock")
    ap.add_argument("--duration", type=float, default=0.0, help="s (default: the config's)")
    ap.add_argument("--namespace", default="", help="run the rig under this namespace")
    ap.add_argument("--absent", default="",
                    help="components not run (comma separated), e.g. a sensor replaced by a "
                         "real driver")
    ap.add_argument("--monitor", action="store_true", help="start the residual monitor")
    ap.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    ap.add_argument("--publish-raw", action="store_true",
                    help="the transducer emulator also publishes its raw 10 kHz batches")
    ap.add_argument("--separate-tanks", action="store_true")
    ap.add_argument("--group", action="append", default=[], metavar="A,B,...",
                    help="host these components in one lockstep_node process, named after the "
                         "first (repeatable)")
    ap.add_argument("--layout", choices=LAYOUTS, default="coupled",
                    help="coupled (the default): the components joined by lines shorter "
                         "than two exchange steps or by scalar signals (which would exchange "
                         "every step) in one lockstep_node process each, unless --group is "
                         "given; separate: "
                         "one process per component (a tank hosted by its neighbour)")
    ap.add_argument("--lookahead", type=int, default=0, metavar="N",
                    help="steps a node steps between two waits for its neighbours (0, the "
                         "default: the smallest whole delay of its lines as fast as "
                         "possible, step by step in real time; 1: step by step)")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="P",
                    help="real time: run each lockstep node under SCHED_FIFO priority P "
                         "(1-99; refused without the right, then logged; 0, the default: "
                         "the normal scheduler)")
    ap.add_argument("--input-delay", type=float, default=None, metavar="STEPS",
                    help="real time: a missing input is waited for from its due time plus "
                         "this many exchange steps (the nodes' input_delay, default 0.2)")
    ap.add_argument("--python-steps", action="store_true",
                    help="the nodes step their Python components step by step, not in "
                         "compiled blocks (sim.node_loop; for comparison)")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE", help="config override (as hydrig simulate --set)")
    ap.add_argument("--log-dir", help="node logs (default: a new temporary directory)")
    ap.add_argument("--grace", type=float, default=15.0,
                    help="s to let the nodes stop by themselves after one failed")
    ap.add_argument("--extra", action="append", default=[], metavar="EXE[:ARGS]",
                    help="start another executable of the package with the graph "
                         "(observer), e.g. 'pressure_replay_driver:-p file:=run.mcap'")
    return ap


def launch(a: argparse.Namespace) -> int:
    rig = build_rig(load_config(a.config, a.overrides))
    from ..sim.node_loop import warm

    done = threading.Event()

    def _say_compiling() -> None:  # a cold cache is a minute of silence otherwise
        if not done.wait(2.0):
            print("run_rig: compiling the nodes' block loop (numba's cache is cold after an "
                  "install or an edit of a kernel: about a minute) ...", file=sys.stderr,
                  flush=True)

    threading.Thread(target=_say_compiling, daemon=True).start()
    try:
        with killable():  # Ctrl-C during a cold compile stops at once, not after it
            took = warm()  # once here, not in every node at once (a cold numba cache)
    finally:
        done.set()
    if took > 2.0:
        print(f"run_rig: compiled the nodes' block loop in {took:.0f} s (numba cache was "
              "cold)", file=sys.stderr, flush=True)
    absent = [s for s in a.absent.split(",") if s]
    groups = [[c.strip() for c in g.split(",") if c.strip()] for g in a.group]
    hosted = False
    if a.layout == "coupled" and not groups:
        groups = coupled_groups(rig, absent)
        hosted = bool(groups)  # every component's ports topic, as in the separate layout
    procs = plan_processes(rig, absent=absent, separate_tanks=a.separate_tanks, groups=groups)
    log_dir = Path(a.log_dir) if a.log_dir else Path(tempfile.mkdtemp(prefix="hydrig_graph_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    extra: dict[str, Any] = {"publish_raw": bool(a.publish_raw),
                             "wait_for_nodes": ",".join(p.name for p in procs)}
    if a.lookahead:
        extra["lookahead"] = a.lookahead
    if a.python_steps:
        extra["compiled"] = False
    if a.rt_priority:
        extra["rt_priority"] = a.rt_priority
    if a.input_delay is not None:
        extra["input_delay"] = a.input_delay
    if a.no_clock:
        extra["publish_clock"] = "false"
    if hosted:
        extra["publish_hosted"] = True
    if a.record:
        extra["recorder"] = "bag_recorder"
    doc = params_document(a.config, procs, namespace=a.namespace, duration=a.duration,
                          realtime=a.realtime, absent=absent, overrides=a.overrides,
                          extra=extra)
    params_file = log_dir / "params.yaml"
    write_params(params_file, doc)
    ns_args = ["-r", f"__ns:=/{a.namespace.strip('/')}"] if a.namespace.strip("/") else []

    launcher = Launcher(log_dir)

    def on_signal(signum: int, _frame: Any) -> None:
        launcher.stop_signal = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    ok = True
    try:
        if a.record:
            rec = ["-p", "all:=true"] if a.record_all else [
                "-p", "topics:=" + ",".join(recorder_topics(
                    procs, rig, absent=absent, publish_raw=a.publish_raw, monitor=a.monitor,
                    publish_hosted=hosted))]
            steps = ",".join(step_topics(procs, rig))
            launcher.start("bag_recorder", "observer", [
                executable("bag_recorder"), "--ros-args", *ns_args, "-p",
                f"bag:={Path(a.record).resolve()}", *rec,
                "-p", f"exchange_step:={rig.exchange_step!r}",
                *(["-p", f"step_topics:={steps}"] if steps else [])])
        if a.monitor:
            launcher.start("residual_monitor", "observer", [
                executable("residual_monitor_node"), "--ros-args", *ns_args, "-p",
                f"config:={Path(a.config).resolve()}",
                *(["-p", "overrides:=" + ";".join(a.overrides)] if a.overrides else [])])
        for item in a.extra:
            exe, _, rest = item.partition(":")
            launcher.start(exe, "observer", [executable(exe), "--ros-args", *ns_args,
                                             *rest.split()])
        # the observers subscribed before the run starts: the monitor's measured topic is
        # best effort and volatile, so a monitor that matches a driver late misses its first
        # samples (seen with the 3-process layout, which starts sooner: 1731 of 2000)
        for child in launcher.children:
            if child.name in ("bag_recorder", "residual_monitor"):
                wait_ready(child, 20.0 if child.name == "bag_recorder" else 60.0)
        for spec in procs:
            launcher.start(spec.name, "lockstep", [
                executable(spec.executable), "--ros-args", "-r", f"__node:={spec.name}",
                *ns_args, "--params-file", str(params_file)])
        (log_dir / "pids.json").write_text(json.dumps(
            {c.name: c.proc.pid for c in launcher.children}))
        print(f"run_rig: {len(procs)} lockstep nodes "
              f"({', '.join(f'{p.name}[{p.executable}]' for p in procs)}); logs in {log_dir}",
              file=sys.stderr, flush=True)
        failed_at: float | None = None
        while True:
            if launcher.stop_signal:
                print("run_rig: stopping (signal)", file=sys.stderr, flush=True)
                ok = False
                break
            lock = [c for c in launcher.children if c.role == "lockstep"]
            if all(c.proc.poll() is not None for c in lock):
                break
            if failed_at is None and any(c.proc.poll() not in (None, 0) for c in lock):
                failed_at = time.monotonic()
            if failed_at is not None and time.monotonic() - failed_at > a.grace:
                print("run_rig: stopping the nodes left after a failure", file=sys.stderr)
                break
            time.sleep(0.05)
        launcher.stop_role("lockstep")
        launcher.stop_role("observer", timeout=20.0)
    finally:
        launcher.close()
    for c in launcher.children:
        rc = c.proc.returncode
        if rc != 0:
            ok = False
            tail = c.log.read_text(errors="replace").strip().splitlines()[-3:]
            print(f"run_rig: {c.name} exited with {rc}: " + " | ".join(tail), file=sys.stderr)
    found = summaries(log_dir)
    for name, s in found.items():
        print(f"run_rig: {name}: " + json.dumps(s), file=sys.stderr)
    if (line := overrun_report(found)) is not None:
        print(f"run_rig: {line}", file=sys.stderr)
    return 0 if ok else 1


def wait_ready(child: Child, timeout: float) -> None:
    """Until ``child`` (the recorder, the monitor) logs HYDRIG_READY: its subscriptions
    are up."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if "HYDRIG_READY" in child.log.read_text(errors="replace"):
            return
        if child.proc.poll() is not None:
            raise GraphError(f"{child.name} ended at start: {child.log.read_text()[-500:]}")
        time.sleep(0.05)
    raise GraphError(f"{child.name} not ready within {timeout:g} s (log {child.log})")


def main(argv: Sequence[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    try:
        return launch(a)
    except HydrigError as exc:
        print(f"run_rig: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
