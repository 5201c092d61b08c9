"""3-DOF horizontal-plane AUV model, eqs. (1)-(3), and the hand-position output, eqs. (8)-(9).

State vector ``[x, y, psi, u, v, r]`` (m, m, rad, m/s, m/s, rad/s). The kinematics (1) have the
same form in NED/FRD and ENU/FLU, so the state is published as is in an ENU world frame and a
FLU body frame (see ``docs/interfaces.md`` and the errata).

Everything here is numpy only; the fast fixed-step integrator lives in
:mod:`auv_plant_sim.simulator` and is tested against :func:`state_derivative`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from auv_msgs_py.hull import Hull

FloatArray = NDArray[np.float64]


def state_derivative(
    state: FloatArray, tau: FloatArray, disturbance: FloatArray, p: Hull
) -> FloatArray:
    """Right-hand side of eqs. (1)-(3).

    ``f_u = m22 v r - d11 u`` (the printed ``- m33 w q`` term is zero in the horizontal plane,
    errata). This vectorised form is the reference the fast integrator is tested against.

    Args:
        state: ``[x, y, psi, u, v, r]``.
        tau: ``[tau_u, tau_r]`` (N, N m).
        disturbance: body-frame ``[d_eu, d_ev, d_er]`` (N, N, N m).
        p: plant parameters.

    Returns:
        The time derivative of ``state``.

    """
    _, _, psi, u, v, r = state
    c, s = math.cos(psi), math.sin(psi)
    f_u = p.m22 * v * r - p.d11 * u  # (3a)
    f_v = -p.m11 * u * r - p.d22 * v  # (3b)
    f_r = (p.m11 - p.m22) * u * v - p.d33 * r  # (3c)
    return np.array(
        [
            u * c - v * s,  # (1a)
            u * s + v * c,  # (1b)
            r,  # (1c)
            (f_u + tau[0] + disturbance[0]) / p.m11,  # (2a)
            (f_v + disturbance[1]) / p.m22,  # (2b)
            (f_r + tau[1] + disturbance[2]) / p.m33,  # (2c)
        ]
    )


def rotation(psi: float) -> FloatArray:
    """``R(psi)`` of eq. (9): body-to-world rotation in the plane."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


def hand_position(state: FloatArray, l: float) -> FloatArray:
    """``eta1 = [x + l cos psi, y + l sin psi]``, eq. (8)."""
    return np.array([state[0] + l * math.cos(state[2]), state[1] + l * math.sin(state[2])])


def hand_velocity(state: FloatArray, l: float) -> FloatArray:
    """``eta1' = eta2 = R(psi) [u, v + l r]``, the derivative of eq. (8)."""
    out: FloatArray = rotation(state[2]) @ np.array([state[3], state[4] + l * state[5]])
    return out


def output_dynamics(
    state: FloatArray, p: Hull, l: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Body-frame terms of ``eta1'' = R(psi) (F + G tau + D)``, eq. (9) as corrected in the errata.

    The printed F1/F2 are garbled and the printed ``W`` has a sign slip; these are re-derived:
    ``F1 = ((m22 - m11)/m11) v r - (d11/m11) u - l r^2``,
    ``F2 = ((m22 - m11)/m22) u r - (d22/m22) v + (l/m33)((m11 - m22) u v - d33 r)``,
    ``G = diag(1/m11, l/m33)``. The controller does not use them (the NN and the adaptive gain
    absorb them); tests and analysis do.

    Returns:
        ``(F, G, Dmap)`` where ``Dmap`` (2x3) maps body disturbances ``[d_eu, d_ev, d_er]`` to the
        body-frame term ``D = [d_eu/m11, d_ev/m22 + l d_er/m33]``.

    """
    _, _, _, u, v, r = state
    f1 = ((p.m22 - p.m11) / p.m11) * v * r - (p.d11 / p.m11) * u - l * r * r
    f2 = (
        ((p.m22 - p.m11) / p.m22) * u * r
        - (p.d22 / p.m22) * v
        + (l / p.m33) * ((p.m11 - p.m22) * u * v - p.d33 * r)
    )
    g = np.diag([1.0 / p.m11, l / p.m33])
    dmap = np.array([[1.0 / p.m11, 0.0, 0.0], [0.0, 1.0 / p.m22, l / p.m33]])
    return np.array([f1, f2]), g, dmap


def hand_acceleration(
    state: FloatArray, tau: FloatArray, disturbance: FloatArray, p: Hull, l: float
) -> FloatArray:
    """``eta1''`` from eq. (9) (corrected): ``R(psi) (F + G tau + D)``."""
    f, g, dmap = output_dynamics(state, p, l)
    return rotation(state[2]) @ (f + g @ tau + dmap @ disturbance)
