"""What a ROS user expects of every executable: --help, a sign of life at once, unknown
parameters refused with the known ones listed, integers taken for float parameters, type
errors named; the installed launch file; env.sh's fixed domain and ament prefix. Real
processes started as ``ros2 run`` starts them (the installed lib/hydraulic_sim_pkg/ files)."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
from conftest import ros_env

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"
# the lockstep executables share one main (nodes.lockstep.main_for): one of them stands for all
NODES = ("pump_node", "residual_monitor_node", "bag_recorder", "bag_player",
         "pressure_replay_driver")

pytestmark = pytest.mark.ros


def exe(name: str) -> str:
    from hydraulic_sim_pkg.nodes.launcher import executable

    return executable(name)


def run(*argv: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), env=ros_env(), capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("name", NODES)
def test_every_node_answers_help(name: str) -> None:
    got = run(exe(name), "--help")
    assert got.returncode == 0, got.stderr
    assert got.stdout.startswith(f"usage: {name}") and "parameters (read once" in got.stdout
    assert "Traceback" not in got.stderr


def test_a_node_says_it_is_starting_within_a_second() -> None:
    start = time.monotonic()
    proc = subprocess.Popen([exe("pump_node"), "--ros-args", "-p", f"config:={CONFIG}",
                             "-p", "start_timeout:=1"], env=ros_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()
        took = time.monotonic() - start
    finally:
        proc.kill()
        proc.wait(timeout=10)
    assert "[pump_node]: starting" in first and "ROS_DOMAIN_ID" in first
    assert took < 1.0, took


def test_a_node_started_alone_says_what_it_waits_for_before_it_gives_up() -> None:
    # no neighbour: a notice naming the topic after WAIT_NOTICE_S (5 s), the error at the
    # start timeout
    got = run(exe("pump_node"), "--ros-args", "-p", f"config:={CONFIG}",
              "-p", "start_timeout:=8", timeout=120)
    assert got.returncode == 1, got.stderr
    lines = got.stderr.splitlines()
    notice = next(i for i, line in enumerate(lines) if "waiting 5 s for a publisher on" in line)
    assert "valve/ports_block" in lines[notice] and "rig_params" in lines[notice]
    error = next(i for i, line in enumerate(lines) if "timed out after 8 s" in line)
    assert notice < error and "Traceback" not in got.stderr


# a node's main in a process that says at exit which kernels' numba dispatchers it made
MADE = """
import atexit, sys
from hydraulic_sim_pkg.physics import jit
from hydraulic_sim_pkg.nodes.lockstep import main_for
atexit.register(lambda: print("MADE", ",".join(sorted(k.__name__ for k in jit._LAZY
                                                      if k._disp is not None)), file=sys.stderr))
sys.exit(main_for("lockstep", (), sys.argv))
"""


def test_a_node_of_compiled_blocks_loads_no_kernel_of_its_components() -> None:
    # its block function holds them inlined: a step kernel's own dispatcher (each compiled
    # on its own after a kernel edit, minutes in a node of four components, past its
    # neighbours' start timeout) is never called
    import sys

    got = run(sys.executable, "-c", MADE, "--ros-args", "-r", "__node:=pump",
              "-p", f"config:={CONFIG}", "-p", "components:=pump,valve,cylinder,tank",
              "-p", "start_timeout:=1", timeout=600)
    assert "in compiled blocks" in got.stderr, got.stderr
    made = next(line for line in got.stderr.splitlines() if line.startswith("MADE"))
    assert made == "MADE ", made


def test_unknown_parameters_are_refused_with_the_known_ones() -> None:
    got = run(exe("actuator_node"), "--ros-args", "-p", f"config:={CONFIG}",
              "-p", "area_a:=0.01", "-p", "clock:=false")
    assert got.returncode == 1
    err = got.stderr
    assert "unknown parameter(s) area_a, clock" in err and "known:" in err, err
    assert "publish_clock" in err and "component" in err and "Traceback" not in err
    got = run(exe("residual_monitor_node"), "--ros-args", "-p", f"config:={CONFIG}",
              "-p", "warn:=3")
    assert got.returncode == 1 and "unknown parameter(s) warn; known:" in got.stderr


def test_integers_are_floats_and_wrong_types_are_named() -> None:
    # duration and start_timeout are floats, given as integers: the node runs with them (and
    # ends on its start timeout, its neighbours never coming)
    got = run(exe("pump_node"), "--ros-args", "-p", f"config:={CONFIG}",
              "-p", "duration:=10", "-p", "start_timeout:=1")
    assert got.returncode == 1 and "GraphError" in got.stderr, got.stderr
    assert "of 10000)" in got.stderr and "Traceback" not in got.stderr
    got = run(exe("pump_node"), "--ros-args", "-p", f"config:={CONFIG}",
              "-p", "duration:=ten")
    assert got.returncode == 1 and "Traceback" not in got.stderr
    assert "parameter 'duration' expects a float" in got.stderr and "'ten'" in got.stderr


def test_the_launch_file_is_installed() -> None:
    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory("hydraulic_sim_pkg")) / "launch" / "rig.launch.py"
    text = path.read_text()
    assert "def generate_launch_description" in text and "launch_ros.actions" in text


def test_env_sh_has_a_fixed_domain_and_the_venv_on_the_ament_path() -> None:
    out = subprocess.run(
        ["bash", "-c", f"unset ROS_DOMAIN_ID; source {REPO}/bringup_scripts/env.sh; "
         "echo $ROS_DOMAIN_ID; echo $AMENT_PREFIX_PATH"], capture_output=True, text=True,
        timeout=60, env={k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"})
    domain, prefix = out.stdout.split("\n")[:2]
    again = subprocess.run(["bash", "-c", f"unset ROS_DOMAIN_ID; source "
                            f"{REPO}/bringup_scripts/env.sh; echo $ROS_DOMAIN_ID"],
                           capture_output=True, text=True, timeout=60)
    assert domain == again.stdout.strip() == "42"  # not derived from the shell's pid
    venv = str(REPO / ".venv")
    assert venv in prefix.split(":")
    assert (Path(venv) / "share" / "sensor_msgs" / "msg" / "FluidPressure.msg").exists()


def test_each_ros_test_gets_a_domain_of_its_own_away_from_the_environments() -> None:
    from conftest import BASE_DOMAIN, domain_for

    ids = [domain_for(BASE_DOMAIN, k) for k in range(1, 233)]
    assert len(set(ids)) == 232 and BASE_DOMAIN not in ids
    assert all(0 <= i <= 232 for i in ids)  # the ids a DDS participant can take
    for d in range(1, 11):  # a run beside it on a nearby domain (another worktree, CI)
        for k in range(1, 41):
            near = {domain_for(BASE_DOMAIN + d, j) for j in range(max(1, k - 20), k + 21)}
            assert domain_for(BASE_DOMAIN, k) not in near, (d, k)
