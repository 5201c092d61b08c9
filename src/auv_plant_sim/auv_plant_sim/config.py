"""The plant's parameter table (the scenario files' ``plant`` section) and the simulator it builds.

The table is the one statement of every plant default: the plant node declares its ROS
parameters from it and the offline runner (``auv_ftc_ros.builders.scenario``) reads scenario files
through it, so both build the same plant from the same names. Defaults come from the model's own
dataclasses.
"""

from __future__ import annotations

from auv_msgs_py.contract import DEFAULT_BODY_FRAME, DEFAULT_WORLD_FRAME
from auv_msgs_py.params import RESOLVE_TIMEOUT, SCENARIO_SPECS, Params, ParamSpec, refusing
from auv_plant_sim.disturbances import (
    DISTURBANCE_TYPES,
    GaussMarkovCurrent,
    PaperSinusoids,
    make_disturbance,
)
from auv_plant_sim.model import PlantParams
from auv_plant_sim.simulator import DEFAULT_DT, DivergenceLimits, PlantSimulator

MODES = ("lockstep", "realtime")


def plant_specs() -> list[ParamSpec]:
    """Every parameter of the plant (structural ones read-only)."""
    m, cur, lim = PlantParams(), GaussMarkovCurrent(), DivergenceLimits()
    return [
        *SCENARIO_SPECS,
        ParamSpec("mode", "lockstep", "lockstep | realtime", choices=MODES, read_only=True),
        RESOLVE_TIMEOUT,
        ParamSpec(
            "autostart",
            False,
            "start without plant/start once the graph is connected",
            read_only=True,
        ),
        ParamSpec(
            "world_frame", DEFAULT_WORLD_FRAME, "ENU world frame id (REP-105)", read_only=True
        ),
        ParamSpec("body_frame", DEFAULT_BODY_FRAME, "FLU body frame id (REP-103)", read_only=True),
        ParamSpec("dt", DEFAULT_DT, "RK4 step (s)", lo=1e-6, hi=1.0, read_only=True),
        ParamSpec("mass", [m.m11, m.m22, m.m33], "m11, m22 (kg), m33 (kg m^2)", read_only=True),
        ParamSpec(
            "damping", [m.d11, m.d22, m.d33], "d11, d22 (kg/s), d33 (kg m^2/s)", read_only=True
        ),
        ParamSpec(
            "initial_state", [0.0] * 6, "x, y (m), psi (rad), u, v (m/s), r (rad/s)", read_only=True
        ),
        ParamSpec(
            "disturbance.type",
            "paper",
            " | ".join(DISTURBANCE_TYPES),
            choices=DISTURBANCE_TYPES,
            read_only=True,
        ),
        ParamSpec(
            "disturbance.scale",
            PaperSinusoids().scale,
            "scale of the paper's sinusoids",
            read_only=True,
        ),
        ParamSpec(
            "disturbance.current.mean_speed",
            cur.mean_speed,
            "mean current speed (m/s)",
            read_only=True,
        ),
        ParamSpec(
            "disturbance.current.direction",
            cur.direction,
            "current direction (rad, ENU)",
            read_only=True,
        ),
        ParamSpec(
            "disturbance.current.sigma",
            cur.sigma,
            "Gauss-Markov std (m/s)",
            lo=0.0,
            hi=1e3,
            read_only=True,
        ),
        ParamSpec(
            "disturbance.current.time_constant",
            cur.time_constant,
            "Gauss-Markov time constant (s)",
            read_only=True,
        ),
        ParamSpec(
            "disturbance.current.update_period",
            cur.update_period,
            "Gauss-Markov grid (s)",
            read_only=True,
        ),
        ParamSpec(
            "disturbance.current.seed", cur.seed, "random seed of the current", read_only=True
        ),
        ParamSpec(
            "divergence.max_speed",
            lim.max_speed,
            "divergence bound on |u|, |v| (m/s)",
            read_only=True,
        ),
        ParamSpec(
            "divergence.max_yaw_rate",
            lim.max_yaw_rate,
            "divergence bound on |r| (rad/s)",
            read_only=True,
        ),
        ParamSpec(
            "divergence.max_position",
            lim.max_position,
            "divergence bound on |x|, |y| (m)",
            read_only=True,
        ),
    ]


def plant_from_params(p: Params) -> PlantSimulator:
    """Build the plant from the ``plant`` parameters.

    Raises:
        ScenarioError: for a value the plant cannot use, naming it.

    """
    m, d = p.get("mass"), p.get("damping")
    with refusing("plant"):
        return PlantSimulator(
            PlantParams(m11=m[0], m22=m[1], m33=m[2], d11=d[0], d22=d[1], d33=d[2]),
            p.get("initial_state"),
            make_disturbance(
                p.get("disturbance.type"),
                scale=p.get("disturbance.scale"),
                mean_speed=p.get("disturbance.current.mean_speed"),
                direction=p.get("disturbance.current.direction"),
                sigma=p.get("disturbance.current.sigma"),
                time_constant=p.get("disturbance.current.time_constant"),
                update_period=p.get("disturbance.current.update_period"),
                seed=p.get("disturbance.current.seed"),
            ),
            dt=p.get("dt"),
            limits=DivergenceLimits(
                max_speed=p.get("divergence.max_speed"),
                max_yaw_rate=p.get("divergence.max_yaw_rate"),
                max_position=p.get("divergence.max_position"),
            ),
        )
