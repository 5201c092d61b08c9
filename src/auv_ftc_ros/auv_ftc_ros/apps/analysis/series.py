"""Time series from the raw messages of a run (a recording or a bag), aligned by stamp into
the layout of ``auv-ftc sim``'s ``timeseries.npz``; and the run facts the graph publishes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_msgs_py import contract


def switches_from_series(series: dict[str, np.ndarray]) -> dict[str, int]:
    """Quantizer output changes per channel (the first sample counts when it is not 0)."""
    out = {}
    for ch in contract.CHANNELS:
        q = series[f"q_{ch}"]
        out[ch] = int(np.count_nonzero(np.diff(np.concatenate([[0.0], q]))))
    return out


def series_from_raw(
    raw: Mapping[str, list[bytes]], l: float, namespace: str = ""
) -> dict[str, np.ndarray] | None:
    """Decode raw messages by (resolved) topic name and align them by stamp into the run
    record's layout (:data:`auv_msgs_py.contract.SERIES_SIGNALS`).

    A sample is kept when every per-sample topic has a message with its stamp (the last
    samples of an interrupted run may be incomplete).
    """
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from auv_msgs_py.cdr import unpack_odometry, unpack_reference, unpack_wrench
    from auv_msgs_py.convert import labelled_values

    def decode(topic: contract.Topic, data: bytes) -> tuple[int, Any]:
        if topic in (
            contract.FAULT_TRUTH,
            contract.INTERNALS,
        ):  # labelled vectors carry their stamp
            vals = labelled_values(deserialize_message(data, Float64MultiArray))
            return round(vals["stamp_s"] * 1e9), vals
        if topic is contract.ODOMETRY:
            return unpack_odometry(data)
        if topic is contract.REFERENCE:
            ns, pos, _, _ = unpack_reference(data)
            return ns, pos
        return unpack_wrench(data)

    by: dict[str, dict[int, Any]] = {}
    for topic in contract.PER_SAMPLE:
        by[topic.name] = dict(
            decode(topic, data) for data in raw.get(contract.resolve(topic.name, namespace), [])
        )
    needed = [
        t for t in contract.PER_SAMPLE if t is not contract.INTERNALS
    ]  # open loop reports none
    stamps = sorted(set.intersection(*(set(by[t.name]) for t in needed)))
    if not stamps:
        return None
    cols: dict[str, list[float]] = {}

    def put(name: str, v: float) -> None:
        cols.setdefault(name, []).append(v)

    for ns in stamps:
        x, y, psi, u, v, r = by[contract.ODOMETRY.name][ns]
        pos = by[contract.REFERENCE.name][ns]
        for name, val in (
            ("t", ns / 1e9),
            ("x", x),
            ("y", y),
            ("psi", psi),
            ("u", u),
            ("v", v),
            ("r", r),
            ("x1", x + l * math.cos(psi)),
            ("y1", y + l * math.sin(psi)),
            ("x_d", pos[0]),
            ("y_d", pos[1]),
        ):
            put(name, val)
        for topic, prefix in (
            (contract.MU, "mu"),
            (contract.QUANTIZED, "q"),
            (contract.DEAD_ZONE, "tau_f"),
            (contract.TAU, "tau"),
        ):
            w = by[topic.name][ns]
            put(f"{prefix}_u", w[0])
            put(f"{prefix}_r", w[5])
        d = by[contract.DISTURBANCE.name][ns]
        put("d_u", d[0])
        put("d_v", d[1])
        put("d_r", d[5])
        f = by[contract.FAULT_TRUTH.name][ns]
        for k in ("gamma_u", "gamma_r", "chi_u", "chi_r"):
            put(k, f[k])
        for k in contract.LINK_FIELDS:  # NaN in a recording made before the link model
            put(k, f.get(k, math.nan))
        internals = by[contract.INTERNALS.name].get(ns)
        if internals is not None:  # any labelled layout, recorded as it comes
            for k, val in internals.items():
                if k != "stamp_s":
                    put(k, val)
    series = {k: np.asarray(v, dtype=float) for k, v in cols.items() if len(v) == len(stamps)}
    # pairs every sample has; those a built-in does not report are NaN throughout: left out
    reported = [
        k[:-2]
        for k in series
        if k.endswith("_1") and k[:-2] + "_2" in series and not np.all(np.isnan(series[k]))
    ]
    return {k: series[k] for k in contract.series_keys(reported)}
