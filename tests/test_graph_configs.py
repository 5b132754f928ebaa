"""The impact and the telescopic configs as node graphs (separate processes, real DDS), held
against the in-process run to 1e-9: every entry of every recorded JointState and every
transducer sample.

Both graphs run at once, each under its own namespace, with grouped processes (``--group``)
so that few processes start on a small machine; each has lines between its nodes (the
impact's steel rod, the telescopic's hose), and the telescopic one runs at a 0.1 ms step,
where the nodes step 14 steps between two waits (``plan.lookahead``), as the valve's node
does in the impact graph (its config's step is 0.1 ms too).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ros_env, warm_node_loop
from graph_helpers import joint_signals

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "hydraulic_sim_pkg" / "config"

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # ~30 s, most of it node start-up

GRAPHS = {
    # name: config, duration, overrides, groups (the rest: one process each)
    # the sphere released at 0.05 s from 0.2 m (not 1 s, 1 m) strikes the plate at 0.25 s
    "impact": ("thesis_impact.yaml", 0.3, ["impact.release_time=0.05", "impact.drop_height=0.2"],
               ["command,pump,valve,tank", "cylinder,sensor"]),
    # the lift starts at 0.05 s (not 0.5 s): the pressure rises 7 bar, the stage moves 3 mm
    "tele": ("telescopic_rig.yaml", 0.25, ["exchange_step=1e-4", "pump.start_time=0.05",
                                           "command.times=[0.0, 0.05, 10.5, 11.5]"],
             ["command,pump,valve,tank", "tele,sensor"]),
}


@pytest.fixture(scope="module")
def graphs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path]]:
    tmp = tmp_path_factory.mktemp("graphs")
    procs, out = {}, {}
    warm_node_loop()  # a cold cache's compile outside the graphs' timeout
    env = ros_env()  # both graphs on one domain, each in a namespace of its own
    for i, (name, (config, duration, overrides, groups)) in enumerate(GRAPHS.items()):
        args = [sys.executable, "-m", "hydraulic_sim_pkg.nodes.launcher", str(CONFIGS / config),
                "--namespace", name, "--duration", str(duration), "--record", str(tmp / name),
                "--log-dir", str(tmp / f"{name}_logs")]
        args += [a for g in groups for a in ("--group", g)]
        args += [a for o in overrides for a in ("--set", o)]
        args += ["--no-clock"] if i else []  # one /clock on the domain
        procs[name] = subprocess.Popen(args, env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True)
    try:
        for name, proc in procs.items():
            text, _ = proc.communicate(timeout=150)
            assert proc.returncode == 0, f"{name}: {text}"
            out[name] = (tmp / name, tmp / f"{name}_logs")
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=30)
    return out


def reference(name: str):
    from hydraulic_sim_pkg.sim.config import load_config
    from hydraulic_sim_pkg.sim.runner import run

    config, duration, overrides, _ = GRAPHS[name]
    return run(load_config(CONFIGS / config, overrides), duration, stream=True)


def close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(want))), 1e-12)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * scale, err_msg=what)


@pytest.mark.parametrize("name", list(GRAPHS))
def test_graph_equals_in_process_to_1e_9(graphs, name: str) -> None:
    from hydraulic_sim_pkg.io.bagfile import bag_topics, read_bag, read_fluid_pressure

    bag, logs = graphs[name]
    ref = reference(name)
    h = ref.rig.exchange_step
    n = len(ref.t) - 1
    ports = sorted(t for t in bag_topics(bag) if t.endswith("/ports"))
    assert len(ports) >= 2, ports
    compared = 0
    for topic in ports:
        comp = topic.split("/")[-2]
        msgs = [m for _, m in read_bag(bag, [topic])[topic]]
        assert len(msgs) == n, topic
        stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])
        np.testing.assert_allclose(stamps, np.arange(1, n + 1) * h, atol=1e-9)
        for key, series in joint_signals(comp, msgs):
            close(series, ref[key][1:], f"{topic} {key}")
            compared += 1
    assert compared >= 10
    if name == "impact":  # the strike is in the run, and in the graph's numbers
        force = [m.position[list(m.name).index("contact_force")]
                 for _, m in read_bag(bag, [f"/{name}/impact/ports"])[f"/{name}/impact/ports"]]
        assert max(force) > 5e5
    sensor = f"/{name}/sensor/pressure"
    t, p = read_fluid_pressure(bag, [sensor])[sensor]
    close(p, ref["sensor.out"], sensor)
    np.testing.assert_allclose(t, ref.sample_time("sensor.out"), atol=1e-9)
    assert np.ptp(p) > 1e5  # the pressure rose: a run with something in it
    # the nodes stepped their blocks: the lookahead of each, in its summary
    block = {}
    for log in logs.glob("*.log"):
        for line in log.read_text().splitlines():
            if line.startswith("HYDRIG_SUMMARY ") and '"lookahead"' in line:
                block[log.stem] = json.loads(line.split(" ", 1)[1])["lookahead"]
    # both at 0.1 ms: the 1.5 m hoses are 14 whole steps long; the impact's steel rod is
    # shorter than one step, so the cylinder and the impact go step by step
    want = ({"command": 14, "tele": 14} if name == "tele" else
            {"command": 14, "cylinder": 1, "impact": 1})
    assert block == want
