"""Who wrote a sample, decided without ever mistaking a slow-to-resolve friend for a stranger.

Plain Python (no rclpy), so the race it handles can be tested on its own. The ROS side
(:mod:`auv_msgs_py.pinned`) hands a :class:`SourceGate` each sample with its writer's GID and a
function that lists the topic's publishers as the graph knows them now.

A publisher's DDS endpoint can be discovered before its node's name: ROS 2 learns node names
from ``ros_discovery_info``, which can arrive later than endpoint discovery, and on a loaded host
does (for a while the graph answers ``_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_``). So a GID
has one of three verdicts:

- *trusted*: its node is named in ``sources`` (in the subscriber's namespace): delivered;
- *foreign*: its node is any other: dropped and reported (fail closed);
- *unresolved*: its node name is not known yet, or the GID is not in the graph yet. Nothing
  unverified is applied: its samples are held, in order, and looked up again on every
  :meth:`SourceGate.poll`; once the name is known they are delivered (trusted) or dropped
  (foreign); still unresolved after ``timeout_s`` they are dropped as foreign.

A verdict is cached only once the node name is known. In lock-step, holding costs only time:
the sample is delivered late, never lost, so the run stays bit-identical to offline.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw_dds_common's answer before ros_discovery_info
UNKNOWN_NODE_NAMESPACE = "_NODE_NAMESPACE_UNKNOWN_"
DEFAULT_RESOLVE_TIMEOUT_S = 5.0  # security.resolve_timeout: a loaded host resolves in < 1 s
NO_PUBLISHER = "a publisher"  # what waiting_for says of a topic nobody publishes yet
MAX_HELD = 10_000  # samples held per unresolved publisher; more are dropped (fail closed)


@dataclass(frozen=True)
class Endpoint:
    """A publisher of the topic as the graph knows it: GID, node namespace and name."""

    gid: bytes
    node_namespace: str
    node_name: str

    @property
    def resolved(self) -> bool:
        """Whether the graph knows the node's name yet."""
        return self.node_name != UNKNOWN_NODE_NAME and self.node_namespace != UNKNOWN_NODE_NAMESPACE

    @property
    def node(self) -> str:
        """The node's full name (``/ns/name``)."""
        return f"{self.node_namespace.rstrip('/')}/{self.node_name}"


@dataclass
class GateStats:
    """What a gate did: samples delivered, dropped and held, and the longest hold (s)."""

    delivered: int = 0
    dropped: int = 0
    held: int = 0
    longest_hold_s: float = 0.0


class SourceGate:
    """Delivers the samples of trusted publishers, holds those of unresolved ones (module
    docstring).

    Args:
        lookup: the topic's publishers now (a graph query; called at most once per new GID on
            :meth:`offer` and once per :meth:`poll` while samples are held).
        namespace: the subscriber's namespace; trusted nodes are in it.
        sources: trusted node names.
        deliver: gets each trusted sample's data.
        drop: gets each dropped sample's data, GID and its node's description (its full name,
            or why it could not be named).
        timeout_s: how long a publisher may stay unresolved before its samples are dropped.
        clock: monotonic seconds (a parameter for tests).

    """

    def __init__(
        self,
        lookup: Callable[[], Iterable[Endpoint]],
        namespace: str,
        sources: Sequence[str],
        deliver: Callable[[bytes], None],
        drop: Callable[[bytes, bytes, str], None],
        timeout_s: float = DEFAULT_RESOLVE_TIMEOUT_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.lookup, self.namespace = lookup, namespace
        self.deliver, self.drop = deliver, drop
        self.timeout_s, self.clock = timeout_s, clock
        self.stats = GateStats()
        self._held: dict[bytes, deque[tuple[bytes, float]]] = {}  # unresolved gid -> samples
        self._since: dict[bytes, float] = {}  # unresolved gid -> when its first sample was held
        self._unnamed_since: dict[bytes, float] = {}  # gid -> when waiting_for first saw it
        self.set_sources(sources)

    def set_sources(self, sources: Sequence[str]) -> None:
        """Trust these node names from now on (every cached verdict is looked up again)."""
        self.sources = frozenset(sources)
        self._verdicts: dict[bytes, tuple[bool, str]] = {}  # gid -> (trusted, node name)

    @property
    def holding(self) -> bool:
        """Whether samples wait for their publisher's name (:meth:`poll` them)."""
        return bool(self._held)

    def verdict(self, endpoint: Endpoint) -> bool | None:
        """Trusted (True), foreign (False) or unresolved (None); cached once resolved."""
        if not endpoint.resolved:
            return None
        trusted = endpoint.node_namespace == self.namespace and endpoint.node_name in self.sources
        self._verdicts[endpoint.gid] = (trusted, endpoint.node)
        return trusted

    def offer(self, data: bytes, gid: bytes) -> None:
        """One sample of publisher ``gid``: delivered, dropped or held."""
        known = self._verdicts.get(gid)  # a held publisher has none: it is not resolved yet
        if known is not None:
            self._settle(data, gid, known[0], known[1])
            return
        now = self.clock()
        queue = self._held.get(gid)
        if queue is None:
            endpoint = next((e for e in self.lookup() if e.gid == gid), None)
            if endpoint is not None and self.verdict(endpoint) is not None:
                trusted, node = self._verdicts[gid]
                self._settle(data, gid, trusted, node)
                return
            queue = self._held[gid] = deque()
            self._since[gid] = now
        if len(queue) >= MAX_HELD:
            self._settle(data, gid, False, "unresolved (its hold is full)")
            return
        queue.append((data, now))
        self.stats.held += 1

    def poll(self) -> None:
        """Look the held samples' publishers up again: deliver or drop those now decided, and
        those unresolved for longer than ``timeout_s``.
        """
        if not self._held:
            return
        now = self.clock()
        endpoints = {e.gid: e for e in self.lookup()}
        for gid in list(self._held):
            endpoint = endpoints.get(gid)
            trusted = self.verdict(endpoint) if endpoint is not None else None
            if trusted is None:
                if now - self._since[gid] < self.timeout_s:
                    continue
                why = "node name unknown" if endpoint is not None else "not in the graph"
                name = f"unresolved ({why} after {self.timeout_s:g} s)"
            else:
                name = self._verdicts[gid][1]
            queue = self._held.pop(gid)
            del self._since[gid]
            for data, held_at in queue:
                self.stats.longest_hold_s = max(self.stats.longest_hold_s, now - held_at)
                self._settle(data, gid, bool(trusted), name)

    def _settle(self, data: bytes, gid: bytes, trusted: bool, node: str) -> None:
        if trusted:
            self.stats.delivered += 1
            self.deliver(data)
        else:
            self.stats.dropped += 1
            self.drop(data, gid, node)

    def waiting_for(self) -> str:
        """What the topic still lacks before a run can start without holding anything: ``''``
        once it has a publisher and every publisher's node is named in the graph (or has stayed
        unnamed for ``timeout_s``: a writer that never names itself cannot hold a run back).
        The verdicts are cached on the way, so the first samples find them.
        """
        now = self.clock()
        endpoints = list(self.lookup())
        if not endpoints:
            return NO_PUBLISHER
        unnamed = 0
        for e in endpoints:
            if self.verdict(e) is None:
                since = self._unnamed_since.setdefault(e.gid, now)
                unnamed += now - since < self.timeout_s
        return f"the node name of {unnamed} publisher(s)" if unnamed else ""
