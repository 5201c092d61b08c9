"""The plant's parameters (names as in the scenario files' ``plant`` section) -> a simulator.

Shared by the offline runner (``auv_ftc_ros.scenario``) and the plant node, so both build the
same plant from the same names.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from auv_plant_sim.disturbances import make_disturbance
from auv_plant_sim.model import PlantParams
from auv_plant_sim.simulator import DivergenceLimits, PlantSimulator

Getter = Callable[[str, Any], Any]


def plant_from_params(get: Getter) -> PlantSimulator:
    """Build the plant; ``get(name, default)`` reads one parameter.

    Raises:
        ValueError: for a value the plant cannot use, naming it.

    """
    m = get("mass", [200.0, 250.0, 80.0])
    d = get("damping", [70.0, 100.0, 50.0])
    if len(m) != 3 or len(d) != 3:
        raise ValueError("plant mass and damping take three values each")
    kind = get("disturbance.type", "paper")
    dist_kwargs = {
        "scale": get("disturbance.scale", 1.0),
        "mean_speed": get("disturbance.current.mean_speed", 0.5),
        "direction": get("disturbance.current.direction", 0.0),
        "sigma": get("disturbance.current.sigma", 0.1),
        "time_constant": get("disturbance.current.time_constant", 20.0),
        "update_period": get("disturbance.current.update_period", 0.1),
        "seed": get("disturbance.current.seed", 0),
    }
    limits = DivergenceLimits(
        max_speed=get("divergence.max_speed", 100.0),
        max_yaw_rate=get("divergence.max_yaw_rate", 20.0),
        max_position=get("divergence.max_position", 1.0e6),
    )
    params = PlantParams(m11=m[0], m22=m[1], m33=m[2], d11=d[0], d22=d[1], d33=d[2])
    return PlantSimulator(
        params,
        get("initial_state", [0.0] * 6),
        make_disturbance(kind, **dist_kwargs),
        dt=get("dt", 0.001),
        limits=limits,
    )
