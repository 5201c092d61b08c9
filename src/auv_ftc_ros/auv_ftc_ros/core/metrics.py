"""Convergence and effort metrics of one run, computed from its time series alone (so the offline
simulator, the SIL graph and a recorded bag all share this code).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

TRANSIENT_END_S = 20.0  # start of the window of rms_error_m and the tau ranges
SETTLE_BAND_M = 1.0


def tracking_error(series: Mapping[str, FloatArray]) -> FloatArray:
    """``|eta1 - eta_d|`` per sample (m), eta1 the hand position of eq. (8)."""
    return np.hypot(series["x1"] - series["x_d"], series["y1"] - series["y_d"])


def _range(values: FloatArray) -> list[float] | None:
    return [float(values.min()), float(values.max())] if len(values) else None


def compute_metrics(
    series: Mapping[str, FloatArray],
    fault_time: float | None,
    switches: Mapping[str, int],
) -> dict[str, object]:
    """The metrics of ``metrics.json`` that depend on the signals.

    Args:
        series: time series with at least ``t, x1, y1, x_d, y_d, u, r, tau_u, tau_r``.
        fault_time: first scheduled fault (s), or ``None`` for a healthy run.
        switches: quantizer output switches per channel.

    Returns:
        ``rms_error_m`` (RMS of the error over [20 s, end]), ``settle_time_s`` (first time after
        which the error stays below 1 m up to the fault time, ``None`` if never),
        ``max_error_post_fault_m`` (max over [fault, end]), ``tau_u_range``, ``tau_r_range``
        ([min, max] over [20 s, end]), ``peak_surge_speed_m_s``, ``peak_yaw_rate_rad_s``,
        ``quantizer_switches``. A window with no samples gives ``None``.

    """
    t = np.asarray(series["t"])
    err = tracking_error(series)
    late = t >= TRANSIENT_END_S - 1e-9
    horizon = fault_time if fault_time is not None else math.inf
    pre = t < horizon - 1e-9
    settle: float | None = None
    if np.any(pre):
        outside = np.nonzero(err[pre] >= SETTLE_BAND_M)[0]
        if len(outside) == 0:
            settle = float(t[0])
        elif outside[-1] + 1 < int(np.count_nonzero(pre)):
            settle = float(t[outside[-1] + 1])
    post = t >= horizon - 1e-9
    return {
        "rms_error_m": float(np.sqrt(np.mean(err[late] ** 2))) if np.any(late) else None,
        "settle_time_s": settle,
        "max_error_post_fault_m": float(err[post].max()) if np.any(post) else None,
        "quantizer_switches": {k: int(v) for k, v in switches.items()},
        "tau_u_range": _range(series["tau_u"][late]),
        "tau_r_range": _range(series["tau_r"][late]),
        "peak_surge_speed_m_s": float(np.abs(series["u"]).max()) if len(t) else None,
        "peak_yaw_rate_rad_s": float(np.abs(series["r"]).max()) if len(t) else None,
    }


def all_finite(series: Mapping[str, FloatArray]) -> bool:
    """Whether every recorded sample of every signal is finite (NaN-padded internals excepted)."""
    return all(np.all(np.isfinite(v)) for v in series.values())
