"""The plant's parameter table (the scenario files' ``plant`` section) and the simulator it builds.

The table is the one statement of every plant default: the plant node declares its ROS
parameters from it and the offline runner (``auv_ftc_ros.builders.scenario``) reads scenario files
through it, so both build the same plant from the same names. Defaults come from the model's own
dataclasses.
"""

from __future__ import annotations

from auv_msgs_py.contract import DEFAULT_BODY_FRAME, DEFAULT_WORLD_FRAME
from auv_msgs_py.hull import DAMPING, INERTIA, Hull, hull_units
from auv_msgs_py.params import (
    RESOLVE_TIMEOUT,
    SCENARIO_SPECS,
    Params,
    ParamSpec,
    dataclass_from,
    refusing,
    specs_from_fields,
)
from auv_plant_sim.disturbances import (
    DISTURBANCE_TYPES,
    GaussMarkovCurrent,
    PaperSinusoids,
    make_disturbance,
)
from auv_plant_sim.simulator import DEFAULT_DT, DivergenceLimits, PlantSimulator

MODES = ("lockstep", "realtime")


def plant_specs() -> list[ParamSpec]:
    """Every parameter of the plant (structural ones read-only)."""
    hull = Hull()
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
        # the hull's coefficients as two vectors, in the order and units of its fields
        ParamSpec("mass", [getattr(hull, n) for n in INERTIA], hull_units(INERTIA), read_only=True),
        ParamSpec(
            "damping", [getattr(hull, n) for n in DAMPING], hull_units(DAMPING), read_only=True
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
        # each from its field (disturbances.py, simulator.py)
        *specs_from_fields(PaperSinusoids, "disturbance."),
        *specs_from_fields(GaussMarkovCurrent, "disturbance.current."),
        *specs_from_fields(DivergenceLimits, "divergence."),
    ]


def plant_from_params(p: Params) -> PlantSimulator:
    """Build the plant from the ``plant`` parameters.

    Raises:
        ScenarioError: for a value the plant cannot use, naming it.

    """
    coefficients = zip((*INERTIA, *DAMPING), (*p.get("mass"), *p.get("damping")), strict=True)
    with refusing("plant"):
        return PlantSimulator(
            Hull(**dict(coefficients)),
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
            limits=dataclass_from(p, DivergenceLimits, "divergence."),
        )
