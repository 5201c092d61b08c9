"""``foxglove`` node: a Foxglove WebSocket server (``foxglove-sdk``, subprotocol
``foxglove.sdk.v1``) showing the running graph to Foxglove or Lichtblick.

- Every contract topic passes through as the raw CDR bytes DDS delivered (no decode), with its
  ``ros2msg`` schema, so the plot and raw-message panels show the real ROS messages. Every topic
  is advertised; a DDS reader exists only while some client subscribes to its channel, and it
  is read ``relay.rate`` times per wall second (no callback per sample): of a per-sample topic
  the newest sample, of the others every message.
- The 3D scene (:mod:`auv_ftc_ros.builders.recording.scene`: ``/tf`` and ``auv/scene/markers``) is
  built from the newest sample at ``scene.rate`` frames per wall second, whatever the control rate.
- The graph's parameters are the server's parameters (``/NODE.NAME``, as foxglove_bridge names
  them): a change from the Parameters panel is a ``SetParameters`` call on the node, so it goes
  through the node's own validation; a refusal comes back as an error status with the node's
  reason, and the value shown is the node's, unchanged.

Nothing here blocks the graph: ``Channel.log`` hands the bytes to the SDK, whose per-client queue
(``backlog`` messages) drops the oldest data of a client that does not read.
"""

from __future__ import annotations

import threading
from typing import Any

from foxglove.websocket import Capability, ServerListener
from rcl_interfaces.msg import ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.parameter import parameter_value_to_python

import foxglove
from auv_ftc_ros.builders.node_params import foxglove_specs
from auv_ftc_ros.builders.recording.scene import (
    SCENE_INPUTS,
    SceneBuilder,
    SceneTracker,
    ros2msg_schema,
)
from auv_msgs_py import contract
from auv_msgs_py.lifecycle import destroyed_on_failure
from auv_msgs_py.node_tools import (
    as_declared_type,
    declare,
    msg_class,
    plain_value,
    qos_profile,
    run,
)
from auv_msgs_py.pinned import Reader

SERVICE_TIMEOUT_S = 5.0


class LiveView:
    """The Foxglove server of a node: channels for every topic of the graph, the scene, the
    parameter capability. ``relay`` forwards one raw message; the host node decides where the
    messages come from (its own readers: the recorder; taps on demand: the foxglove node).

    Args:
        node: the host node (its executor completes the parameter calls and runs the scene timer).
        host, port: where the server listens (port 0: any free one).
        scene_rate: scene frames per wall second.
        backlog: messages queued per client before its oldest are dropped.

    """

    def __init__(self, node: Node, host: str, port: int, scene_rate: float, backlog: int) -> None:
        self.node = node
        ns = node.get_namespace()
        self.ctx = foxglove.Context()
        self.frames = self.relayed = 0
        self.tracker = SceneTracker()
        self.builder = SceneBuilder()
        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        self.topics = {
            contract.resolve(t.name, ns): t for t in (*contract.TOPICS, contract.PARAMETER_EVENTS)
        }
        self.channels = {name: self._channel(name, t.type_name) for name, t in self.topics.items()}
        self.scene_channels = {
            t.name: self._channel(contract.resolve(t.name, ns), t.type_name)
            for t in contract.SCENE_TOPICS
        }
        self.scene_names = {contract.resolve(t.name, ns) for t in contract.SCENE_TOPICS}
        self.scene_inputs = {contract.resolve(t.name, ns) for t in SCENE_INPUTS}
        self._watchers: dict[str, set[int]] = {}  # resolved topic -> client ids (server thread)
        self._lock = threading.Lock()
        self._param_clients = {
            (n, srv): node.create_client(srv_type, f"{contract.resolve(n, ns)}/{srv}")
            for n in contract.NODES
            for srv, srv_type in _services().items()
        }
        self.server = foxglove.start_server(
            name="auv-ftc",
            host=host,
            port=port,
            context=self.ctx,
            capabilities=[Capability.Parameters],
            server_listener=_Listener(self),
            supported_encodings=["cdr"],
            message_backlog_size=backlog,
        )
        self.url = f"ws://{host}:{self.server.port}"
        node.get_logger().info(f"foxglove: {self.url}")
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(1.0 / scene_rate, self._scene, clock=steady)

    def _channel(self, name: str, type_name: str) -> Any:
        schema = foxglove.Schema(
            name=type_name, encoding="ros2msg", data=ros2msg_schema(type_name).encode()
        )
        return foxglove.Channel(name, message_encoding="cdr", schema=schema, context=self.ctx)

    def relay(self, resolved: str, data: bytes, log_ns: int) -> None:
        """Forward one raw message of topic ``resolved`` (and feed the scene from it)."""
        self.channels[resolved].log(data, log_time=log_ns)
        self.relayed += 1
        if resolved in self.scene_inputs:
            self.tracker.feed(self.topics[resolved].name, data)

    def watch(self, client: int, topic: str, on: bool) -> None:
        """A client subscribed to (``on``) or left a channel (called from the server's thread)."""
        with self._lock:
            ids = self._watchers.setdefault(topic, set())
            (ids.add if on else ids.discard)(client)

    def watched(self) -> set[str]:
        """The graph's topics some client watches (the scene's inputs when it watches the scene)."""
        with self._lock:
            wanted = {t for t, ids in self._watchers.items() if ids}
        if wanted & self.scene_names:
            wanted |= self.scene_inputs
        return wanted & set(self.topics)

    def _scene(self) -> None:
        state = self.tracker.newest
        if state is None:
            return
        t = self._wall.now().nanoseconds
        for topic, data in self.builder.frame(state).items():
            self.scene_channels[topic].log(data, log_time=t)
        self.frames += 1

    def call(self, node: str, srv: str, request: Any) -> Any:
        """A parameter service call on ``node`` (from the server's thread; the host's executor
        completes it).
        """
        client = self._param_clients[(node, srv)]
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
            raise TimeoutError(f"/{node} has no {srv} service")
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(SERVICE_TIMEOUT_S):
            raise TimeoutError(f"/{node}/{srv} did not answer within {SERVICE_TIMEOUT_S:g} s")
        return future.result()

    def stop(self) -> None:
        """Stop the server (print, not the logger: after Ctrl-C /rosout is already gone)."""
        # a client that never reads can hold a graceful close: give it a second, no more
        closing = threading.Thread(target=self.server.stop, daemon=True)
        closing.start()
        closing.join(1.0)
        print(
            f"foxglove: stopped after {self.relayed} messages and {self.frames} scene frames",
            flush=True,
        )


class FoxgloveNode(Node):
    """The live view on its own (``ros2 run auv_ftc_ros foxglove``): reads, on demand, the
    topics some client watches, ``relay.rate`` times per wall second (see module docstring).
    """

    @destroyed_on_failure
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(contract.FOXGLOVE, **kwargs)
        vals = declare(self, foxglove_specs())
        self.view = LiveView(self, vals["host"], vals["port"], vals["scene.rate"], vals["backlog"])
        self._readers: dict[str, Reader] = {}  # no executor takes from them: the relay timer
        self._wall = Clock(clock_type=ClockType.SYSTEM_TIME)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._reconcile, clock=steady)
        self.create_timer(1.0 / vals["relay.rate"], self._relay, clock=steady)

    def _reconcile(self) -> None:
        """Create and destroy readers (in the executor's thread) to match the watchers."""
        wanted = self.view.watched()
        for name in wanted - set(self._readers):
            topic = self.view.topics[name]
            # per-sample topics: only the newest sample matters to a viewer, and a depth-1
            # reader lets DDS overwrite the rest without a Python callback each
            depth = 1 if topic in contract.PER_SAMPLE else 50
            qos = contract.QosSpec(reliable=False, depth=depth, transient_local=False)
            self._readers[name] = Reader(self, msg_class(topic.type_name), name, qos_profile(qos))
        for name in set(self._readers) - wanted:
            self._readers.pop(name).close()

    def _relay(self) -> None:
        t = self._wall.now().nanoseconds
        for name, reader in self._readers.items():
            while (got := reader.take()) is not None:
                self.view.relay(name, got[0], t)

    def destroy_node(self) -> None:
        """Stop the server before the node goes."""
        self.view.stop()
        super().destroy_node()


def _services() -> dict[str, Any]:
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters

    return {
        "list_parameters": ListParameters,
        "get_parameters": GetParameters,
        "set_parameters": SetParameters,
    }


def _split(name: str) -> tuple[str, str]:
    """``/actuator_channel.fault.u.loe`` -> (``actuator_channel``, ``fault.u.loe``)."""
    node, _, param = name.lstrip("/").partition(".")
    if node not in contract.NODES or not param:
        raise KeyError(f"{name}: expected /NODE.NAME with NODE one of {', '.join(contract.NODES)}")
    return node, param


class _Listener(ServerListener):
    """The server's parameter capability, mapped onto the nodes' parameter services."""

    def __init__(self, view: LiveView) -> None:
        self.view = view

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.view.watch(client.id, channel.topic, True)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self.view.watch(client.id, channel.topic, False)

    def on_get_parameters(
        self, client: Any, param_names: list[str], request_id: str | None = None
    ) -> list[Any]:
        from foxglove.websocket import Parameter
        from rcl_interfaces.srv import GetParameters, ListParameters

        wanted: dict[str, list[str]] = {}
        if not param_names:
            for node in contract.NODES:
                res = self.view.call(node, "list_parameters", ListParameters.Request())
                wanted[node] = list(res.result.names)
        for name in param_names:
            try:
                node, param = _split(name)
            except KeyError:
                continue
            wanted.setdefault(node, []).append(param)
        out = []
        for node, names in wanted.items():
            res = self.view.call(node, "get_parameters", GetParameters.Request(names=names))
            for param, value in zip(names, res.values, strict=True):
                native = parameter_value_to_python(value)
                if native is not None:
                    out.append(Parameter(f"/{node}.{param}", value=plain_value(native)))
        return out

    def on_set_parameters(
        self, client: Any, parameters: list[Any], request_id: str | None = None
    ) -> list[Any]:
        from foxglove.websocket import StatusLevel
        from rcl_interfaces.srv import GetParameters, SetParameters

        names = []
        for p in parameters:
            try:
                node, param = _split(p.name)
            except KeyError as exc:
                self.view.server.publish_status(str(exc), StatusLevel.Error)
                continue
            names.append(p.name)
            current = self.view.call(node, "get_parameters", GetParameters.Request(names=[param]))
            type_id = current.values[0].type
            if type_id == ParameterType.PARAMETER_NOT_SET:
                self.view.server.publish_status(f"{p.name}: unknown parameter", StatusLevel.Error)
                continue
            try:  # a value of another type goes on to the node, which refuses it with its reason
                ros = RosParameter(param, value=as_declared_type(p.get_value(), type_id))
            except (TypeError, ValueError) as exc:  # no ROS type holds it (a dict, mixed lists)
                self.view.server.publish_status(f"{p.name}: {exc}", StatusLevel.Error)
                continue
            request = SetParameters.Request(parameters=[ros.to_parameter_msg()])
            res = self.view.call(node, "set_parameters", request)
            result = res.results[0]
            if not result.successful:
                self.view.server.publish_status(
                    f"{p.name} refused: {result.reason}", StatusLevel.Error
                )
                self.view.node.get_logger().warning(f"{p.name} refused: {result.reason}")
        return self.on_get_parameters(client, names, request_id)


def main(args: list[str] | None = None) -> int:
    """``ros2 run auv_ftc_ros foxglove``."""
    return run(FoxgloveNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
