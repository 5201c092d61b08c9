"""The run facts the supervisor puts into a bag: two ``/diagnostics`` messages from
``/sil_supervisor``, ``run_info`` (scenario, controller, variant, Ts, duration, fault time,
``l``) at the start and ``run_end`` (wall time, exit codes) at the end. Written by the launcher
and by ``auv-ftc sim --bag``; read by :mod:`auv_ftc_ros.apps.analysis.bag_run`.
"""

from __future__ import annotations

import json
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message

from auv_msgs_py import contract
from auv_msgs_py.timebase import stamp_parts

RUN_INFO, RUN_END = "run_info", "run_end"


def run_diagnostic(
    message: str, values: dict[str, Any], stamp_ns: int = 0, namespace: str = ""
) -> bytes:
    """Serialized ``diagnostics`` message of the supervisor carrying run facts (JSON values)."""
    arr = DiagnosticArray()
    arr.header.stamp.sec, arr.header.stamp.nanosec = stamp_parts(stamp_ns)
    name = contract.resolve(contract.SUPERVISOR, namespace)
    st = DiagnosticStatus(level=DiagnosticStatus.OK, name=name, message=message)
    st.values = [KeyValue(key=k, value=json.dumps(v)) for k, v in values.items()]
    arr.status = [st]
    return bytes(serialize_message(arr))
