"""The DDS transport of a local graph: UDP on the loopback interface, no shared memory.

Why (measured, docs/performance.md "A participant joining the graph"): with Fast DDS's
shared-memory transport, which rmw_fastrtps (Jazzy) sets up under both the LOCALHOST and the
SUBNET discovery range, every participant that joins the domain (a ``ros2 param set``, an
``auv-ftc param set``, a ``ros2 topic echo``, an rclpy parameter client) stalled publishing in the
graph's processes for about 330 ms at a time: the main thread waited in Fast DDS's
``RTPSWriter::send_nts`` for a lock held by the participant's event thread, which was opening the
newcomer's shared-memory port and sleeping there (``SharedMemGlobal::open_port_internal``, seen
with ``py-spy dump --native`` and ``/proc/PID/task/*/wchan``). A 120 s real-time run with 20 CLI
calls, 20 rclpy parameter clients and a participant joining every 5 s (``auv-ftc bench live``)
missed 686 deadlines and lost 379 samples from its bag; the same graph on loopback UDP missed
none and lost none. The price: lock-step runs about 6 % slower than on shared memory.

Fast DDS reads the profile file once per process, at its first participant: a process that
mixes discovery ranges gets the first one's profile.

So every process of a local graph (the launcher's and the launch file's nodes, and the tools'
own participants) is started with :func:`loopback_environment`: ``ROS_AUTOMATIC_DISCOVERY_RANGE=
SYSTEM_DEFAULT`` (rmw then leaves discovery and transports to the profile) and
``FASTRTPS_DEFAULT_PROFILES_FILE`` naming the packaged profile, which gives the reach of
LOCALHOST over UDP alone (the file's comment). Tools and nodes with ROS's default setup still find
the graph and are found by it. Where the environment already chose (its own profile file, another
RMW implementation, or ``AUV_FTC_DDS_TRANSPORT=shm``), nothing is changed.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

PROFILE = Path(__file__).with_name("fastdds_loopback_udp.xml")
# the opt-out: "shm" keeps rmw's own LOCALHOST setup (shared memory and UDP)
TRANSPORT_VARIABLE = "AUV_FTC_DDS_TRANSPORT"
TRANSPORTS = ("udp", "shm")
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def loopback_environment(environ: Mapping[str, str]) -> dict[str, str]:
    """The variables that put a participant of a local graph (discovery range LOCALHOST) on the
    loopback UDP profile, given the environment it would start with; ``{}`` where that
    environment chose its own transport (module docstring).

    Raises:
        ValueError: ``AUV_FTC_DDS_TRANSPORT`` is neither ``udp`` nor ``shm``.

    """
    chosen = environ.get(TRANSPORT_VARIABLE, "udp")
    if chosen not in TRANSPORTS:
        raise ValueError(
            f"{TRANSPORT_VARIABLE}={chosen!r}: one of {', '.join(TRANSPORTS)} "
            "(udp: loopback UDP, the default; shm: rmw_fastrtps's shared memory and UDP)"
        )
    rmw = environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if chosen == "shm" or environ.get(PROFILE_VARIABLE) or rmw != "rmw_fastrtps_cpp":
        return {}
    return {RANGE_VARIABLE: "SYSTEM_DEFAULT", PROFILE_VARIABLE: str(PROFILE)}
