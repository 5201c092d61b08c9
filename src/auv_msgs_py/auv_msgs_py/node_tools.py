"""What every auv-ftc node does the same way: declare and validate parameters, report on
``/diagnostics``, and run with the Jazzy shutdown idiom.
"""

from __future__ import annotations

import array
import faulthandler
import importlib
import os
import signal
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
import rclpy.task
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from auv_msgs_py.contract import (
    DIAGNOSTICS,
    OPTIONAL,
    READERS,
    RESOLVING_SOURCES,
    SOURCES_RESOLVED,
    QosSpec,
    Topic,
)
from auv_msgs_py.params import ParamSpec, check_value
from auv_msgs_py.realtime import RealtimeStatus, apply_realtime
from auv_msgs_py.source_gate import DEFAULT_RESOLVE_TIMEOUT_S, NO_PUBLISHER
from auv_msgs_py.timebase import stamp_parts, steady_ns
from auv_msgs_py.transport import loopback_environment


def init_context(
    context: rclpy.Context,
    domain_id: int | None = None,
    discovery_range: str = "LOCALHOST",
    **kwargs: Any,
) -> None:
    """``rclpy.init`` of an in-process context (a tool's, not a node process's) on ``domain_id``
    with discovery limited to ``discovery_range``, without touching the process environment
    for longer than the call: rclpy takes the domain id as an argument but the discovery range
    (and Fast DDS its profile) only from the environment, which rcl reads at init. A LOCALHOST
    participant goes on the local graph's loopback UDP (:mod:`auv_msgs_py.transport`), so that a
    tool joining the graph does not stall it, and is not stalled by others joining.
    """
    settings = {"ROS_AUTOMATIC_DISCOVERY_RANGE": discovery_range}
    if discovery_range == "LOCALHOST":
        settings.update(loopback_environment(os.environ))
    saved = {key: os.environ.get(key) for key in settings}
    os.environ.update(settings)
    try:
        rclpy.init(context=context, domain_id=domain_id, **kwargs)
    finally:
        for key, value in saved.items():
            if value is None:
                del os.environ[key]
            else:
                os.environ[key] = value


def msg_class(type_name: str) -> Any:
    """The rclpy message class of ``package/msg/Name``."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def qos_profile(spec: QosSpec, keep_all: bool = False) -> QoSProfile:
    """The rclpy profile of a contract QoS; ``keep_all`` for a reader that must lose nothing
    (pinned readers, the recorder's): a keep-last reader's history is shared by every writer of
    the topic, so one that floods it evicts the others' samples while the reader is slow (across
    containers a lost UDP datagram stalls a reliable reader until its repair, and a 3:1 flood of
    ``auv/control/mu`` cost the bag 22 of 400 commands); a keep-all reader refuses instead of
    evicting, and each reliable writer resends from its own history. Matching is unchanged
    (history is not a requested-offered policy).
    """
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE
        ),
    )


def publisher(node: Node, topic: Topic) -> Any:
    """A publisher of contract topic ``topic`` (its type, name and QoS)."""
    return node.create_publisher(msg_class(topic.type_name), topic.name, qos_profile(topic.qos))


def unmatched_readers(node: Node, pub: Any, names: Sequence[str]) -> str:
    """What writer ``pub`` of ``node`` still lacks before it publishes ('' when nothing): a
    reader of each node in ``names`` (in ``node``'s namespace) among the topic's readers the
    graph lists, and every listed reader matched to this writer (volatile: a sample published
    before a reader matched is lost to it).
    """
    return writer_readers(node, pub, names)[0]


def writer_readers(node: Node, pub: Any, names: Sequence[str]) -> tuple[str, set[str]]:
    """:func:`unmatched_readers` and the names of the nodes (in ``node``'s namespace) whose
    readers of ``pub``'s topic the graph lists, from one look at the graph.
    """
    readers = node.get_subscriptions_info_by_topic(pub.topic_name)
    ns = node.get_namespace()
    listed = {i.node_name for i in readers if i.node_namespace == ns}
    absent = [n for n in names if n not in listed]
    if absent:
        return f"{pub.topic_name}: no reader of {', '.join(absent)}", listed
    matched = pub.get_subscription_count()
    if matched < len(readers):
        return f"{pub.topic_name}: {matched} of {len(readers)} readers matched", listed
    return "", listed


def subscription(
    node: Node,
    topic: Topic,
    callback: Callable[..., None],
    raw: bool = True,
    keep_all: bool = False,
) -> Any:
    """A subscription to contract topic ``topic``; raw CDR bytes by default (the fast path);
    ``keep_all``: see :func:`qos_profile`.
    """
    return node.create_subscription(
        msg_class(topic.type_name), topic.name, callback, qos_profile(topic.qos, keep_all), raw=raw
    )


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of a spec (ranges only for scalar numbers, as ROS 2 supports)."""
    text = spec.description + (f" (one of: {', '.join(spec.choices)})" if spec.choices else "")
    d = ParameterDescriptor(name=spec.name, description=text, read_only=spec.read_only)
    if spec.lo is not None and spec.hi is not None and not isinstance(spec.default, bool):
        if isinstance(spec.default, int):
            d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=0)]
        elif isinstance(spec.default, float):
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi), step=0.0)
            ]
    return d


def declare(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare every spec (params-file and ``-p`` overrides apply, as in any ROS node) and return
    the declared values (:func:`values`), each checked against its spec as a live change is.

    Raises:
        ValueError: when an override has another type than the spec, saying which and how to
            write it (ROS 2 parameter types are strict: ``40`` is an integer, ``40.0`` a double),
            or a value the table refuses (:func:`auv_msgs_py.params.check_value`).

    """
    for spec in specs:
        try:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except InvalidParameterTypeException as exc:
            raise ValueError(
                f"{spec.name} must be {spec.type_name} (default {spec.default!r}): {exc}; "
                "write doubles with a decimal point (40.0, [2.0, 2.0])"
            ) from None
        except InvalidParameterValueException as exc:  # the descriptor's range refused it
            raise ValueError(f"{spec.name}: {_range_reason(spec, exc)}") from None
    declared = values(node, specs)
    where = node.get_name()
    for spec in specs:
        check_value(spec, declared[spec.name], where)
    return declared


def _range_reason(spec: ParamSpec, exc: InvalidParameterValueException) -> str:
    """Why rclpy refused an override of ``spec``: the allowed range when the spec has one
    (rclpy's message names neither the parameter nor the range), else rclpy's reason.
    """
    reason = str(exc).removesuffix(f": {spec.name}")
    if spec.lo is not None and spec.hi is not None:
        return f"out of range, must lie in [{spec.lo}, {spec.hi}] ({reason})"
    return reason


def values(
    node: Node, specs: Sequence[ParamSpec], changes: Sequence[Parameter] = ()
) -> dict[str, Any]:
    """Current parameter values, with ``changes`` applied on top (for validating a change)."""
    out = {s.name: plain_value(node.get_parameter(s.name).value) for s in specs}
    for p in changes:
        if p.name in out:
            out[p.name] = plain_value(p.value)
    return out


def plain_value(value: Any) -> Any:
    """ROS arrays (``array.array``) as lists, so the builders see what a params file gives."""
    return list(value) if isinstance(value, array.array) else value


def as_declared_type(value: Any, type_id: int) -> Any:
    """A YAML or JSON ``value`` for a parameter of ROS type ``type_id``: an integer for a double
    (or in a double array) becomes a float, as both formats write ``1`` for ``1.0``; anything
    else is passed as it is, for the node to accept or refuse with its reason (``ros2 param``
    would refuse the integer as a type change).
    """

    def number(v: Any) -> Any:
        return float(v) if isinstance(v, int) and not isinstance(v, bool) else v

    if type_id == ParameterType.PARAMETER_DOUBLE:
        return number(value)
    if type_id == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list):
        return [number(v) for v in value]
    return value


def validator(
    node: Node, specs: Sequence[ParamSpec], check: Callable[[dict[str, Any]], object]
) -> Callable[[list[Parameter]], SetParametersResult]:
    """An ``on_set_parameters`` callback: refuse what the table refuses (type, range, choices,
    non-finite numbers: :func:`auv_msgs_py.params.check_value`, the offline builders' check), and
    whatever ``check`` (building the core objects from the candidate values) raises.

    Parameters the node does not own (``use_sim_time`` ...) pass through untouched; the node keeps
    all its previous values when a change is refused (ROS 2 applies all or none).
    """
    known = {s.name: s for s in specs}
    where = node.get_name()

    def callback(params: list[Parameter]) -> SetParametersResult:
        try:
            for p in params:
                if p.name in known:
                    check_value(known[p.name], plain_value(p.value), where)
            check(values(node, specs, params))
        except (ValueError, TypeError) as exc:  # ScenarioError included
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
    """The node's ``diagnostics`` publisher."""
    return publisher(node, DIAGNOSTICS)


LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = (
    DiagnosticStatus.OK,
    DiagnosticStatus.WARN,
    DiagnosticStatus.ERROR,
)


TEARDOWN_REPORT_S = (
    4.0  # s after Ctrl-C, well before the launcher's SIGKILL (apps/launcher/graph.py: _stop)
)


SPIN_WAIT_S = 0.1  # s the executor waits for events before spin_while looks at its condition


def spin_while(executor: Any, running: Callable[[], bool]) -> None:
    """Spin ``executor`` while ``running()``, looked at every :data:`SPIN_WAIT_S`: the events
    run back to back (the wait is on a future that never completes). Not ``spin_once``, which
    returns to Python after every callback: the lock-step graph ran 5 % faster
    (docs/performance.md); not ``spin()``, which only a shutdown ends.
    """
    never = rclpy.task.Future()
    while running():
        executor.spin_until_future_complete(never, timeout_sec=SPIN_WAIT_S)


# The niceness of a node off the lock-step path (the recorder). Its readers keep all and the
# launcher waits for its counts at the end, so when the two cores are short it can yield them to
# the nodes a sample waits for and lose nothing (docs/performance.md: +7 % samples/s).
OFF_PATH_NICENESS = 5


# what this process asked of the real-time scheduler and got (auv_msgs_py.realtime), announced
# with its sources (SourceGuard) for the launcher's record; None: it asked for nothing
REALTIME: list[RealtimeStatus] = []


def _realtime(node: Node) -> None:
    """Apply the node's ``realtime.*`` parameters when ``realtime.enabled`` (once, at start,
    before the first sample), and say once what it runs with and what was refused.
    """
    if not node.has_parameter("realtime.enabled"):
        return
    if not node.get_parameter("realtime.enabled").value:
        return
    got = apply_realtime(
        int(node.get_parameter("realtime.priority").value),
        bool(node.get_parameter("realtime.lock_memory").value),
        str(node.get_parameter("realtime.cpus").value),
    )
    REALTIME[:] = [got]
    log = node.get_logger()
    (log.warning if got.refused else log.info)(f"real time: {got.line()}")


def run(factory: Callable[[], Node], args: Sequence[str] | None = None, niceness: int = 0) -> int:
    """Jazzy ``main()``: init, spin until SIGINT / SIGTERM or external shutdown, destroy the node
    (its context still valid: a callback in flight finishes first), try_shutdown.

    The EventsExecutor is used unless ``AUV_FTC_EXECUTOR=single``. A node whose construction
    fails (bad parameters) prints the reason and exits with code 1. ``niceness`` is added to the
    process's (:data:`OFF_PATH_NICENESS` for a node no sample waits for).
    """
    if niceness:
        os.nice(niceness)
    # Our own SIGINT / SIGTERM handling, not rclpy's: rclpy's handler shuts the context down at
    # once, under a callback that may be publishing ("publisher's context is invalid" and a
    # traceback in the log). Ours lets the callback finish, then the loop ends and the node is
    # destroyed on a valid context.
    stop: list[int] = []
    rclpy.init(
        args=list(args) if args is not None else None,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    node = None
    executor: Any = None
    code = 0
    try:
        node = factory()
        _realtime(node)
        # the EventsExecutor: about twice the lock-step rate of the SingleThreadedExecutor
        # (docs/interfaces.md)
        events = os.environ.get("AUV_FTC_EXECUTOR", "events") == "events"
        executor = EventsExecutor() if events else SingleThreadedExecutor()
        executor.add_node(node)
        # before the first sample: rclpy's logger finds its caller with inspect, whose first
        # call maps every loaded module (43 ms here); a live change's log line would pay it
        node.get_logger().info(f"spinning ({'events' if events else 'single-threaded'} executor)")
        spin_while(executor, lambda: rclpy.ok() and not stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, TypeError, ParameterException) as exc:
        # a ParameterException: one rclpy raised outside declare() (which turns its own into
        # ValueErrors): still a reason, not a traceback
        print(f"[FATAL] {exc}", flush=True)
        code = 1
    finally:
        # a second Ctrl-C (or a launcher forwarding the first) must not cut the cleanup short
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        # a teardown that hangs in DDS (rare, under load) leaves its stacks in the node's log
        # before the launcher's SIGKILL, so the record says where it hung
        faulthandler.dump_traceback_later(TEARDOWN_REPORT_S, exit=False)
        try:
            if node is not None:
                shutdown = getattr(node, "on_shutdown", None)  # a last word, on a valid context
                if shutdown is not None:
                    shutdown()
        finally:
            try:
                # the executor first (its wait set holds the node's entities), then the node,
                # then the context: each by code, never left to the garbage collector
                if executor is not None:
                    executor.shutdown()
            finally:
                if node is not None:
                    node.destroy_node()
                rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
    return code


GUARD_POLL_S = 0.05  # how often held samples' publishers are looked up again


class SourceGuard:
    """A node's pinned subscriptions (:mod:`auv_msgs_py.pinned`) and what they did, and its
    side of the start handshake.

    - Each newly seen foreign publisher is an ERROR in the log and on ``diagnostics`` (message
      ``foreign publisher on TOPIC: NODE``, values ``topic``, ``node``, ``gid``,
      ``first_wall_time``).
    - Samples of publishers whose node name the graph does not know yet are held and looked up
      again every :data:`GUARD_POLL_S` (steady clock: in lock-step the simulated clock waits).
    - Until the run starts (its first pinned sample, or :meth:`run_started`), the guard says on
      ``diagnostics``, every second and whenever it changes, whether the node is ready: every
      pinned topic's publishers named, and each of its ``writers`` matched to a reader of each
      of the topic's contract subscribers and to every reader the graph lists
      (``sources resolved``, or ``resolving sources`` with what each topic lacks). With the
      first it lists, per writer, the nodes whose readers it matched
      (:data:`auv_msgs_py.contract.READERS`): the launcher starts the plant only after every
      node said ``sources resolved`` with the recorder among the readers of each writer, so the
      first samples are never held and none is lost to a reader its writer had not matched yet.
      After that it reports its statistics (``foreign_samples``, ``held_samples``,
      ``longest_hold_s``, ``gid_reader_waits``) when they change.
    """

    def __init__(
        self,
        node: Node,
        diag: Any,
        resolve_timeout: float = DEFAULT_RESOLVE_TIMEOUT_S,
        writers: Sequence[tuple[Any, Topic]] = (),
    ) -> None:
        from rclpy.clock import Clock, ClockType

        self.node = node
        self.diag = diag
        self.resolve_timeout = resolve_timeout
        self.writers = list(writers)
        self.subs: dict[str, Any] = {}
        self.started = False  # a pinned sample was delivered: the run is under way
        self._reported: dict[str, Any] = {}
        self._announced: dict[str, Any] | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._announce_at = 0
        self.resolved = False  # nothing lacking (waiting_for, each tick until the run starts)
        node.create_timer(GUARD_POLL_S, self._tick, clock=self._steady)

    def run_started(self) -> None:
        """The run is under way (for a node without pinned topics): stop announcing."""
        self.started = True

    def subscribe(
        self,
        topic: Topic,
        callback: Callable[[bytes], None],
        sources: Sequence[str] | None = None,
        foreign_sample: Callable[[bytes, Any], None] | None = None,
        ring: bool = True,
    ) -> Any:
        """Subscribe to ``topic`` accepting only ``sources`` (default: its contract publisher);
        ``foreign_sample`` gets the dropped samples; ``ring=False``: no doorbell, the samples are
        delivered by this guard's tick (see :mod:`auv_msgs_py.pinned`). The readers keep all
        (:func:`qos_profile`): a stranger's flood cannot evict the graph's own samples (in
        lock-step a lost command is not sent again: the channel would fail safe).
        """
        from auv_msgs_py.pinned import PinnedSubscription

        pin = PinnedSubscription(
            self.node,
            topic,
            msg_class(topic.type_name),
            qos_profile(topic.qos, keep_all=True),
            callback,
            sources or (topic.publisher,),
            self._report,
            foreign_sample,
            self.resolve_timeout,
            ring,
        )
        self.subs[topic.name] = pin
        return pin

    def close(self) -> None:
        """Destroy the pinned readers (the node stays)."""
        for pin in self.subs.values():
            pin.close()

    @property
    def dropped(self) -> int:
        """Samples dropped from foreign publishers, all topics."""
        return sum(p.dropped for p in self.subs.values())

    def stats(self) -> dict[str, Any]:
        """``foreign_samples``, ``held_samples``, ``longest_hold_s`` and ``gid_reader_waits``
        (samples the GID reader had later than the doorbell, past the first spin) over every
        topic.
        """
        gates = [p.gate.stats for p in self.subs.values()]
        return {
            "foreign_samples": self.dropped,
            "held_samples": sum(g.held for g in gates),
            "longest_hold_s": max((g.longest_hold_s for g in gates), default=0.0),
            "gid_reader_waits": sum(p.waits for p in self.subs.values()),
        }

    def waiting_for(self) -> dict[str, str]:
        """What each pinned topic and each writer's topic still lacks before a run can start
        (empty: nothing); a topic a node may leave out (:data:`auv_msgs_py.contract.OPTIONAL`)
        needs no publisher.
        """
        return self._readiness()[0]

    def _readiness(self) -> tuple[dict[str, str], dict[str, str]]:
        """:meth:`waiting_for`, and the readers of each writer (``readers.TOPIC``: node names)."""
        lacks = {name: pin.gate.waiting_for() for name, pin in self.subs.items()}
        optional = {t.name for t in OPTIONAL}
        lacks = {
            name: what
            for name, what in lacks.items()
            if what and not (name in optional and what == NO_PUBLISHER)
        }
        readers = {}
        for pub, topic in self.writers:
            lack, listed = writer_readers(self.node, pub, topic.subscribers)
            if lack:
                lacks[topic.name] = lack
            readers[READERS + topic.name] = " ".join(sorted(listed))
        return lacks, readers

    def _tick(self) -> None:
        for pin in self.subs.values():
            pin.deliver_pending()
            pin.gate.poll()
        if not self.started:
            self.started = any(p.gate.stats.delivered for p in self.subs.values())
        if self.started:
            if self.stats() != self._reported:
                self._reported = self.stats()
                self.diag.publish(diagnostic(self.node, LEVEL_OK, SOURCES_RESOLVED, self._reported))
            return
        lacks, readers = self._readiness()
        realtime = REALTIME[0].values() if REALTIME else {}
        values = lacks or {**self.stats(), **readers, **realtime}
        now = steady_ns()
        if now >= self._announce_at or values != self._announced:
            self.resolved = not lacks
            self._announced = values
            self._announce_at = now + 1_000_000_000  # repeated: the launcher may listen late
            message = RESOLVING_SOURCES if lacks else SOURCES_RESOLVED
            self.diag.publish(diagnostic(self.node, LEVEL_OK, message, values))

    def _report(self, pub: Any) -> None:
        what = f"foreign publisher on {pub.topic}: {pub.node}"
        self.node.get_logger().error(f"{what} (gid {pub.gid}); its samples are dropped")
        entries = {
            "topic": pub.topic,
            "node": pub.node,
            "gid": pub.gid,
            "first_wall_time": pub.first_wall_time,
        }
        self.diag.publish(diagnostic(self.node, LEVEL_ERROR, what, entries))
