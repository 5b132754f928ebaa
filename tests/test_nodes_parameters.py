"""A lockstep node answers parameter requests (what ``ros2 param list/get`` sends) while its
step loop runs on its own wait set: a real node process, real DDS, an rclpy client."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"

pytestmark = pytest.mark.ros


def test_a_running_lockstep_node_answers_get_and_list_parameters():
    import rclpy
    from rcl_interfaces.srv import GetParameters, ListParameters

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(120 + os.getpid() % 80))
    # the pump alone: it waits for its neighbours, which never come, so it stays up
    proc = subprocess.Popen(
        [sys.executable, "-c", "from hydraulic_sim_pkg.nodes.entry import pump_node; "
         "pump_node()", "--ros-args", "-p", f"config:={CONFIG}", "-p", "component:=pump",
         "-p", "step_timeout:=60.0"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    old = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update(ROS_DOMAIN_ID=env["ROS_DOMAIN_ID"], ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("param_probe", context=ctx)
        get = node.create_client(GetParameters, "/pump/get_parameters")
        lst = node.create_client(ListParameters, "/pump/list_parameters")
        assert get.wait_for_service(timeout_sec=30.0), "no /pump/get_parameters service"
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)

        def call(client, request):
            future = client.call_async(request)
            deadline = time.monotonic() + 20.0
            while not future.done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            assert future.done(), f"no answer from {client.srv_name}"
            return future.result()

        names = call(lst, ListParameters.Request()).result.names
        assert "config" in names and "component" in names
        value = call(get, GetParameters.Request(names=["config"])).values[0]
        assert value.string_value == str(CONFIG)
    finally:
        rclpy.shutdown(context=ctx)
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
