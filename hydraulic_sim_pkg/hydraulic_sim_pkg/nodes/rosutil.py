"""Small rclpy helpers shared by the nodes: a raw-message wait set, a service thread for the
parameter services, read-only parameters, stop signals, main().

The step loops do not use executors or ``spin_once`` (DESIGN.md, "Measured on this
machine"): they wait on an rclpy wait set and take serialised messages straight from the
subscriptions' handles.
"""

from __future__ import annotations

import importlib
import json
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ..errors import GraphError, HydrigError


class Stop:
    """SIGINT / SIGTERM set a flag that the loops poll (rclpy's own handlers are off)."""

    requested = False
    signum = 0

    @classmethod
    def install(cls) -> None:
        def handler(signum: int, _frame: Any) -> None:
            cls.requested = True
            cls.signum = signum

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)


class Interrupted(Exception):
    """Raised inside a loop when a stop was requested."""


def msg_class(msgtype: str) -> type:
    """``'sensor_msgs/msg/JointState'`` -> the rclpy message class."""
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def declare_fixed(node: Node, name: str, default: Any, description: str = "") -> Parameter:
    """Declare a parameter that the node reads once, at start, as read-only: its value comes
    from the command line or a params file, and ``ros2 param set`` on a running node is
    refused ("read-only") instead of answering "successful" and changing nothing."""
    from rcl_interfaces.msg import ParameterDescriptor

    return node.declare_parameter(
        name, default, ParameterDescriptor(read_only=True, description=description))


def fixed_declarer(node: Node) -> Callable[..., Parameter]:
    """``par = fixed_declarer(node); par("bag", "").value`` — ``declare_fixed`` bound to a node."""
    def par(name: str, default: Any, description: str = "") -> Parameter:
        return declare_fixed(node, name, default, description)

    return par


class ServiceThread:
    """Serve a node's services (the parameter services ``ros2 param`` calls) from a daemon
    thread with a wait set of their own, so that the lockstep loop keeps its raw wait set and
    no executor ever takes the exchange subscriptions' messages.

    Every node of the package that has a loop of its own (lockstep nodes, recorder, player,
    residual monitor, replay driver) starts it once all its parameters are declared (before,
    ``list_parameters`` would answer a partial list; a request that comes earlier waits in the
    service's queue) and stops it before the node is destroyed: ``with ServiceThread(node):``
    or ``start()`` / ``stop()``. A request whose callback fails is logged and not answered;
    the thread goes on serving."""

    def __init__(self, node: Node, period_s: float = 0.2) -> None:
        self.node = node
        self.period_s = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="services", daemon=True)

    def start(self) -> None:
        if self._thread.ident is None:
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.ident is not None:
            self._thread.join(timeout=2.0 * self.period_s + 1.0)

    def __enter__(self) -> ServiceThread:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _serve(self) -> None:
        ctx = self.node.context
        srvs = list(self.node.services)
        if not srvs:
            return
        ws = None
        while not self._stop.is_set() and ctx.ok():
            try:
                with ctx.handle:
                    if ws is None:
                        ws = _rclpy.WaitSet(0, 0, 0, 0, len(srvs), 0, ctx.handle)
                    ws.clear_entities()
                    for srv in srvs:
                        with srv.handle:
                            ws.add_service(srv.handle)
                    ws.wait(int(self.period_s * 1e9))
                for srv in srvs:
                    with srv.handle:
                        got = srv.handle.service_take_request(srv.srv_type.Request)
                    if got and got[0] is not None:
                        request, header = got
                        try:
                            response = srv.callback(request, srv.srv_type.Response())
                        except Exception as exc:  # a bad request must not end the service
                            self.node.get_logger().error(
                                f"service {srv.srv_name}: {type(exc).__name__}: {exc}")
                            continue
                        srv.send_response(response, header)
            except Exception:  # the node or context is going down
                if self._stop.is_set() or not ctx.ok():
                    return
                raise


class RawWaitSet:
    """Subscriptions taken raw (CDR bytes) through one rclpy wait set, no executor."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.subs: list[Any] = []
        self._handles: list[Any] = []
        self._ws: Any = None
        self._single: dict[int, Any] = {}

    def add(self, msgtype: type, topic: str, qos: Any) -> int:
        """Subscribe; returns the subscription's index (messages are taken with ``take``)."""
        sub = self.node.create_subscription(msgtype, topic, lambda _m: None, qos, raw=True)
        self.subs.append(sub)
        self._handles.append(sub.handle)
        self._ws = None
        return len(self.subs) - 1

    def take(self, index: int) -> bytes | None:
        sub = self.subs[index]
        got = self._handles[index].take_message(sub.msg_type, True)
        return None if got is None else got[0]

    def wait_one(self, index: int, timeout_s: float) -> None:
        """Block until subscription ``index`` has data or ``timeout_s`` passes."""
        ctx = self.node.context
        ws = self._single.get(index)
        h = self._handles[index]
        with ctx.handle, h:
            if ws is None:
                ws = self._single[index] = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, ctx.handle)
            ws.clear_entities()
            ws.add_subscription(h)
            ws.wait(int(timeout_s * 1e9))

    def wait(self, timeout_s: float) -> None:
        """Block until a subscription has data or ``timeout_s`` passes."""
        ctx = self.node.context
        with ctx.handle:
            if self._ws is None:
                self._ws = _rclpy.WaitSet(len(self._handles), 0, 0, 0, 0, 0, ctx.handle)
            ws = self._ws
            ws.clear_entities()
            for h in self._handles:
                with h:
                    ws.add_subscription(h)
            ws.wait(int(timeout_s * 1e9))


def wait_until(cond: Callable[[], bool], timeout_s: float, what: str, node: str,
               poll_s: float = 0.05) -> None:
    """Poll ``cond`` until true; GraphError naming ``node`` and ``what`` on timeout."""
    end = time.monotonic() + timeout_s
    while not cond():
        if Stop.requested:
            raise Interrupted
        if time.monotonic() > end:
            raise GraphError(f"node {node}: timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(poll_s)


def publisher_nodes(node: Node, topic: str) -> list[str]:
    """Names of the nodes publishing ``topic`` (resolved with the node's namespace)."""
    name = node.resolve_topic_name(topic)
    return [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
            for i in node.get_publishers_info_by_topic(name)]


def print_summary(summary: dict[str, Any]) -> None:
    """One JSON line on stdout, prefixed, for the launcher and the benchmark."""
    print("HYDRIG_SUMMARY " + json.dumps(summary), flush=True)


def serve_node(node_name: str, loop: Callable[[Node, Callable[[], None]], int]) -> int:
    """The body of a node with a loop of its own (recorder, player, residual monitor, replay
    driver): a ``Node`` whose parameter services a :class:`ServiceThread` answers; ``loop``
    gets the node and the thread's ``start``, to call once every parameter is declared."""
    node = Node(node_name)
    services = ServiceThread(node)
    try:
        return loop(node, services.start)
    finally:
        services.stop()
        node.destroy_node()


def run_main(name: str, body: Callable[[Sequence[str]], int | None],
             args: Sequence[str] | None = None) -> int:
    """main() of every node: rclpy init, Ctrl-C / SIGTERM and external shutdown as a normal
    end, HydrigError (GraphError, ConfigError) reported on stderr with exit code 1."""
    argv = list(sys.argv if args is None else args)
    Stop.install()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # a bad --ros-args line
        print(f"{name}: error: {exc}", file=sys.stderr, flush=True)
        return 2
    rc = 0
    try:
        rc = int(body(argv) or 0)
    except (KeyboardInterrupt, ExternalShutdownException, Interrupted):
        rc = 0
    except HydrigError as exc:
        print(f"{name}: error: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        rc = 1
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()
    return rc
