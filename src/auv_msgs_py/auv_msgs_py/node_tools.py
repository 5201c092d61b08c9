"""What every auv-ftc node does the same way: declare and validate parameters, report on
``/diagnostics``, and run with the Jazzy shutdown idiom.
"""

from __future__ import annotations

import array
import math
import os
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from auv_msgs_py.contract import DIAGNOSTICS
from auv_msgs_py.timebase import stamp_parts

# names rclpy declares itself, or that every node shares through the params file's /**
FOREIGN_PARAMETERS = ("use_sim_time", "start_type_description_service", "qos_overrides")


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter: default (which fixes its type), description, range, mutability."""

    name: str
    default: Any
    description: str
    read_only: bool = False
    lo: float | None = None
    hi: float | None = None

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor (ranges only for scalar numbers, as ROS 2 supports)."""
        d = ParameterDescriptor(
            name=self.name, description=self.description, read_only=self.read_only
        )
        if self.lo is not None and self.hi is not None and not isinstance(self.default, bool):
            if isinstance(self.default, int):
                d.integer_range = [
                    IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=0)
                ]
            elif isinstance(self.default, float):
                d.floating_point_range = [
                    FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi), step=0.0)
                ]
        return d


SCENARIO_SPECS = (
    ParamSpec("scenario.name", "unnamed", "scenario name (metadata)", read_only=True),
    ParamSpec("scenario.duration", 200.0, "simulated horizon (s)", read_only=True, lo=0.0, hi=1e6),
    ParamSpec(
        "scenario.control_period", 0.01, "Ts, control period (s)", read_only=True, lo=1e-4, hi=1.0
    ),
)


def _coerce(value: Any, default: Any) -> Any:
    """An integer where the spec wants a double (``start: 40`` for ``40.0``) is accepted."""
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if (
        isinstance(default, list)
        and default
        and isinstance(default[0], float)
        and isinstance(value, list)
    ):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def declare(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare every spec and return the declared values (:func:`values`); a params-file value
    of a compatible numeric type is coerced (an integer for a double).
    """
    overrides: dict[str, Parameter] = getattr(node, "_parameter_overrides", {})
    for spec in specs:
        value = spec.default
        if spec.name in overrides:
            value = _coerce(overrides[spec.name].value, spec.default)
        node.declare_parameter(spec.name, value, spec.descriptor(), ignore_override=True)
    return values(node, specs)


def values(
    node: Node, specs: Sequence[ParamSpec], changes: Sequence[Parameter] = ()
) -> dict[str, Any]:
    """Current parameter values, with ``changes`` applied on top (for validating a change)."""
    out = {s.name: _plain(node.get_parameter(s.name).value) for s in specs}
    for p in changes:
        if p.name in out:
            out[p.name] = _plain(p.value)
    return out


def _plain(value: Any) -> Any:
    """ROS arrays (``array.array``) as lists, so the builders see what a params file gives."""
    return list(value) if isinstance(value, array.array) else value


def validator(
    node: Node, specs: Sequence[ParamSpec], check: Callable[[dict[str, Any]], None]
) -> Callable[[list[Parameter]], SetParametersResult]:
    """An ``on_set_parameters`` callback: refuse non-finite numbers, out-of-range arrays, and
    whatever ``check`` (building the core objects from the candidate values) raises.

    Parameters the node does not own (``use_sim_time`` ...) pass through untouched; the node keeps
    all its previous values when a change is refused (ROS 2 applies all or none).
    """
    known = {s.name: s for s in specs}

    def callback(params: list[Parameter]) -> SetParametersResult:
        for p in params:
            spec = known.get(p.name)
            if spec is None:
                continue
            vals = p.value if isinstance(p.value, list | tuple) else [p.value]
            for v in vals:
                if isinstance(v, float) and not math.isfinite(v):
                    return SetParametersResult(
                        successful=False, reason=f"{p.name}: non-finite value {v}"
                    )
                if isinstance(v, int | float) and not isinstance(v, bool):
                    low = spec.lo is not None and v < spec.lo
                    if low or (spec.hi is not None and v > spec.hi):
                        return SetParametersResult(
                            successful=False,
                            reason=f"{p.name}: {v} outside [{spec.lo}, {spec.hi}]",
                        )
        try:
            check(values(node, specs, params))
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback


def diagnostic(
    node: Node, level: bytes, message: str, entries: dict[str, Any] | None = None, stamp_ns: int = 0
) -> DiagnosticArray:
    """A ``DiagnosticArray`` with this node's status (level: OK, WARN or ERROR)."""
    arr = DiagnosticArray()
    sec, nsec = stamp_parts(stamp_ns)
    arr.header.stamp.sec, arr.header.stamp.nanosec = sec, nsec
    st = DiagnosticStatus(level=level, name=node.get_fully_qualified_name(), message=message)
    st.hardware_id = "auv-ftc"
    st.values = [
        KeyValue(key=str(k), value=repr(v) if isinstance(v, float) else str(v))
        for k, v in (entries or {}).items()
    ]
    arr.status = [st]
    return arr


def diagnostics_publisher(node: Node) -> Any:
    """The node's ``/diagnostics`` publisher."""
    return node.create_publisher(DIAGNOSTICS.msg_type, DIAGNOSTICS.name, DIAGNOSTICS.qos)


LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = (
    DiagnosticStatus.OK,
    DiagnosticStatus.WARN,
    DiagnosticStatus.ERROR,
)


def run(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Jazzy ``main()``: init, spin until Ctrl-C or external shutdown, destroy, try_shutdown.

    The EventsExecutor is used unless ``AUV_FTC_EXECUTOR=single``. A node whose construction
    fails (bad parameters) prints the reason and exits with code 1.
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        if os.environ.get("AUV_FTC_EXECUTOR", "events") == "events":
            # about twice the lock-step rate of the SingleThreadedExecutor (docs/interfaces.md);
            # its spin() without a timeout busy-loops, so spin_once with one
            executor = EventsExecutor()
            executor.add_node(node)
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, TypeError) as exc:
        print(f"[FATAL] {exc}", flush=True)
        code = 1
    finally:
        # a second Ctrl-C (or a launcher forwarding the first) must not cut the cleanup short
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def specs_from_dataclass(
    instance: Any,
    prefix: str,
    descriptions: dict[str, str],
    ranges: dict[str, tuple[float, float]] | None = None,
    read_only: Sequence[str] = (),
) -> list[ParamSpec]:
    """Parameter specs for the fields of a config dataclass (tuples become lists)."""
    from dataclasses import fields

    out = []
    for f in fields(instance):
        if f.name.startswith("_"):
            continue
        default = getattr(instance, f.name)
        if isinstance(default, tuple):
            default = [float(v) for v in default]
        lo, hi = (ranges or {}).get(f.name, (None, None))
        out.append(
            ParamSpec(
                prefix + f.name,
                default,
                descriptions.get(f.name, f.name.replace("_", " ")),
                read_only=f.name in read_only,
                lo=lo,
                hi=hi,
            )
        )
    return out
