"""Real-time scheduling for the nodes of a real-time graph, where the system permits it (plain
Python: ``os``, ``resource``, ``ctypes``).

A node of ``auv-ftc sil --mode realtime`` asks, at start, for what ros2_control's controller
manager asks for (and what the ROS 2 real-time working group's guidance adds):

- ``SCHED_FIFO`` at its ``realtime.priority``, for every thread the process has then (the
  executor's, which runs the sample path, and the DDS threads that deliver its samples);
- its memory locked (``mlockall(MCL_CURRENT | MCL_FUTURE)``: no page fault on the sample path);
- optionally the CPUs it may run on (``realtime.cpus``).

What the system refuses (no ``CAP_SYS_NICE`` and ``RLIMIT_RTPRIO`` below the priority, no
``CAP_IPC_LOCK`` and ``RLIMIT_MEMLOCK`` below the process's size, a CPU that is not there) is
said once, with the reason, and the node runs as before. Never in lock-step: a CPU-bound process
at real-time priority would starve the machine (the launcher enables it only in real time).

What bounds a node stuck in a loop at that priority: ``RLIMIT_RTTIME``. A thread that runs
:data:`RTTIME_SOFT_S` of CPU at real-time priority without blocking gets ``SIGXCPU``, on which
every thread of the process drops back to ``SCHED_OTHER`` (and says so); at
:data:`RTTIME_HARD_S` the kernel kills the process. A sample's work blocks every few
milliseconds (the executor waits for the next event), so the limit never touches a healthy node.
Beyond that, the kernel's real-time throttling (``sched_rt_runtime_us``, 95 % by default) stays
as it is.
"""

from __future__ import annotations

import ctypes
import errno
import os
import resource
import signal
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auv_msgs_py.params import ParamSpec

RTTIME_SOFT_S = 0.5  # s of real-time CPU without blocking before SIGXCPU: demoted
RTTIME_HARD_S = 2.0  # s before the kernel kills the process
MCL_CURRENT, MCL_FUTURE = 1, 2

# the sample path's order: the plant's tick starts every sample (a late tick is a missed deadline
# for the whole graph), the actuator channel hands tau to it (and runs the fail-safe watchdog),
# the controller computes mu, the reference publishes a period ahead (it has the most slack);
# below ros2_control's 50 so a controller manager on the same machine keeps its place
DEFAULT_PRIORITIES = {"plant": 49, "actuator_channel": 48, "controller": 47, "reference": 46}


def realtime_specs(node: str) -> list[ParamSpec]:
    """The real-time parameters of ``node`` (read-only: applied once, at start)."""
    return [
        ParamSpec(
            "realtime.enabled",
            False,
            "ask for SCHED_FIFO, locked memory and the CPUs below (auv-ftc sil sets it in real "
            "time only; never in lock-step: docs/performance.md)",
            read_only=True,
        ),
        ParamSpec(
            "realtime.priority",
            DEFAULT_PRIORITIES[node],
            "SCHED_FIFO priority, 1-98 (the sample path's order: plant, actuator_channel, "
            "controller, reference)",
            lo=1,
            hi=98,
            read_only=True,
        ),
        ParamSpec(
            "realtime.lock_memory",
            True,
            "mlockall: no page fault on the sample path",
            read_only=True,
        ),
        ParamSpec(
            "realtime.cpus",
            "",
            "CPUs the node may run on, comma-separated (empty: all)",
            read_only=True,
        ),
    ]


@dataclass
class RealtimeStatus:
    """What a process runs with, and what it asked for that was refused (with why)."""

    policy: str
    priority: int
    memory_locked: bool
    cpus: list[int]
    refused: list[str] = field(default_factory=list)

    def values(self) -> dict[str, str]:
        """As diagnostic values (``realtime.*``)."""
        return {
            "realtime.policy": self.policy,
            "realtime.priority": str(self.priority),
            "realtime.memory_locked": str(self.memory_locked).lower(),
            "realtime.cpus": ",".join(map(str, self.cpus)),
            "realtime.refused": "; ".join(self.refused),
        }

    def line(self) -> str:
        """One line for the log."""
        lock = "memory locked" if self.memory_locked else "memory not locked"
        head = f"{self.policy} priority {self.priority}, {lock}, CPUs {self.cpus}"
        return head + (f"; refused: {'; '.join(self.refused)}" if self.refused else "")


POLICIES = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}


def status(refused: list[str] | None = None) -> RealtimeStatus:
    """The process's scheduling, memory locking and CPUs now."""
    policy = os.sched_getscheduler(0)
    locked = False
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmLck:"):
                locked = int(line.split()[1]) > 0
    except OSError:
        pass
    return RealtimeStatus(
        POLICIES.get(policy, str(policy)),
        os.sched_getparam(0).sched_priority,
        locked,
        sorted(os.sched_getaffinity(0)),
        list(refused or []),
    )


def _threads() -> list[int]:
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


def rt_budget_us(proc: str = "/proc/self/cgroup", root: str = "/sys/fs/cgroup/cpu") -> int | None:
    """The real-time time per period this process's cgroup may use (us), where the kernel
    groups it (cgroup v1, ``cpu.rt_runtime_us``); ``None`` where it does not say.
    """
    try:
        for line in Path(proc).read_text().splitlines():
            _, controllers, path = line.split(":", 2)
            if "cpu" in controllers.split(","):
                return int((Path(root + path) / "cpu.rt_runtime_us").read_text())
    except (OSError, ValueError):
        return None
    return None


def _why(exc: OSError) -> str:
    return errno.errorcode.get(exc.errno or 0, str(exc.errno))


def apply_realtime(priority: int, lock_memory: bool, cpus: str) -> RealtimeStatus:
    """Ask for ``cpus``, locked memory and ``SCHED_FIFO`` at ``priority`` (every thread), in
    that order; what is refused is in the status, with the reason, and so is a demotion by
    ``SIGXCPU`` already (:data:`DEMOTED`). Installs the ``RLIMIT_RTTIME`` bound.
    """
    refused: list[str] = []
    if cpus.strip():
        try:
            wanted = {int(c) for c in cpus.split(",") if c.strip()}
            for tid in _threads():
                os.sched_setaffinity(tid, wanted)
        except (ValueError, OSError) as exc:
            why = _why(exc) if isinstance(exc, OSError) else str(exc)
            refused.append(f"CPUs {cpus!r}: {why}")
    # memory first, at normal priority: locking a process of some 100 MB faults in every page
    # without blocking, which at SCHED_FIFO counts against RLIMIT_RTTIME and holds the CPU
    # meanwhile (the likeliest cause of a container node of CI's found at SCHED_OTHER with
    # nothing refused: a SIGXCPU demotion before its status; not reproduced)
    if lock_memory:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            code = ctypes.get_errno()
            soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
            limit = "unlimited" if soft == resource.RLIM_INFINITY else f"{soft // 1024} KiB"
            refused.append(
                f"mlockall: {errno.errorcode.get(code, str(code))} (no CAP_IPC_LOCK, and "
                f"RLIMIT_MEMLOCK {limit} is below the process's size)"
            )
    try:
        us = int(RTTIME_SOFT_S * 1e6), int(RTTIME_HARD_S * 1e6)
        resource.setrlimit(resource.RLIMIT_RTTIME, us)
        signal.signal(signal.SIGXCPU, _demote)
    except (OSError, ValueError) as exc:
        refused.append(f"RLIMIT_RTTIME: {exc}")
    try:
        for tid in _threads():
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
        budget = rt_budget_us()
        why = (
            "this process's cgroup has no real-time budget (cpu.rt_runtime_us 0: a container "
            "on a cgroup-v1 kernel with RT group scheduling, docs/docker.md)"
            if budget == 0
            else f"no CAP_SYS_NICE, and RLIMIT_RTPRIO {soft} is below {priority}"
        )
        refused.append(f"SCHED_FIFO priority {priority}: {_why(exc)} ({why})")
        for tid in _threads():  # all or none: a thread left behind would be the slow one
            _other(tid)
    return status(refused + DEMOTED)


def _other(tid: int) -> None:
    try:
        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
    except OSError:
        pass


DEMOTED: list[str] = []  # set when SIGXCPU demoted the process (read by the node's report)


def _demote(_signum: int, _frame: Any) -> None:
    """``SIGXCPU``: a thread ran too long at real-time priority; every thread to SCHED_OTHER."""
    for tid in _threads():
        _other(tid)
    DEMOTED.append(f"SIGXCPU after {RTTIME_SOFT_S} s of real-time CPU without blocking: demoted")
    os.write(2, (DEMOTED[-1] + "\n").encode())
