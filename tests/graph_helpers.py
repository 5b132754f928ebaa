"""Shared helpers for the tests that run a node graph: the launcher started on a domain of its
own, and a run that must end by itself with a clean exit."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
from conftest import ros_env, warm_node_loop


def launch(config: Path, log_dir: Path, *args: str) -> subprocess.Popen:
    """The launcher on ``config`` (node logs in ``log_dir``) on a domain of its own
    (``ros_env``), its output and errors in one text stream; the nodes' block loop compiled
    here first (``warm_node_loop``), outside the run's timeout."""
    warm_node_loop()
    return subprocess.Popen(
        [sys.executable, "-m", "hydraulic_sim_pkg.nodes.launcher", str(config),
         "--log-dir", str(log_dir), *args],
        env=ros_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def launch_to_end(config: Path, log_dir: Path, *args: str, timeout: float = 90) -> str:
    """``launch``, wait for the graph to end by itself (SIGINT if it does not within
    ``timeout`` s), and require a clean exit; returns its output."""
    proc = launch(config, log_dir, *args)
    try:
        out, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
    assert proc.returncode == 0, out
    return out


def joint_signals(comp: str, msgs: list) -> list[tuple[str, np.ndarray]]:
    """The in-process signal keys and series of component ``comp``'s JointState messages
    (``<comp>/ports``): a scalar output (effort NaN) as ``comp.entry`` from ``position``, a
    port as ``comp.entry.e`` / ``.f`` from ``effort`` / ``velocity``."""
    out = []
    for i, entry in enumerate(msgs[0].name):
        if np.isnan(msgs[0].effort[i]):
            out.append((f"{comp}.{entry}", np.array([m.position[i] for m in msgs])))
        else:
            out += [(f"{comp}.{entry}.e", np.array([m.effort[i] for m in msgs])),
                    (f"{comp}.{entry}.f", np.array([m.velocity[i] for m in msgs]))]
    return out
