"""Nodes answer parameter requests (what ``ros2 param list/get/set/describe`` send) while
their own loops run on their own wait sets: real node processes, real DDS, rclpy clients.

Checked by hand against the real ros2 CLI (ros2cli 0.32.2, jazzy): ``ros2 param
list/get/dump/describe`` answer for every node of ``rig_launch --monitor --record``, and
``ros2 param set`` is refused ("read-only"): the nodes read their parameters once, at start.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import ros_env

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "hydraulic_sim_pkg" / "config" / "thesis_rig.yaml"

pytestmark = pytest.mark.ros


class Probe:
    """An rclpy node in its own context that calls a remote node's parameter services."""

    def __init__(self, ctx, target: str) -> None:
        import rclpy
        from rcl_interfaces.srv import (
            DescribeParameters,
            GetParameters,
            ListParameters,
            SetParameters,
        )

        self.node = rclpy.create_node("param_probe", context=ctx)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.clients = {
            "get": self.node.create_client(GetParameters, f"{target}/get_parameters"),
            "list": self.node.create_client(ListParameters, f"{target}/list_parameters"),
            "set": self.node.create_client(SetParameters, f"{target}/set_parameters"),
            "describe": self.node.create_client(DescribeParameters,
                                                f"{target}/describe_parameters"),
        }
        for kind, client in self.clients.items():
            assert client.wait_for_service(timeout_sec=30.0), f"no {target} {kind} service"

    def call(self, kind: str, request):
        client = self.clients[kind]
        future = client.call_async(request)
        deadline = time.monotonic() + 20.0
        while not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.1)
        assert future.done(), f"no answer from {client.srv_name}"
        return future.result()


@contextlib.contextmanager
def running(code: str, *ros_args: str) -> Iterator[Any]:
    """Run ``code`` (a node's main) in a child process on a domain of its own; yields an
    rclpy context on that domain."""
    import rclpy

    env = ros_env()
    proc = subprocess.Popen([sys.executable, "-c", code, "--ros-args", *ros_args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    old = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update(ROS_DOMAIN_ID=env["ROS_DOMAIN_ID"], ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
        assert proc.poll() is None, f"the node ended: {proc.communicate()[0][-2000:]}"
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


def test_a_running_lockstep_node_answers_parameter_requests_and_refuses_a_set():
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import (
        DescribeParameters,
        GetParameters,
        ListParameters,
        SetParameters,
    )

    # the pump alone: it waits for its neighbours, which never come, so it stays up
    with running("from hydraulic_sim_pkg.nodes.entry import pump_node; pump_node()",
                 "-p", f"config:={CONFIG}", "-p", "component:=pump",
                 "-p", "overrides:=pump.displacement=8e-6",
                 "-p", "step_timeout:=60.0") as ctx:
        probe = Probe(ctx, "/pump")
        names = probe.call("list", ListParameters.Request()).result.names
        assert "config" in names and "component" in names
        value = probe.call("get", GetParameters.Request(names=["config"])).values[0]
        assert value.string_value == str(CONFIG)  # read-only, yet set from the command line
        desc = probe.call("describe", DescribeParameters.Request(names=["clock_every"]))
        assert desc.descriptors[0].read_only and desc.descriptors[0].description
        new = Parameter(name="clock_every", value=ParameterValue(
            type=ParameterType.PARAMETER_INTEGER, integer_value=20))
        result = probe.call("set", SetParameters.Request(parameters=[new])).results[0]
        assert not result.successful and "read-only" in result.reason
        again = probe.call("get", GetParameters.Request(names=["clock_every"])).values[0]
        assert again.integer_value == 10
        # the component's values from the config (an override's too), read-only, with
        # where they come from
        assert {"pump.displacement", "pump.speed", "pump.type"} <= set(names)
        got = probe.call("get", GetParameters.Request(names=["pump.displacement",
                                                             "pump.speed"])).values
        assert got[0].double_value == 8.0e-6 and got[1].string_value == "1440 rpm"
        desc = probe.call("describe", DescribeParameters.Request(names=["pump.displacement"]))
        assert desc.descriptors[0].read_only
        assert "overrides" in desc.descriptors[0].description
        new = Parameter(name="pump.displacement", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=1e-5))
        result = probe.call("set", SetParameters.Request(parameters=[new])).results[0]
        assert not result.successful and "read-only" in result.reason
        assert not any(n.startswith("cylinder.") for n in names)  # another node's
        # a bad request is answered (by rclpy's own error handling) and the service goes on
        probe.call("get", GetParameters.Request(names=["no_such_parameter"]))
        assert probe.call("list", ListParameters.Request()).result.names == names


def test_a_running_observer_node_answers_parameter_requests():
    from rcl_interfaces.srv import GetParameters, ListParameters

    # the residual monitor waits on its wait set for topics nobody publishes
    with running("from hydraulic_sim_pkg.nodes.residual import main; main()",
                 "-p", f"config:={CONFIG}", "-p", "warn_pa:=1.0e5") as ctx:
        probe = Probe(ctx, "/residual_monitor")
        names = probe.call("list", ListParameters.Request()).result.names
        assert {"config", "measured_topic", "model_topic", "warn_pa"} <= set(names)
        value = probe.call("get", GetParameters.Request(names=["warn_pa"])).values[0]
        assert value.double_value == 1.0e5
