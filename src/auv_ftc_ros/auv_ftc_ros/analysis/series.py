"""Time series from the raw messages of a run (a recording or a bag), aligned by stamp into
the layout of ``auv-ftc sim``'s ``timeseries.npz``; and the run facts the graph publishes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_msgs_py import contract as c


def switches_from_series(series: dict[str, np.ndarray]) -> dict[str, int]:
    """Quantizer output changes per channel (the first sample counts when it is not 0)."""
    out = {}
    for ch in c.CHANNELS:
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

    def decode(topic: c.Topic, data: bytes) -> tuple[int, Any]:
        if topic in (c.FAULT_TRUTH, c.INTERNALS):  # labelled vectors carry their stamp
            vals = labelled_values(deserialize_message(data, Float64MultiArray))
            return round(vals["stamp_s"] * 1e9), vals
        if topic is c.ODOMETRY:
            return unpack_odometry(data)
        if topic is c.REFERENCE:
            ns, pos, _, _ = unpack_reference(data)
            return ns, pos
        return unpack_wrench(data)

    by: dict[str, dict[int, Any]] = {}
    for topic in c.PER_SAMPLE:
        by[topic.name] = dict(
            decode(topic, data) for data in raw.get(c.resolve(topic.name, namespace), [])
        )
    needed = [t for t in c.PER_SAMPLE if t is not c.INTERNALS]  # open loop reports none
    stamps = sorted(set.intersection(*(set(by[t.name]) for t in needed)))
    if not stamps:
        return None
    cols: dict[str, list[float]] = {}

    def put(name: str, v: float) -> None:
        cols.setdefault(name, []).append(v)

    for ns in stamps:
        x, y, psi, u, v, r = by[c.ODOMETRY.name][ns]
        pos = by[c.REFERENCE.name][ns]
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
            (c.MU, "mu"),
            (c.QUANTIZED, "q"),
            (c.DEAD_ZONE, "tau_f"),
            (c.TAU, "tau"),
        ):
            w = by[topic.name][ns]
            put(f"{prefix}_u", w[0])
            put(f"{prefix}_r", w[5])
        d = by[c.DISTURBANCE.name][ns]
        put("d_u", d[0])
        put("d_v", d[1])
        put("d_r", d[5])
        f = by[c.FAULT_TRUTH.name][ns]
        for k in ("gamma_u", "gamma_r", "chi_u", "chi_r"):
            put(k, f[k])
        for k in c.LINK_FIELDS:  # NaN in a recording made before the link model
            put(k, f.get(k, math.nan))
        internals = by[c.INTERNALS.name].get(ns)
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
    return {k: series[k] for k in c.series_keys(reported)}
