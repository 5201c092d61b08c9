"""The plant's parameter table (the scenario files' ``plant`` section) and the simulator it builds.

The table is the one statement of every plant default: the plant node declares its ROS
parameters from it and the offline runner (``auv_ftc_ros.builders.scenario``) reads scenario files
through it, so both build the same plant from the same names. Defaults come from the model's own
dataclasses.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from auv_msgs_py.contract import DEFAULT_BODY_FRAME, DEFAULT_WORLD_FRAME
from auv_msgs_py.hull import DAMPING, INERTIA, Hull, hull_from, hull_specs
from auv_msgs_py.params import (
    RESOLVE_TIMEOUT,
    SCENARIO_SPECS,
    Params,
    ParamSpec,
    dataclass_from,
    refusing,
    specs_from_fields,
)
from auv_msgs_py.realtime import realtime_specs
from auv_plant_sim.disturbances import (
    DISTURBANCE_TYPES,
    GaussMarkovCurrent,
    PaperSinusoids,
    make_disturbance,
)
from auv_plant_sim.navigation import (
    NAV_PRESETS,
    PRESETS,
    QUANTITIES,
    NavFault,
    NavigationSpec,
    spec_from_values,
)
from auv_plant_sim.simulator import (
    DEFAULT_DT,
    DivergenceLimits,
    PlantRate,
    PlantSimulator,
    check_rates,
)
from auv_plant_sim.vehicle import SCALE_GROUPS, ActuatorFault, Fin, Hydrodynamics, Thruster, Vehicle
from auv_plant_sim.vehicle_file import (
    PAPER,
    check_step,
    check_vehicle,
    list_vehicles,
    load_vehicle,
)

MODES = ("lockstep", "realtime")


VEHICLE = ParamSpec(
    "vehicle",
    PAPER,
    "the vehicle: paper (the hull of mass and damping, ideal actuators), a packaged one "
    f"({', '.join(list_vehicles())}), a plug-in's (auv_ftc.vehicles) or a vehicle file's path "
    "(docs/vehicles.md)",
    read_only=True,
)


NAVIGATION = ParamSpec(
    "navigation.preset",
    "perfect",
    "what the controller reads: perfect (the truth), nav_grade, low_cost (docs/navigation.md); "
    "the defaults of navigation.Q.*",
    choices=NAV_PRESETS,
    read_only=True,
)


def navigation_specs(preset: str = "perfect") -> list[ParamSpec]:
    """``navigation.preset``, ``navigation.seed`` and each quantity's error and fault, defaults
    the preset's.
    """
    quantities = PRESETS.get(preset, PRESETS["perfect"])
    specs = [
        NAVIGATION,
        ParamSpec(
            "navigation.seed", 0, "the navigation errors' generator seed", lo=0, read_only=True
        ),
    ]
    for q, quantity in zip(QUANTITIES, quantities, strict=True):  # live: from the next sample
        specs += specs_from_fields(type(quantity), f"navigation.{q}.", quantity)
        specs += specs_from_fields(NavFault, f"navigation.{q}.fault.")
    return specs


def navigation_from_params(p: Params) -> NavigationSpec:
    """The run's navigation error (:mod:`auv_plant_sim.navigation`)."""
    return spec_from_values(lambda name: p.get(f"navigation.{name}"), int(p.get("navigation.seed")))


# an actuator's fields that stay the vehicle file's: its place (one layout per batch) and its
# rate limit (infinite unless the file bounds it, and a ROS parameter is finite)
FILE_ONLY = ("name", "x", "y", "angle", "rate_limit")


def vehicle_specs(vehicle: str = PAPER) -> list[ParamSpec]:
    """The vehicle's parameters: which one, the factors on its coefficient groups, each of its
    coefficients (the file's by default; a model mismatch to draw in a campaign, one group or
    one coefficient at a time), and each actuator's fault (live).
    """
    paper = {"inertia": "the paper's: m11, m22, m33", "damping": "the paper's: d11, d22, d33"}
    scales = [
        ParamSpec(
            f"vehicle.scale.{group}",
            1.0,
            f"factor on the vehicle's {group.replace('_', ' ')} ({', '.join(names)}; "
            f"{paper.get(group, 'none in the paper hull')})",
            lo=0.0,
            hi=10.0,
            read_only=True,
        )
        for group, names in SCALE_GROUPS.items()
    ]
    faults = [
        spec
        for name in actuator_names(vehicle)
        for spec in specs_from_fields(ActuatorFault, f"actuator.{name}.fault.")
    ]
    return [VEHICLE, *scales, *coefficient_specs(vehicle), *faults]


def coefficient_specs(vehicle: str) -> list[ParamSpec]:
    """``vehicle.hydro.NAME`` and ``actuator.NAME.COEFFICIENT``, defaults the vehicle's own (none
    for the paper's, whose hull is ``mass`` and ``damping``); read-only; :data:`FILE_ONLY` stay
    the file's.
    """
    if vehicle == PAPER:
        return []
    try:
        v = load_vehicle(vehicle)
    except ValueError:
        return []  # refused with its reason when the plant is built
    specs = specs_from_fields(Hydrodynamics, "vehicle.hydro.", v.hydro)
    for a in v.actuators:
        specs += specs_from_fields(type(a), f"actuator.{a.name}.", a, exclude=FILE_ONLY)
    return [replace(s, read_only=True) for s in specs]


def vehicle_from_params(p: Params, filed: Vehicle | None = None) -> Vehicle:
    """The vehicle of ``p``: its file's (``filed``, when the caller has read it already) with the
    coefficients of :func:`coefficient_specs`, then the group factors ``vehicle.scale.*``.
    """
    v = filed if filed is not None else load_vehicle(p.get("vehicle"))
    hydro = {f.name: p.get(f"vehicle.hydro.{f.name}") for f in fields(Hydrodynamics)}

    def actuator(a: Thruster | Fin) -> dict[str, Any]:
        return {
            f.name: p.get(f"actuator.{a.name}.{f.name}")
            for f in fields(a)
            if f.name not in FILE_ONLY
        }

    v = replace(
        v,
        hydro=replace(v.hydro, **hydro),
        thrusters=tuple(replace(t, **actuator(t)) for t in v.thrusters),
        fins=tuple(replace(f, **actuator(f)) for f in v.fins),
    )
    return v.scaled({group: p.get(f"vehicle.scale.{group}") for group in SCALE_GROUPS})


def actuator_names(vehicle: str) -> list[str]:
    """The actuators of ``vehicle`` (none for the paper's, or for one that cannot be read: the
    plant refuses that one with its reason when it is built).
    """
    if vehicle == PAPER:
        return []
    try:
        return [a.name for a in load_vehicle(vehicle).actuators]
    except ValueError:
        return []


def plant_specs(vehicle: str = PAPER, navigation: str = "perfect") -> list[ParamSpec]:
    """Every parameter of the plant (structural ones read-only) for ``vehicle`` and the
    ``navigation`` preset.
    """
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
        *hull_specs("", ""),  # the paper's vehicle (vehicle: paper)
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
        *vehicle_specs(vehicle),
        *navigation_specs(navigation),
        *realtime_specs("plant"),
    ]


def plant_from_params(p: Params) -> PlantSimulator:
    """Build the plant from the ``plant`` parameters.

    Raises:
        ScenarioError: for a value the plant cannot use, naming it.

    """
    scales = {group: p.get(f"vehicle.scale.{group}") for group in SCALE_GROUPS}
    with refusing("plant"):
        hull = hull_from(p, "")
        vehicle = None
        if p.get("vehicle") == PAPER:
            hull = _scaled_paper_hull(hull, scales)
            check_rates(_hull_rates(hull), p.get("dt"), "the paper's hull (plant.mass, .damping)")
        else:
            where = f"vehicle {p.get('vehicle')}"
            filed = load_vehicle(p.get("vehicle"))  # read once: the file's, and p's on top
            vehicle = vehicle_from_params(p, filed)
            if vehicle != filed:
                where += " with vehicle.hydro.*, actuator.* and vehicle.scale.*"
            check_vehicle(vehicle, where)
            check_step(vehicle, p.get("dt"), where)  # where the vehicle meets the plant's dt
        plant = PlantSimulator(
            hull,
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
            vehicle=vehicle,
            navigation=navigation_from_params(p),
        )
        plant.set_actuator_faults(actuator_faults(p, vehicle))
    return plant


def actuator_faults(p: Params, vehicle: Vehicle | None) -> list[ActuatorFault]:
    """Each actuator's fault from ``actuator.NAME.fault.*`` (none for ideal actuators)."""
    if vehicle is None:
        return []
    return [
        dataclass_from(p, ActuatorFault, f"actuator.{a.name}.fault.") for a in vehicle.actuators
    ]


def plant_fault_onset(
    p: Params, vehicle: Vehicle | None, actuators_from: float, navigation_from: float
) -> float | None:
    """The first time at which a fault of the plant's acts (its actuators' and its navigation's,
    ``navigation.Q.fault.*``; a navigation error is no fault), when its actuators take ``p``'s
    faults from ``actuators_from`` on and its navigation from ``navigation_from`` on (s,
    simulated; ``-inf``: as scheduled). ``None`` when none acts.
    """
    onsets = [f.onset_from(actuators_from) for f in actuator_faults(p, vehicle)]
    onsets += [f.onset_from(navigation_from) for f in navigation_from_params(p).faults]
    return min((t for t in onsets if t is not None), default=None)


def _hull_rates(hull: Hull) -> list[PlantRate]:
    """The paper hull's rates, ``d_ii / m_ii`` (eqs. (2)-(3): diagonal), in its parameters."""
    rates = []
    for i, (dof, unit) in enumerate((("surge", "kg"), ("sway", "kg"), ("yaw", "kg m^2"))):
        m, d = getattr(hull, INERTIA[i]), getattr(hull, DAMPING[i])
        rates.append(
            PlantRate(
                d / m,
                dof,
                f"{INERTIA[i]} = {m:g} {unit}",
                f"{DAMPING[i]} = {d:g} {unit}/s",
                f"{INERTIA[i]} in plant.mass, or vehicle.scale.inertia",
                f"{DAMPING[i]} in plant.damping, or vehicle.scale.damping",
            )
        )
    return rates


def _scaled_paper_hull(hull: Hull, scales: dict[str, float]) -> Hull:
    """The paper's hull with ``vehicle.scale.inertia`` on its m's and ``.damping`` on its d's
    (its hull has no added mass or lift apart: those factors are refused unless 1).
    """
    for group in ("added_mass", "lift"):
        if scales[group] != 1.0:
            raise ValueError(
                f"vehicle.scale.{group} = {scales[group]}: the paper's hull has no {group} "
                "apart from its M and D (use vehicle.scale.inertia and .damping)"
            )
    if scales["inertia"] == scales["damping"] == 1.0:
        return hull  # as it was built: the default stays bit for bit
    m, d = scales["inertia"], scales["damping"]
    return Hull(
        m11=hull.m11 * m, m22=hull.m22 * m, m33=hull.m33 * m,
        d11=hull.d11 * d, d22=hull.d22 * d, d33=hull.d33 * d,
    )  # fmt: skip
