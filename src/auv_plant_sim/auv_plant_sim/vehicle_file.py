"""Vehicle files: the packaged presets (``vehicles/NAME.yaml``) and your own, read and checked.

A vehicle file is YAML::

    name: my_vehicle
    description: one line            # optional, as are sources and munk
    sources: [where the numbers come from]
    munk: true                       # keep the added-mass Munk moment (vehicle.py)
    hydro: {mass: 85.0, inertia_z: 40.0, X_udot: -5.3, ..., X_u: -77.5, ...}
    thrusters:
      - {name: port, x: -0.9, y: 0.395, k_forward: 0.0111, k_reverse: 0.00645, ...}
    fins:
      - {name: rudder, lift_n: -6.15, angle_max: 0.26, ...}

Every key of ``hydro``, of a thruster and of a fin is a field of :class:`Hydrodynamics`,
:class:`Thruster`, :class:`Fin` (``auv-ftc params plant --vehicle FILE`` and docs/vehicles.md
list them with units); a key the reader does not know is refused with the closest one. What a
vehicle must be to be simulated is checked before anything runs (:func:`check_vehicle`).

A vehicle of your own package is found by name through the entry-point group
``auv_ftc.vehicles`` (as controllers are through ``auv_ftc.controllers``)::

    [project.entry-points."auv_ftc.vehicles"]
    my_boat = my_package.vehicles:MY_BOAT

The object is a :class:`Vehicle`, a mapping in the vehicle file's format, the path of a vehicle
file, or a function of no argument returning one of these; it is checked as a file is.
"""

from __future__ import annotations

import difflib
import functools
import math
from dataclasses import fields
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import numpy as np

from auv_msgs_py.yaml_io import dump_text, load_file
from auv_plant_sim.simulator import PlantRate, check_rates
from auv_plant_sim.vehicle import (
    Fin,
    Hydrodynamics,
    Thruster,
    Vehicle,
    linear_rates,
    mass_matrix,
)

VEHICLE_DIR = Path(__file__).resolve().parent / "vehicles"
PAPER = "paper"  # the paper's vehicle: the hull of the plant's mass and damping, ideal actuators
TOP_KEYS = ("name", "description", "sources", "munk", "hydro", "thrusters", "fins")
ENTRY_POINT_GROUP = "auv_ftc.vehicles"


def list_vehicles() -> list[str]:
    """The packaged presets' names."""
    return sorted(p.stem for p in VEHICLE_DIR.glob("*.yaml"))


def plugin_vehicles() -> list[str]:
    """The names registered under ``auv_ftc.vehicles`` by installed packages."""
    return sorted({ep.name for ep in entry_points(group=ENTRY_POINT_GROUP)})


def load_vehicle(name_or_path: str) -> Vehicle:
    """A vehicle by name (packaged, then a plug-in's) or a vehicle file by path, read and
    checked.

    Raises:
        ValueError: no such vehicle (the installed ones named), a file or a plug-in that cannot
            be read, or a vehicle that cannot be simulated, with the key and the reason
            (``vehicle FILE: hydro.X_udot: ...``).

    """
    packaged = VEHICLE_DIR / f"{name_or_path}.yaml"
    if packaged.is_file():
        return _load(str(packaged), packaged.stat().st_mtime_ns)
    path = Path(name_or_path).expanduser()
    if path.suffix in (".yaml", ".yml") and path.is_file():  # no plug-in's name ends so
        return _load(str(path.resolve()), path.stat().st_mtime_ns)
    plugins = plugin_vehicles()  # scanned only for a name that is neither
    if name_or_path in plugins:
        return _plugin(name_or_path)
    raise ValueError(
        f"vehicle {name_or_path!r}: no packaged vehicle of that name "
        f"({', '.join(list_vehicles())}), no plug-in ({', '.join(plugins) or 'none installed'}) "
        "and no such .yaml file"
    )


@functools.lru_cache(maxsize=32)
def _load(path: str, _mtime: int) -> Vehicle:
    where = f"vehicle {Path(path).name}"
    try:
        data = load_file(path)  # not valid YAML, a key twice: refused naming the file and line
    except OSError as exc:
        raise ValueError(f"{where}: cannot read it: {exc}") from None
    vehicle = vehicle_from_mapping(data, where)
    check_vehicle(vehicle, where)
    return vehicle


@functools.lru_cache(maxsize=32)
def _plugin(name: str) -> Vehicle:
    [ep, *more] = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    where = f"vehicle {name} (entry point {ep.value}" + (
        f" of {ep.dist.name})" if ep.dist is not None else ")"
    )
    if more:
        raise ValueError(f"{where}: {len(more) + 1} packages register this name")
    try:
        obj = ep.load()
        obj = obj() if callable(obj) else obj
    except Exception as exc:  # any error of a user's package
        raise ValueError(f"{where}: fails to load: {type(exc).__name__}: {exc}") from None
    if isinstance(obj, str | Path):
        return load_vehicle(str(obj))
    vehicle = obj if isinstance(obj, Vehicle) else vehicle_from_mapping(obj, where)
    if vehicle.name != name:
        raise ValueError(f"{where}: its vehicle is named {vehicle.name!r}, not {name!r}")
    check_vehicle(vehicle, where)
    return vehicle


def vehicle_from_mapping(data: Any, where: str) -> Vehicle:
    """A :class:`Vehicle` from a vehicle file's content (keys and types checked, not physics).

    Raises:
        ValueError: an unknown key (with the closest known one), a missing name, a value of the
            wrong type or not finite.

    """
    if not isinstance(data, dict):
        raise ValueError(f"{where}: a vehicle file is a mapping of {', '.join(TOP_KEYS)}")
    _known(data, TOP_KEYS, where)
    name = data.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"{where}: name must be an identifier, got {name!r}")
    munk = data.get("munk", True)
    if not isinstance(munk, bool):
        raise ValueError(f"{where}: munk must be true or false, got {munk!r}")
    hydro = Hydrodynamics(**_numbers(data.get("hydro", {}), Hydrodynamics, f"{where}: hydro"))
    thrusters = tuple(
        Thruster(**_actuator(a, Thruster, f"{where}: thrusters[{i}]"))
        for i, a in enumerate(_list(data.get("thrusters", []), f"{where}: thrusters"))
    )
    fins = tuple(
        Fin(**_actuator(a, Fin, f"{where}: fins[{i}]"))
        for i, a in enumerate(_list(data.get("fins", []), f"{where}: fins"))
    )
    return Vehicle(name, hydro, thrusters, fins, munk)


def _known(data: dict[str, Any], keys: tuple[str, ...], where: str) -> None:
    for key in data:
        if key not in keys:
            close = difflib.get_close_matches(str(key), keys, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise ValueError(f"{where}: unknown key {key!r}{hint}")


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise ValueError(f"{where} must be a list of mappings, got {value!r}")
    return value


def _numbers(data: Any, cls: type, where: str) -> dict[str, float]:
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a mapping, got {data!r}")
    keys = tuple(f.name for f in fields(cls) if f.name != "name")
    _known(data, keys, where)
    out = {}
    for key, value in data.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{where}.{key} must be a number, got {value!r}")
        if math.isnan(value) or (math.isinf(value) and key != "rate_limit"):
            raise ValueError(f"{where}.{key} must be finite, got {value!r}")
        out[key] = float(value)
    return out


def _actuator(data: Any, cls: type, where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a mapping, got {data!r}")
    name = data.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"{where}.name must be an identifier, got {name!r}")
    rest = {k: v for k, v in data.items() if k != "name"}
    return {"name": name, **_numbers(rest, cls, f"{where} ({name})")}


def check_vehicle(v: Vehicle, where: str) -> None:
    """What a vehicle must be to be simulated: ``M`` symmetric positive definite with physical
    added mass, dissipative damping, actuators that make both surge force and yaw moment, thrust
    maps that are monotone, sane lags and limits, distinct actuator names.

    Raises:
        ValueError: the first condition it breaks, in the file's key names.

    """
    h = v.hydro
    if h.mass <= 0.0 or h.inertia_z <= 0.0:
        raise ValueError(f"{where}: hydro.mass and hydro.inertia_z must be > 0")
    if h.Y_rdot != h.N_vdot:
        raise ValueError(
            f"{where}: M is not symmetric: hydro.Y_rdot = {h.Y_rdot} but hydro.N_vdot = "
            f"{h.N_vdot} (an ideal fluid's added mass is symmetric; give both the same value)"
        )
    for key in ("X_udot", "Y_vdot", "N_rdot"):
        if getattr(h, key) > 0.0:
            raise ValueError(
                f"{where}: hydro.{key} = {getattr(h, key)} is positive: added mass in derivative "
                "notation is <= 0, a positive one takes inertia away and can make the model "
                "unstable"
            )
    eig = np.linalg.eigvalsh(mass_matrix(h))
    if eig.min() <= 0.0:
        raise ValueError(
            f"{where}: M is not positive definite (eigenvalues {np.round(eig, 4).tolist()}): "
            "hydro.x_g or hydro.Y_rdot is too large for the sway and yaw inertia"
        )
    for key in ("X_u", "Y_v", "N_r", "X_uu", "Y_vv", "N_rr"):
        if getattr(h, key) > 0.0:
            raise ValueError(
                f"{where}: hydro.{key} = {getattr(h, key)} is not dissipative: damping in "
                "derivative notation is <= 0 (the force opposes the motion)"
            )
    lin = np.array([[h.Y_v, 0.5 * (h.Y_r + h.N_v)], [0.5 * (h.Y_r + h.N_v), h.N_r]])
    if np.linalg.eigvalsh(lin).max() > 1e-12:
        raise ValueError(
            f"{where}: the linear sway-yaw damping is not dissipative: hydro.Y_r and hydro.N_v "
            f"({h.Y_r}, {h.N_v}) are too large for hydro.Y_v and hydro.N_r ({h.Y_v}, {h.N_r})"
        )
    names = [a.name for a in v.actuators]
    if len(set(names)) != len(names):
        raise ValueError(f"{where}: two actuators share a name ({', '.join(names)})")
    for t in v.thrusters:
        at = f"{where}: thrusters ({t.name})"
        if t.k_forward <= 0.0 or t.k_reverse <= 0.0:
            raise ValueError(
                f"{at}: the thrust map T = k n|n| is not monotone: k_forward and k_reverse must "
                f"be > 0, got {t.k_forward}, {t.k_reverse}"
            )
        if t.n_max <= 0.0 or t.n_min > 0.0:
            raise ValueError(f"{at}: n_max must be > 0 and n_min <= 0, got {t.n_max}, {t.n_min}")
        _check_dynamics(t.time_constant, t.rate_limit, at)
    for f in v.fins:
        at = f"{where}: fins ({f.name})"
        if f.angle_max <= 0.0 or f.angle_max > 1.0:
            raise ValueError(f"{at}: angle_max must be in (0, 1] rad, got {f.angle_max}")
        if f.drag_x > 0.0:
            raise ValueError(f"{at}: drag_x = {f.drag_x} is not dissipative (it is <= 0)")
        _check_dynamics(f.time_constant, f.rate_limit, at)
    if v.actuators:
        b = np.array(
            [[math.cos(t.angle) for t in v.thrusters],
             [t.x * math.sin(t.angle) - t.y * math.cos(t.angle) for t in v.thrusters]]
        ).reshape(2, -1)  # fmt: skip
        surge = bool(np.any(np.abs(b[0]) > 1e-9))
        both = b.shape[1] > 0 and int(np.linalg.matrix_rank(b, tol=1e-9)) == 2
        if not (both or (surge and any(f.lift_n != 0.0 for f in v.fins))):
            lacks = "a surge force" if not surge else "a yaw moment apart from the surge force"
            raise ValueError(
                f"{where}: the actuators cannot make {lacks}, and the controller commands both "
                "tau_u and tau_r: two thrusters apart from the centre line, or a thruster and a "
                "fin with lift_n, can"
            )


# per degree of freedom: its inertia's keys, its linear damping's key (docs/vehicles.md)
DOF_KEYS = (
    ("surge", ("hydro.mass", "hydro.X_udot"), "hydro.X_u"),
    ("sway", ("hydro.mass", "hydro.Y_vdot"), "hydro.Y_v"),
    ("yaw", ("hydro.inertia_z", "hydro.N_rdot"), "hydro.N_r"),
)
DOF_UNITS = (("kg", "kg/s"), ("kg", "kg/s"), ("kg m^2", "kg m^2/s"))


def check_step(v: Vehicle, dt: float, where: str) -> None:
    """Refuse a vehicle whose fastest rate RK4 cannot integrate at the plant's ``dt``, in the
    file's keys (its actuators' lags are exact at any ``dt``: only the hull is integrated).

    Raises:
        ValueError: the rate, the keys it comes from, RK4's limit and what to change.

    """
    m = mass_matrix(v.hydro)
    rates = []
    for value, dof in linear_rates(v.hydro):
        name, (rigid, added), damping = DOF_KEYS[dof]
        inertia_unit, damping_unit = DOF_UNITS[dof]
        rates.append(
            PlantRate(
                value,
                name,
                f"{rigid} - {added} = {m[dof, dof]:g} {inertia_unit}",
                f"{damping} = {getattr(v.hydro, damping.removeprefix('hydro.')):g} {damping_unit}",
                f"{rigid}, or more added mass: a more negative {added}",
                f"{damping} closer to 0",
            )
        )
    check_rates(rates, dt, where)


def _check_dynamics(time_constant: float, rate_limit: float, at: str) -> None:
    if time_constant < 0.0:
        raise ValueError(f"{at}: time_constant must be >= 0, got {time_constant}")
    if not rate_limit > 0.0:
        raise ValueError(f"{at}: rate_limit must be > 0, got {rate_limit}")


def vehicle_yaml(v: Vehicle) -> str:
    """The vehicle as a vehicle file (what a run records beside ``scenario.yaml``)."""

    def numbers(obj: Any) -> dict[str, Any]:
        return {f.name: getattr(obj, f.name) for f in fields(obj)}

    data = {
        "name": v.name,
        "munk": v.munk,
        "hydro": numbers(v.hydro),
        "thrusters": [numbers(t) for t in v.thrusters],
        "fins": [numbers(f) for f in v.fins],
    }
    return dump_text(data)
