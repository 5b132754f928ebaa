"""Small rclpy helpers shared by the nodes: a raw-message wait set, a service thread for the
parameter services, read-only parameters, stop signals, main().

The step loops do not use executors or ``spin_once`` (DESIGN.md, "Measured on this
machine"): they wait on an rclpy wait set and take serialised messages straight from the
subscriptions' handles.
"""

from __future__ import annotations

import contextlib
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

from ..errors import ConfigError, GraphError, HydrigError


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
    refused ("read-only") instead of answering "successful" and changing nothing.

    A float parameter given as an integer (``-p duration:=10``) is taken as that float; any
    other type mismatch is a :class:`ConfigError` naming the parameter, the type expected
    and the value given."""
    from rcl_interfaces.msg import ParameterDescriptor

    given = node._parameter_overrides.get(name)
    if given is not None:
        node._parameter_overrides[name] = _coerced(node.get_name(), name, default, given)
    return node.declare_parameter(
        name, default, ParameterDescriptor(read_only=True, description=description))


def declare_component_values(node: Node, cfg: Any, components: Sequence[str]) -> list[str]:
    """Declare the config's values of the node's ``components`` as read-only parameters
    ``<component>.<key>`` (numbers, booleans, strings with their units as the YAML gives
    them, lists of numbers), so that ``ros2 param list/get`` show the physical values a node
    runs with, and ``ros2 param set`` on one is refused as read-only with a description that
    says where it comes from and how to change it (the ``overrides`` parameter at start; the
    component values are the config's, not the node's). Returns the names declared."""
    from rcl_interfaces.msg import ParameterDescriptor

    out = []
    comps = (cfg.raw.get("components") or {}) if hasattr(cfg, "raw") else {}
    for comp in components:
        for key, value in (comps.get(comp) or {}).items():
            if isinstance(value, list) and value and all(
                    isinstance(v, int | float) and not isinstance(v, bool) for v in value):
                value = [float(v) for v in value]
            elif isinstance(value, str):  # (an override's "8e-6" is the number it gives)
                with contextlib.suppress(ValueError):
                    value = float(value)
            elif not isinstance(value, bool | int | float):
                continue
            name = f"{comp}.{key}"
            if node.has_parameter(name):
                continue
            text = (f"components.{comp}.{key} of {cfg.source}; read once at start: change it "
                    f"with -p overrides:='{comp}.{key}=VALUE' (or in the YAML)")
            node.declare_parameter(name, value, ParameterDescriptor(read_only=True,
                                                                    description=text))
            out.append(name)
    return out


def _coerced(node: str, name: str, default: Any, given: Parameter) -> Parameter:
    want = Parameter.Type.from_parameter_value(default)
    if given.type_ == want:
        return given
    if want == Parameter.Type.DOUBLE and given.type_ == Parameter.Type.INTEGER:
        return Parameter(name, Parameter.Type.DOUBLE, float(given.value))
    raise ConfigError(f"node {node}: parameter {name!r} expects {_TYPE_TEXT.get(want, want)} "
                      f"(default {default!r}), got {given.value!r} "
                      f"({_TYPE_TEXT.get(given.type_, given.type_)})")


_TYPE_TEXT = {Parameter.Type.DOUBLE: "a float", Parameter.Type.INTEGER: "an integer",
              Parameter.Type.BOOL: "a bool (true/false)", Parameter.Type.STRING: "a string"}

ParamTable = Sequence[tuple[str, Any, str]]


def declare_all(node: Node, table: ParamTable) -> dict[str, Any]:
    """Declare every parameter of ``table`` (``(name, default, description)`` rows) with
    :func:`declare_fixed` and return their values; a parameter given on the command line or
    in a params file that the table does not know is a :class:`ConfigError` that lists the
    known ones (rclpy itself would ignore it silently)."""
    known = {row[0] for row in table} | set(node._parameters)
    unknown = sorted(set(node._parameter_overrides) - known)
    if unknown:
        raise ConfigError(f"node {node.get_name()}: unknown parameter(s) "
                          f"{', '.join(unknown)}; known: {', '.join(sorted(known))}")
    return {name: declare_fixed(node, name, default, text).value
            for name, default, text in table}


def help_text(prog: str, doc: str, table: ParamTable) -> str:
    """``--help`` of a node: its docstring and its parameters with defaults."""
    width = max((len(r[0]) for r in table), default=4)
    rows = [f"  {name:<{width}}  {default!r:<14} {text}" for name, default, text in table]
    return (f"usage: {prog} [--ros-args -p NAME:=VALUE ... | --params-file FILE "
            f"| -r __node:=NAME | -r __ns:=/NS]\n\n{doc.strip()}\n\nparameters (read once, at "
            f"start; unknown ones are refused; integers are taken for floats):\n"
            + "\n".join(rows) + "\n")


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
        """Wait on the services and the publishers' QoS events; poll the subscriptions' QoS
        events once per ``period_s``. A subscription's event wakes a wait set whenever the
        subscription holds unread data (rmw_cyclonedds attaches the events to the reader's
        status condition, DATA_AVAILABLE included), and the lockstep loop's subscriptions
        nearly always do: waiting on them made this thread spin, holding the GIL against
        the step loop (measured: more CPU than the loop itself, and each publish waiting for
        the GIL). A zero-timeout wait on them tells which are really ready."""
        from rclpy.event_handler import EventHandler

        ctx = self.node.context
        ws = ws_sub = None
        shape = (0, 0, 0)
        next_poll = 0.0
        while not self._stop.is_set() and ctx.ok():
            # re-read each round: an observer subscribes after the thread has started
            srvs = list(self.node.services)
            events = [w for w in self.node.waitables if isinstance(w, EventHandler)]
            sub_events = [ev for ev in events if _is_subscription_event(ev)]
            pub_events = [ev for ev in events if not _is_subscription_event(ev)]
            if not srvs and not events:
                self._stop.wait(self.period_s)
                continue
            try:
                with ctx.handle:
                    if ws is None or shape != (len(srvs), len(pub_events), len(sub_events)):
                        shape = (len(srvs), len(pub_events), len(sub_events))
                        ws = _rclpy.WaitSet(0, 0, 0, 0, len(srvs), len(pub_events),
                                            ctx.handle)
                        ws_sub = _rclpy.WaitSet(0, 0, 0, 0, 0, len(sub_events), ctx.handle)
                    ws.clear_entities()
                    for srv in srvs:
                        with srv.handle:
                            ws.add_service(srv.handle)
                    for ev in pub_events:
                        ev.add_to_wait_set(ws)
                    if srvs or pub_events:
                        ws.wait(int(self.period_s * 1e9))
                if not (srvs or pub_events):
                    self._stop.wait(self.period_s)
                ready = [ev for ev in pub_events if ev.is_ready(ws)]
                if sub_events and time.monotonic() >= next_poll:
                    next_poll = time.monotonic() + self.period_s
                    with ctx.handle:
                        ws_sub.clear_entities()
                        for ev in sub_events:
                            ev.add_to_wait_set(ws_sub)
                        ws_sub.wait(0)
                    ready += [ev for ev in sub_events if ev.is_ready(ws_sub)]
                for ev in ready:  # QoS events: their callbacks report by topic name
                    if (info := ev.take_data()) is not None:
                        try:
                            ev.callback(info)
                        except Exception as exc:
                            self.node.get_logger().error(f"QoS event callback: {exc}")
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


def _is_subscription_event(ev: Any) -> bool:
    return type(ev.event_type).__name__.startswith("rcl_subscription")


class QosReport:
    """QoS event callbacks that name the topic, the peers and the policy.

    rclpy runs event callbacks only from an executor; the project's loops have none, so
    :class:`ServiceThread` waits on the node's event handlers and calls these. An
    incompatible publisher or subscriber (a best-effort driver beside a reliable recorder,
    a transient-local request against a volatile publisher) is logged as a warning by the
    node that cannot talk to it, once per change, and kept in ``events`` for the summary;
    ``on_incompatible(topic, policy)`` lets a node react (the recorder re-subscribes)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.events: list[str] = []
        self.lost: dict[str, int] = {}
        self.on_incompatible: Callable[[str, str], None] | None = None

    def _peers(self, topic: str, publishers: bool) -> str:
        try:
            infos = (self.node.get_publishers_info_by_topic(topic) if publishers
                     else self.node.get_subscriptions_info_by_topic(topic))
        except Exception:
            return "?"
        return ", ".join(f"{i.node_namespace.rstrip('/')}/{i.node_name} "
                         f"({i.qos_profile.reliability.name.lower()}, "
                         f"{i.qos_profile.durability.name.lower()})" for i in infos) or "?"

    def subscription(self, topic: str, profile: Any) -> Any:
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.qos import qos_policy_name_from_kind

        resolved = self.node.resolve_topic_name(topic)

        def incompatible(event: Any) -> None:
            policy = qos_policy_name_from_kind(event.last_policy_kind)
            text = (f"QoS incompatible on topic {resolved}: a publisher offers a {policy} "
                    f"policy that this subscription ({profile.reliability.name.lower()}, "
                    f"{profile.durability.name.lower()}) cannot match; no messages from it "
                    f"reach {self.node.get_name()}. Publishers: "
                    f"{self._peers(resolved, True)}")
            self._warn(text)
            if self.on_incompatible is not None:
                self.on_incompatible(topic, policy)

        def lost(event: Any) -> None:
            self.lost[resolved] = int(event.total_count)
            self._warn(f"topic {resolved}: {event.total_count_change} message(s) lost in "
                       f"transit ({event.total_count} in all)")

        return SubscriptionEventCallbacks(incompatible_qos=incompatible, message_lost=lost)

    def publisher(self, topic: str, profile: Any) -> Any:
        from rclpy.event_handler import PublisherEventCallbacks
        from rclpy.qos import qos_policy_name_from_kind

        resolved = self.node.resolve_topic_name(topic)

        def incompatible(event: Any) -> None:
            policy = qos_policy_name_from_kind(event.last_policy_kind)
            self._warn(f"QoS incompatible on topic {resolved}: a subscriber requests a "
                       f"{policy} policy that this publisher ({profile.reliability.name.lower()}, "
                       f"{profile.durability.name.lower()}) does not offer; it receives "
                       f"nothing from {self.node.get_name()}. Subscribers: "
                       f"{self._peers(resolved, False)}")

        return PublisherEventCallbacks(incompatible_qos=incompatible)

    def _warn(self, text: str) -> None:
        self.events.append(text)
        self.node.get_logger().warning(text)


class ReportingNode(Node):
    """A Node whose publishers and subscriptions report QoS incompatibilities by topic name
    (:class:`QosReport`; the events are served by :class:`ServiceThread`)."""

    qos_report: QosReport

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        self.qos_report = QosReport(self)  # before Node.__init__ makes its own publishers
        super().__init__(node_name, **kwargs)

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any,
                         **kwargs: Any) -> Any:
        kwargs.setdefault("event_callbacks", self.qos_report.publisher(topic, qos_profile))
        return super().create_publisher(msg_type, topic, qos_profile, **kwargs)

    def create_subscription(self, msg_type: Any, topic: str, callback: Any, qos_profile: Any,
                            **kwargs: Any) -> Any:
        kwargs.setdefault("event_callbacks", self.qos_report.subscription(topic, qos_profile))
        return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)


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
    node = ReportingNode(node_name)
    services = ServiceThread(node)
    try:
        return loop(node, services.start)
    finally:
        services.stop()
        node.destroy_node()


def wants_help(argv: Sequence[str]) -> bool:
    """``-h`` / ``--help`` before any ``--ros-args``."""
    head = list(argv[1:])
    if "--ros-args" in head:
        head = head[:head.index("--ros-args")]
    return "-h" in head or "--help" in head


def run_main(name: str, body: Callable[[Sequence[str]], int | None],
             args: Sequence[str] | None = None, *, doc: str = "",
             table: ParamTable = ()) -> int:
    """main() of every node: ``--help`` (docstring and parameters), rclpy init, Ctrl-C /
    SIGTERM and external shutdown as a normal end, HydrigError (GraphError, ConfigError)
    reported on stderr with exit code 1."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        sys.stdout.write(help_text(name, doc, table))
        return 0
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
