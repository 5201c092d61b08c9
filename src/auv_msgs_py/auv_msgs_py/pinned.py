"""Source pinning: a subscription that delivers only the samples of the publishers it trusts.

Any process that joins the domain can publish on ``auv/control/mu``; without DDS security (not
compiled into the PyPI wheels' Fast DDS) the only defence is to know, per sample, who wrote it.
DDS knows: every sample carries its writer's GID, and rcl's take returns it in
``rmw_message_info_t.publisher_gid``. rclpy 7.1.6 (the Jazzy wheels) does not pass it on: its
``MessageInfo`` holds the two timestamps and the two sequence numbers only, and its
EventsExecutor cannot call a message-info callback at all (``SystemError``). So a
:class:`PinnedSubscription` reads the topic twice in the node's process (one DDS participant):

- the executor's subscription is a doorbell: its callback gets the sample's bytes;
- a tap, a second subscription on a helper node that no executor spins, from which the samples
  are taken with ``rcl_take_serialized_message`` (through ``ctypes``), GID included; the
  doorbell's sample takes the GID of the tapped sample with the same bytes (the two readers may
  each lose samples the other has: paired by count, one lost sample shifted every later GID and
  payload by one, and a lock-step graph then waited on a sample that sat in the tap).

Each tapped sample's GID goes to a :class:`auv_msgs_py.source_gate.SourceGate`, which looks
it up in the graph (``get_publishers_info_by_topic``, whose ``endpoint_gid`` is the same DDS
GUID): a sample of a trusted node (by name, in the node's namespace) goes to the callback as raw
CDR, exactly as a raw subscription would deliver it; a sample of any other node is dropped,
counted, and reported once per publisher (node name, GID, first time); a sample whose
publisher's node name the graph does not know yet is held until it does (or dropped after
``security.resolve_timeout``): nothing unverified is applied (fail closed), and nothing of a
friend is lost to a slow discovery.
"""

from __future__ import annotations

import ctypes
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node

from auv_msgs_py.contract import Topic
from auv_msgs_py.source_gate import DEFAULT_RESOLVE_TIMEOUT_S, Endpoint, SourceGate

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
GID_SIZE = 16  # RMW_GID_STORAGE_SIZE in Jazzy's rmw/types.h
# The tap's reader usually has a sample microseconds after the doorbell's, but each reader has
# its own delivery in Fast DDS, and on a loaded machine the second can lag by much more: a
# doorbell's sample first spins this long for its GID, then waits (in order, the node free to
# run its other callbacks) and is paired at the next doorbell or guard tick, for at most
# TAP_WAIT_S. (A 0.25 s spin, then a drop, cost a lock-step graph the plant's 1 s resend, and
# a dead controller's fail-safe came later than its timeout says.)
TAP_SPIN_S = 0.005
TAP_WAIT_S = 2.0
MAX_UNMATCHED = 64  # tapped samples kept for a doorbell that may still ring


class _Allocator(ctypes.Structure):
    _fields_ = [
        (n, ctypes.c_void_p)
        for n in ("allocate", "deallocate", "reallocate", "zero_allocate", "state")
    ]


class _SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t
    _fields_ = [
        ("buffer", ctypes.POINTER(ctypes.c_uint8)),
        ("buffer_length", ctypes.c_size_t),
        ("buffer_capacity", ctypes.c_size_t),
        ("allocator", _Allocator),
    ]


class _Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * GID_SIZE)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t
    _fields_ = [
        ("source_timestamp", ctypes.c_int64),
        ("received_timestamp", ctypes.c_int64),
        ("publication_sequence_number", ctypes.c_uint64),
        ("reception_sequence_number", ctypes.c_uint64),
        ("publisher_gid", _Gid),
        ("from_intra_process", ctypes.c_bool),
    ]


class _Rcl:
    """The three C functions the tap needs, from the libraries rclpy has already loaded."""

    def __init__(self) -> None:
        rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [
            ctypes.POINTER(_SerializedMessage),
            ctypes.c_size_t,
            ctypes.POINTER(_Allocator),
        ]
        rcl.rcl_take_serialized_message.argtypes = [
            ctypes.c_void_p,
            ctypes.POINTER(_SerializedMessage),
            ctypes.POINTER(_MessageInfo),
            ctypes.c_void_p,
        ]
        self.take = rcl.rcl_take_serialized_message
        self.rcutils = rcutils


_RCL: _Rcl | None = None


def _rcl() -> _Rcl:
    global _RCL
    if _RCL is None:
        _RCL = _Rcl()
    return _RCL


class Tap:
    """Takes serialized samples with their publisher GID from a subscription no executor spins."""

    def __init__(self, subscription: Any) -> None:
        self.rcl = _rcl()
        self.sub = subscription  # kept alive: the handle's pointer is only valid while it is
        self.msg = _SerializedMessage()  # grown by rcl as needed; lives as long as the process
        allocator = self.rcl.rcutils.rcutils_get_default_allocator()
        if (
            self.rcl.rcutils.rcutils_uint8_array_init(
                ctypes.byref(self.msg), 4096, ctypes.byref(allocator)
            )
            != 0
        ):
            raise MemoryError("cannot allocate the source tap's buffer")
        self.info = _MessageInfo()
        self._take = self.rcl.take
        self._args = (
            ctypes.c_void_p(subscription.handle.pointer),
            ctypes.byref(self.msg),
            ctypes.byref(self.info),
            None,
        )

    def take(self) -> tuple[bytes, bytes] | None:
        """The next sample's CDR bytes and publisher GID, or ``None`` when there is none."""
        rc = self._take(*self._args)  # the node outlives its callbacks: no handle lock needed
        if rc == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if rc != RCL_RET_OK:
            raise RuntimeError(f"rcl_take_serialized_message failed ({rc})")
        data = ctypes.string_at(self.msg.buffer, self.msg.buffer_length)
        return data, bytes(self.info.publisher_gid.data)


@dataclass
class ForeignPublisher:
    """A publisher whose samples a pinned subscription drops."""

    topic: str  # resolved topic name
    node: str  # its node's full name, or why it has none ("unresolved (... after 5 s)")
    gid: str  # hex
    first_wall_time: float
    samples: int = 0


def tap_node(node: Node) -> Node:
    """A helper node for ``node``'s taps (same namespace and context; never spun)."""
    return Node(
        f"{node.get_name()}_source_pin",
        namespace=node.get_namespace(),
        context=node.context,
        start_parameter_services=False,
        enable_rosout=False,
    )


class PinnedSubscription:
    """A raw subscription to contract topic ``topic`` that delivers only the samples of nodes
    named in ``sources`` (in ``node``'s namespace), see the module docstring.

    Args:
        node: the subscribing node.
        tap_host: the helper node the tap lives on (:func:`tap_node`; one per node).
        topic: the contract topic.
        callback: gets each trusted sample's CDR bytes.
        sources: trusted node names (``controller``); change with :meth:`set_sources`.
        on_foreign: called once per newly seen foreign publisher.
        make_subscription: ``(node, topic, callback) -> subscription`` (the node's own QoS
            helper), used for both readers so they match the same publishers.
        foreign_sample: gets each dropped sample and its publisher (the recorder keeps them).
        resolve_timeout: seconds a publisher may stay unnamed before its samples are dropped.

    """

    def __init__(
        self,
        node: Node,
        tap_host: Node,
        topic: Topic,
        callback: Callable[[bytes], None],
        sources: Sequence[str],
        on_foreign: Callable[[ForeignPublisher], None],
        make_subscription: Callable[[Node, Topic, Callable[..., None]], Any],
        foreign_sample: Callable[[bytes, ForeignPublisher], None] | None = None,
        resolve_timeout: float = DEFAULT_RESOLVE_TIMEOUT_S,
    ) -> None:
        self.node = node
        self.foreign_sample = foreign_sample
        self.on_foreign = on_foreign
        self.doorbell = make_subscription(node, topic, self._rung)
        self.tap = Tap(make_subscription(tap_host, topic, lambda _msg: None))
        self.resolved = self.doorbell.topic_name
        self.gate = SourceGate(
            self.publishers, node.get_namespace(), sources, callback, self._drop, resolve_timeout
        )
        self.foreign: dict[bytes, ForeignPublisher] = {}
        # tapped samples the doorbell has not rung for (yet): each reader has its own delivery,
        # so one may lose a sample the other has (best effort, a full history) or see two
        # writers' samples in another order; pairing by content, not by count, keeps the GIDs
        # with their samples whatever either reader lost
        self._unmatched: deque[tuple[bytes, bytes]] = deque()
        self._awaiting: deque[tuple[bytes, float]] = deque()  # doorbell samples without a GID yet
        self.waits = 0  # doorbell samples that had to wait past the spin for their GID
        self.missed = 0  # samples the tap never had (best effort): not delivered
        self.tap_only = 0  # tapped samples the doorbell had not rung for when the next came

    def set_sources(self, sources: Sequence[str]) -> None:
        """Trust these node names from now on (known GIDs are looked up again)."""
        self.gate.set_sources(sources)

    @property
    def dropped(self) -> int:
        """Samples dropped as foreign."""
        return self.gate.stats.dropped

    def publishers(self) -> list[Endpoint]:
        """The topic's publishers as this node's graph knows them now."""
        return [
            Endpoint(bytes(i.endpoint_gid)[:GID_SIZE], i.node_namespace, i.node_name)
            for i in self.node.get_publishers_info_by_topic(self.resolved)
        ]

    def _rung(self, data: bytes) -> None:
        """The doorbell's sample ``data``: its GID is the tap's sample of the same bytes."""
        self._awaiting.append((data, time.monotonic()))
        if len(self._awaiting) == 1:
            self.waits += not self._pair_awaiting(spin=TAP_SPIN_S)
        else:
            self._pair_awaiting()  # behind one that waits: in order

    def pair_pending(self) -> None:
        """Pair the samples still waiting for their GID (called by the node's guard tick)."""
        if self._awaiting:
            self._pair_awaiting()

    def _pair_awaiting(self, spin: float = 0.0) -> bool:
        """Offer the waiting samples, in order, as their GIDs come from the tap; drop the first
        after :data:`TAP_WAIT_S` without one (nothing is applied unverified). ``True`` when
        none waits any more.
        """
        end = time.monotonic() + spin
        while self._awaiting:
            data, since = self._awaiting[0]
            gid = self._tapped_gid(data)
            if gid is not None:
                self._awaiting.popleft()
                self.gate.offer(data, gid)
                continue
            now = time.monotonic()
            if now - since > TAP_WAIT_S:
                self._awaiting.popleft()
                self.missed += 1
                continue
            if now >= end:
                return False
            time.sleep(0.0001)  # let the other processes of a busy machine run
        return True

    def _tapped_gid(self, data: bytes) -> bytes | None:
        """The GID of the tapped sample with these bytes (``None``: not tapped yet); tapped
        samples taken on the way wait for their own doorbell (at most :data:`MAX_UNMATCHED`).
        """
        for i, (tapped, gid) in enumerate(self._unmatched):
            if tapped == data:
                del self._unmatched[i]
                return gid
        while (got := self.tap.take()) is not None:
            if got[0] == data:
                return got[1]
            self._unmatched.append(got)  # the readers disagree here, for now or for good
            self.tap_only += 1
            if len(self._unmatched) > MAX_UNMATCHED:
                self._unmatched.popleft()  # never rung for: never delivered
        return None

    def _drop(self, data: bytes, gid: bytes, node: str) -> None:
        pub = self.foreign.get(gid)
        if pub is None:
            pub = ForeignPublisher(self.resolved, node, gid.hex(), time.time())
            self.foreign[gid] = pub
            self.on_foreign(pub)
        pub.samples += 1
        if self.foreign_sample is not None:
            self.foreign_sample(data, pub)
