"""The hull of the paper's model, eqs. (2)-(3): inertia (added mass included) and linear damping,
six coefficients stated once (plain Python).

The plant integrates with it (:mod:`auv_plant_sim.simulator`), a controller is told it as its
nominal model (``auv_ftc_ros.api.ControllerContext.nominal``), and the plant's parameters
``mass`` and ``damping`` take their defaults, units and order from its fields. A batch of plants
holds one whose coefficients are ``(n,)`` arrays over the runs (:mod:`auv_plant_sim.batch`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from auv_msgs_py.params import Params, ParamSpec, param

INERTIA = ("m11", "m22", "m33")  # the plant's parameter mass, in this order
DAMPING = ("d11", "d22", "d33")  # the plant's parameter damping, in this order


@dataclass(frozen=True)
class Hull:
    """The six coefficients, Section IV's values by default; each finite and > 0."""

    m11: float = param(200.0, "surge inertia", unit="kg")
    m22: float = param(250.0, "sway inertia", unit="kg")
    m33: float = param(80.0, "yaw inertia", unit="kg m^2")
    d11: float = param(70.0, "surge damping", unit="kg/s")
    d22: float = param(100.0, "sway damping", unit="kg/s")
    d33: float = param(50.0, "yaw damping", unit="kg m^2/s")

    def __post_init__(self) -> None:
        for name in (*INERTIA, *DAMPING):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"plant parameter {name} must be finite and > 0, got {value!r}")


def hull_units(names: tuple[str, ...]) -> str:
    """``m11, m22 (kg), m33 (kg m^2)``: the coefficients ``names`` with their units, for a
    parameter that holds them as a vector.
    """
    unit = {f.name: f.metadata["unit"] for f in fields(Hull)}
    parts = []
    for i, name in enumerate(names):
        last = i + 1 == len(names) or unit[names[i + 1]] != unit[name]
        parts.append(f"{name} ({unit[name]})" if last else name)
    return ", ".join(parts)


def hull_specs(prefix: str, whose: str) -> list[ParamSpec]:
    """The hull as two parameters, ``PREFIX mass`` and ``PREFIX damping`` (vectors in the order
    and units of the fields, Section IV's by default, read-only): the plant's (``prefix`` empty)
    and the one a controller is told (``nominal.``).
    """
    hull = Hull()
    return [
        ParamSpec(
            f"{prefix}{group}",
            [getattr(hull, n) for n in names],
            f"{whose}{hull_units(names)}",
            read_only=True,
        )
        for group, names in (("mass", INERTIA), ("damping", DAMPING))
    ]


def hull_from(p: Params, prefix: str) -> Hull:
    """The hull of :func:`hull_specs`' two parameters.

    Raises:
        ValueError: a coefficient that is not finite and > 0.

    """
    values = (*p.get(f"{prefix}mass"), *p.get(f"{prefix}damping"))
    return Hull(**dict(zip((*INERTIA, *DAMPING), values, strict=True)))
