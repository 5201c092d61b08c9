"""``auv-ftc param list|get|set NODE [NAME] [VALUE]``: ``ros2 param`` for installs without it.

Talks to the standard ``rcl_interfaces`` parameter services of the node, so it works on any
ROS 2 node, and the real ``ros2 param`` works on ours. Values are parsed as YAML
(``0.5``, ``true``, ``[2.0, 2.0]``, ``step``) by the project's one reader
(:mod:`auv_msgs_py.yaml_io`), so ``1e-2`` is a double, where ``ros2 param set`` (YAML 1.1) sends
the string ``'1e-2'``; text that is not YAML is sent as the string it is. An integer given for a
double parameter is sent as a double (``ros2 param`` would refuse it as a type change).
"""

from __future__ import annotations

import argparse
import difflib
import os
import sys
from typing import Any

from auv_msgs_py.yaml_io import DuplicateKeyError, YamlError, load_text

TYPE_NAMES = {
    1: "Boolean value is: {}",
    2: "Integer value is: {}",
    3: "Double value is: {}",
    4: "String value is: {}",
    5: "Byte array value is: {}",
    6: "Boolean values are: {}",
    7: "Integer values are: {}",
    8: "Double values are: {}",
    9: "String values are: {}",
}


def _node_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def _value_of(pv: Any) -> Any:
    from rclpy.parameter import parameter_value_to_python

    return parameter_value_to_python(pv)


def parse_value(text: str) -> Any:
    """A ``param set`` VALUE as YAML (``1e-2`` a float, ``40`` an int, ``[1.0, 2]`` a list);
    text that is not YAML is the string as written.

    Raises:
        DuplicateKeyError: a mapping that gives a key twice (no parameter is a mapping, but
            the key should not vanish silently).

    """
    try:
        return load_text(text, f"value {text!r}")
    except DuplicateKeyError:
        raise
    except YamlError:
        return text


def _to_parameter(name: str, text: str, current_type: int) -> Any:
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rclpy.parameter import Parameter

    from auv_msgs_py.node_tools import as_declared_type

    value = as_declared_type(parse_value(text), current_type)
    msg: ParameterMsg = Parameter(name, value=value).to_parameter_msg()
    return msg


class _Client:
    def __init__(self, node_name: str, timeout: float, domain_id: int | None) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from auv_msgs_py.node_tools import init_context

        self.rclpy = rclpy
        self.target = _node_name(node_name)
        self.timeout = timeout
        self.node: Any = None
        self.executor: Any = None
        self.context = rclpy.Context()
        # the graphs auv-ftc sil starts discover on this host only; the environment may say more
        init_context(
            self.context, domain_id, os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        )
        try:
            self.node = rclpy.create_node(f"auv_ftc_param_{os.getpid()}", context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except BaseException:
            self.close()  # nothing of it left for the garbage collector (auv_msgs_py.lifecycle)
            raise

    def call(self, srv_type: Any, service: str, request: Any) -> Any:
        cli = self.node.create_client(srv_type, f"{self.target}/{service}")
        if not cli.wait_for_service(timeout_sec=self.timeout):
            raise SystemExit(
                f"Node not found: {self.target} (no {service} service within {self.timeout:g} s)"
            )
        fut = cli.call_async(request)
        self.executor.spin_until_future_complete(fut, timeout_sec=self.timeout)
        if not fut.done():
            raise SystemExit(f"{self.target}/{service} did not answer within {self.timeout:g} s")
        return fut.result()

    def close(self) -> None:
        """Shut the executor down, destroy the node, shut the context down: what was made."""
        from auv_msgs_py import lifecycle

        lifecycle.close(self.executor, self.node, self.context)


def run(args: argparse.Namespace) -> int:
    """Execute one ``param`` subcommand; returns the exit code."""
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters

    client = _Client(args.node, args.timeout, args.domain_id)
    try:
        if args.action == "list":
            res = client.call(ListParameters, "list_parameters", ListParameters.Request())
            print(f"{client.target}:")
            for name in sorted(res.result.names):
                print(f"  {name}")
            return 0
        if not args.name:
            print("auv-ftc param: NAME is required", file=sys.stderr)
            return 2
        got = client.call(GetParameters, "get_parameters", GetParameters.Request(names=[args.name]))
        if not got.values or got.values[0].type == 0:
            known = client.call(ListParameters, "list_parameters", ListParameters.Request())
            close = difflib.get_close_matches(args.name, list(known.result.names), n=3)
            hint = f" (did you mean {' or '.join(close)}?)" if close else ""
            print(
                f"auv-ftc param: unknown parameter `{args.name}` on {client.target}{hint}; "
                f"`auv-ftc param list {client.target}` lists them",
                file=sys.stderr,
            )
            return 2
        current = got.values[0]
        if args.action == "get":
            print(TYPE_NAMES.get(current.type, "{}").format(_value_of(current)))
            return 0
        if args.value is None:
            print("auv-ftc param set: VALUE is required", file=sys.stderr)
            return 2
        req = SetParameters.Request(parameters=[_to_parameter(args.name, args.value, current.type)])
        res = client.call(SetParameters, "set_parameters", req)
        result = res.results[0]
        if result.successful:
            print("Set parameter successful")
            return 0
        print(f"Setting parameter failed: {result.reason}", file=sys.stderr)
        return 1
    finally:
        client.close()


def add_parser(sub: Any) -> None:
    """Register ``param`` on the CLI's subparsers."""
    p = sub.add_parser("param", help="list, get or set a node's parameters (like ros2 param)")
    p.add_argument("action", choices=("list", "get", "set"))
    p.add_argument("node", help="node name, e.g. /actuator_channel")
    p.add_argument("name", nargs="?", help="parameter name")
    p.add_argument("value", nargs="?", help="new value (YAML)")
    p.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID of the graph (default: environment)"
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        help="time to discover the node's service, and for it to answer (s, default 10)",
    )
    p.set_defaults(func=run)
