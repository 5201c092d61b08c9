"""Source pinning: a subscription that delivers only the samples of the publishers it trusts.

Any process that joins the domain can publish on ``auv/control/mu``; without DDS security (not
compiled into the PyPI wheels' Fast DDS) the only defence is to know, per sample, who wrote it.
DDS knows: every sample carries its writer's GID, and rcl's take returns it in
``rmw_message_info_t.publisher_gid``. rclpy 7.1.6 (the Jazzy wheels) does not pass it on: its
``MessageInfo`` holds the two timestamps and the two sequence numbers only, and its
EventsExecutor cannot call a message-info callback at all (``SystemError``). So a
:class:`PinnedSubscription` reads the topic twice in the node's process (one DDS participant):

- the executor's subscription is a doorbell: its callback says that a sample has arrived (its
  copy of the bytes is not used);
- a :class:`Reader`, rclpy's subscription object created on the node's own handle but not
  registered with the node, so that no executor knows it (and the graph lists the node once),
  from which the
  samples are taken with ``rcl_take_serialized_message`` (through ``ctypes``), bytes and GID of
  the same sample together, so a sample is never paired with another's GID. Each ring delivers
  the reader's next sample, each guard tick every sample it holds. A node off the lock-step
  path (the recorder, the live view) needs no bell: its readers alone read the topic, drained
  by its timers (``ring=False``).

The designs tried before this one, and why each was dropped: ``docs/security.md``.

Each sample's GID goes to a :class:`auv_msgs_py.source_gate.SourceGate`, which looks it up in the
graph (``get_publishers_info_by_topic``, whose ``endpoint_gid`` is the same DDS GUID): a sample of
a trusted node (by name, in the node's namespace) goes to the callback as raw CDR, exactly as a
raw subscription would deliver it; a sample of any other node is dropped, counted, and reported
once per publisher (node name, GID, first time); a sample whose publisher's node name the graph
does not know yet is held until it does (or dropped after ``security.resolve_timeout``): nothing
unverified is applied (fail closed), and nothing of a friend is lost to a slow discovery.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type

from auv_msgs_py.contract import Topic
from auv_msgs_py.source_gate import DEFAULT_RESOLVE_TIMEOUT_S, Endpoint, SourceGate

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
GID_SIZE = 16  # RMW_GID_STORAGE_SIZE in Jazzy's rmw/types.h
# The GID reader usually has a sample microseconds after the doorbell's, but each reader has
# its own delivery in Fast DDS, and on a loaded machine the second can lag by much more: a ring
# whose sample the reader does not have yet spins this long for it; past that, the node runs its
# other callbacks and the next ring or guard tick delivers it.
READER_SPIN_S = 0.005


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


_GID_START = _MessageInfo.publisher_gid.offset + _Gid.data.offset
_GID_END = _GID_START + GID_SIZE
_string_at = ctypes.string_at


class _Rcl:
    """The C functions a reader needs, from the libraries rclpy has already loaded."""

    def __init__(self) -> None:
        rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [
            ctypes.POINTER(_SerializedMessage),
            ctypes.c_size_t,
            ctypes.POINTER(_Allocator),
        ]
        # without argtypes: a reader passes the same four ctypes objects at every take, so
        # ctypes' per-call argument checks buy nothing (with the GID slice below, a take is
        # 3.0-3.5 us instead of 3.9-4.1: docs/performance.md)
        self.take = rcl["rcl_take_serialized_message"]
        self.take.restype = ctypes.c_int
        self.rcutils = rcutils


_RCL: _Rcl | None = None


def _rcl() -> _Rcl:
    global _RCL
    if _RCL is None:
        _RCL = _Rcl()
    return _RCL


class Reader:
    """A DDS reader of ``node`` that no executor takes from: :meth:`take` returns each sample's
    CDR bytes with its publisher's GID (see the module docstring). Its owner takes on its own
    schedule; :meth:`close` (or garbage collection) destroys it.

    Args:
        node: the node whose handle (name, namespace, remaps, participant) the reader uses.
        msg_type: the topic's message class.
        topic: the topic name as the node would subscribe to it (resolved and remapped by rcl).
        qos: the reader's QoS.

    """

    def __init__(self, node: Node, msg_type: Any, topic: str, qos: QoSProfile) -> None:
        check_is_valid_msg_type(msg_type)  # loads its type support, as create_subscription does
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        self.topic_name: str = self.handle.get_topic_name()
        rcl = _rcl()
        self.msg = _SerializedMessage()  # grown by rcl as needed; lives as long as the reader
        allocator = rcl.rcutils.rcutils_get_default_allocator()
        if rcl.rcutils.rcutils_uint8_array_init(ctypes.byref(self.msg), 4096, allocator) != 0:
            raise MemoryError("cannot allocate a pinned reader's buffer")
        # the message info lives in a bytearray, so the GID is a slice, not a ctypes array copy
        self._info_bytes = bytearray(ctypes.sizeof(_MessageInfo))
        self.info = _MessageInfo.from_buffer(self._info_bytes)
        self._take = rcl.take
        self._args = (
            ctypes.c_void_p(self.handle.pointer),
            ctypes.byref(self.msg),
            ctypes.byref(self.info),
            None,
        )

    def take(self) -> tuple[bytes, bytes] | None:
        """The next sample's CDR bytes and publisher GID, or ``None`` when there is none."""
        rc = self._take(*self._args)  # the reader outlives its takes: no handle lock needed
        if rc == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if rc != RCL_RET_OK:
            raise RuntimeError(f"rcl_take_serialized_message failed ({rc})")
        data = _string_at(self.msg.buffer, self.msg.buffer_length)
        return data, bytes(self._info_bytes[_GID_START:_GID_END])

    def get_publisher_count(self) -> int:
        """Publishers matched to this reader (named as rclpy's ``Subscription`` method)."""
        return int(self.handle.get_publisher_count())

    def close(self) -> None:
        """Destroy the reader (its node stays)."""
        self.handle.destroy_when_not_in_use()


@dataclass
class ForeignPublisher:
    """A publisher whose samples a pinned subscription drops."""

    topic: str  # resolved topic name
    node: str  # its node's full name, or why it has none ("unresolved (... after 5 s)")
    gid: str  # hex
    first_wall_time: float
    samples: int = 0


class PinnedSubscription:
    """A raw subscription to contract topic ``topic`` that delivers only the samples of nodes
    named in ``sources`` (in ``node``'s namespace), see the module docstring.

    Args:
        node: the subscribing node.
        topic: the contract topic.
        msg_type: its message class.
        qos: both readers' QoS (so that they match the same publishers).
        callback: gets each trusted sample's CDR bytes.
        sources: trusted node names (``controller``); change with :meth:`set_sources`.
        on_foreign: called once per newly seen foreign publisher.
        foreign_sample: gets each dropped sample and its publisher (the recorder keeps them).
        resolve_timeout: seconds a publisher may stay unnamed before its samples are dropped.
        ring: with the executor's doorbell (samples delivered as they arrive); without, the GID
            reader is the topic's only reader and :meth:`deliver_pending` (the guard's tick)
            delivers.

    """

    def __init__(
        self,
        node: Node,
        topic: Topic,
        msg_type: Any,
        qos: QoSProfile,
        callback: Callable[[bytes], None],
        sources: Sequence[str],
        on_foreign: Callable[[ForeignPublisher], None],
        foreign_sample: Callable[[bytes, ForeignPublisher], None] | None = None,
        resolve_timeout: float = DEFAULT_RESOLVE_TIMEOUT_S,
        ring: bool = True,
    ) -> None:
        self.node = node
        self.foreign_sample = foreign_sample
        self.on_foreign = on_foreign
        self.doorbell = (
            node.create_subscription(msg_type, topic.name, self._rung, qos, raw=True)
            if ring
            else None
        )
        self.gid_reader = Reader(node, msg_type, topic.name, qos)
        self.resolved = self.gid_reader.topic_name  # as the node resolves it, remaps included
        self.gate = SourceGate(
            self.publishers, node.get_namespace(), sources, callback, self._drop, resolve_timeout
        )
        self.foreign: dict[bytes, ForeignPublisher] = {}
        # samples the GID reader delivered minus rings: below 0, a ring's sample is still in
        # flight to it (spin for it); above 0, it was ahead of the doorbell (no spin)
        self._balance = 0
        self.waits = 0  # rings whose sample the GID reader did not have within the spin

    def set_sources(self, sources: Sequence[str]) -> None:
        """Trust these node names from now on (known GIDs are looked up again)."""
        self.gate.set_sources(sources)

    @property
    def reader(self) -> Any:
        """The subscription whose matched publishers say the topic is connected."""
        return self.doorbell if self.doorbell is not None else self.gid_reader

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

    def _rung(self, _doorbell_copy: bytes) -> None:
        """A sample has arrived: deliver the GID reader's next sample, with its own GID; when it
        has not got one yet, spin up to :data:`READER_SPIN_S` for it.

        One take a ring, not a drain: both readers keep all, so every sample the GID reader
        holds has a ring of its own coming (and the guard tick drains the rest), and a drain's
        last take, the one that finds nothing, cost about what a sample's does (up to 10 us of
        CPU in a lock-step node, docs/performance.md).
        """
        self._balance += self._take_one() - 1
        if self._balance >= 0:  # this ring's sample is delivered (now or by an earlier drain)
            return
        end = time.monotonic() + READER_SPIN_S
        while self._balance < 0 and time.monotonic() < end:
            time.sleep(0.0001)  # let the other processes of a busy machine run
            self._balance += self._take_one()
        self.waits += self._balance < 0  # the next ring or guard tick delivers it

    def deliver_pending(self) -> None:
        """Deliver what the GID reader holds (called by the node's guard tick). A ring still
        owed its sample after a whole tick without one is forgiven (too late, or never read),
        so that later rings do not spin for it.
        """
        drained = self._drain()
        self._balance += drained
        if not drained and self._balance < 0:
            self._balance = 0

    def close(self) -> None:
        """Destroy the readers (the node stays)."""
        if self.doorbell is not None:
            self.node.destroy_subscription(self.doorbell)
        self.gid_reader.close()

    def _take_one(self) -> int:
        """Offer the GID reader's next sample to the gate; 1, or 0 when it holds none."""
        got = self.gid_reader.take()
        if got is None:
            return 0
        self.gate.offer(*got)
        return 1

    def _drain(self) -> int:
        """Offer every sample the GID reader holds, in its order, to the gate; how many."""
        n = 0
        while self._take_one():
            n += 1
        return n

    def _drop(self, data: bytes, gid: bytes, node: str) -> None:
        pub = self.foreign.get(gid)
        if pub is None:
            pub = ForeignPublisher(self.resolved, node, gid.hex(), time.time())
            self.foreign[gid] = pub
            self.on_foreign(pub)
        pub.samples += 1
        if self.foreign_sample is not None:
            self.foreign_sample(data, pub)
