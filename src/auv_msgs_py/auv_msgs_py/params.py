"""Parameter tables and a checked reader of flat parameter values (plain Python, no rclpy).

Each node has one table of :class:`ParamSpec` (name, default, description, range, mutability).
The node declares its ROS parameters from it (:func:`auv_msgs_py.node_tools.declare`), the
offline builders read scenario values through :class:`Params` with the same table, and
``auv-ftc params`` prints it, so every default is stated once.
"""

from __future__ import annotations

import contextlib
import difflib
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

from auv_msgs_py.source_gate import DEFAULT_RESOLVE_TIMEOUT_S
from auv_msgs_py.timebase import whole_steps


class ScenarioError(ValueError):
    """A scenario file, override or parameter value that cannot be used; the message says which
    parameter and why.
    """


@contextlib.contextmanager
def refusing(node: str) -> Iterator[None]:
    """Turn a core object's ``ValueError`` into a :class:`ScenarioError` naming ``node``; a
    ScenarioError (already naming its parameter) passes unchanged.
    """
    try:
        yield
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(f"{node}: {exc}") from None


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its default (which fixes its type), what it means, its range.

    Attributes:
        name: dotted name (``fault.u.loe``).
        default: value and type (``float``, ``int``, ``bool``, ``str`` or a list of floats).
        description: one line, with units.
        read_only: structural: fixed once the node runs.
        lo, hi: closed range of a scalar number (or of every element of a list), when bounded.
        choices: the allowed values of a string parameter.
        variable_length: a list whose length may differ from the default's.

    """

    name: str
    default: Any
    description: str
    read_only: bool = False
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    variable_length: bool = False

    @property
    def type_name(self) -> str:
        """``double``, ``integer``, ``bool``, ``string`` or ``double[N]`` (ROS parameter types)."""
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "integer"
        if isinstance(d, float):
            return "double"
        if isinstance(d, str):
            return "string"
        if isinstance(d, list) and all(isinstance(v, str) for v in d) and d:
            return "string[]"
        return "double[]" if self.variable_length or not d else f"double[{len(d)}]"


def param(
    default: Any,
    description: str,
    *,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    choices: tuple[str, ...] = (),
    read_only: bool = False,
) -> Any:
    """A field of a config dataclass with what its parameter says about it: description, unit,
    closed range ``[lo, hi]`` (of every element of a pair), choices of a string, and whether it
    is fixed once the node runs (``auv_ftc_ros.api.gain`` is this function). The parameter table
    (``--set``, scenario files, ``ros2 param``, ``auv-ftc params``) is derived from these
    (:func:`specs_from_fields`), and so are the dataclass's own checks
    (:func:`check_fields`); a value outside them is refused with the reason. A pair is a tuple
    of two floats (``(2.0, 2.0)``: one per channel).
    """
    meta = {"description": description, "unit": unit, "lo": lo, "hi": hi, "choices": choices,
            "read_only": read_only}  # fmt: skip
    return field(default=default, metadata=meta)


def check_fields(instance: Any, prefix: str) -> None:
    """The checks a config dataclass's :func:`param` fields state: every number finite and within
    its closed range, every string one of its choices (``prefix``: the parameters' names).

    Raises:
        ValueError: the first field that breaks them, named as its parameter.

    """
    for f in fields(instance):
        if "description" not in f.metadata:
            continue
        value, m = getattr(instance, f.name), f.metadata
        if m["choices"]:
            if value not in m["choices"]:
                raise ValueError(f"{prefix}{f.name} must be one of {m['choices']}, got {value!r}")
            continue
        if isinstance(value, bool) or not isinstance(value, int | float | tuple):
            continue
        lo, hi = m["lo"], m["hi"]
        for v in value if isinstance(value, tuple) else (value,):
            if not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
                raise ValueError(f"{prefix}{f.name} must be {_bounds(lo, hi)}, got {value!r}")


def _bounds(lo: float | None, hi: float | None) -> str:
    """How a closed range reads in a refusal."""
    if lo is not None and hi is not None:
        return f"in [{lo}, {hi}]"
    if lo is not None:
        return f"finite and >= {lo}"
    return "finite" if hi is None else f"finite and <= {hi}"


def specs_from_dataclass(
    instance: Any,
    prefix: str,
    descriptions: dict[str, str],
    ranges: Mapping[str, tuple[float | None, float | None]] | None = None,
    read_only: Sequence[str] = (),
    choices: dict[str, tuple[str, ...]] | None = None,
    exclude: Sequence[str] = (),
) -> list[ParamSpec]:
    """Specs for the public fields of a config dataclass, defaults from ``instance`` (tuples
    become lists of floats, as ROS parameters hold them); ``exclude`` names fields stated
    elsewhere (a nested dataclass).
    """
    out = []
    for f in fields(instance):
        if f.name.startswith("_") or not f.init or f.name in exclude:
            continue
        default = getattr(instance, f.name)
        if isinstance(default, tuple):
            default = [float(v) for v in default]
        lo, hi = (ranges or {}).get(f.name, (None, None))
        out.append(
            ParamSpec(
                prefix + f.name,
                default,
                descriptions.get(f.name, f.name.replace("_", " ")),
                read_only=f.name in read_only,
                lo=lo,
                hi=hi,
                choices=(choices or {}).get(f.name, ()),
            )
        )
    return out


def specs_from_fields(
    cls: type,
    prefix: str,
    instance: Any = None,
    exclude: Sequence[str] = (),
    per_channel: bool = False,
) -> list[ParamSpec]:
    """:func:`specs_from_dataclass` for a dataclass whose fields carry their own description,
    unit, range, choices and mutability as metadata (:func:`param`); defaults from ``instance``
    (default: the fields'); ``exclude`` names fields stated elsewhere (a nested dataclass).
    ``per_channel``: the dataclass describes one channel (a dead zone, a quantizer) and each
    parameter is a pair, one value per channel, both defaulting to the field's.
    """
    meta = {
        f.name: f.metadata
        for f in fields(cls)
        if not f.name.startswith("_") and f.init and f.name not in exclude
    }
    texts = {}
    for name, m in meta.items():
        text = str(m.get("description") or name.replace("_", " "))
        texts[name] = f"{text} ({m['unit']})" if m.get("unit") else text
    specs = specs_from_dataclass(
        cls() if instance is None else instance,
        prefix,
        texts,
        ranges={n: (m.get("lo"), m.get("hi")) for n, m in meta.items()},
        read_only=[n for n, m in meta.items() if m.get("read_only")],
        choices={n: tuple(m.get("choices", ())) for n, m in meta.items()},
        exclude=exclude,
    )
    if per_channel:
        specs = [replace(s, default=[float(s.default)] * 2) for s in specs]
    return specs


def dataclass_from(p: Params, cls: type, prefix: str = "") -> Any:
    """An instance of config dataclass ``cls`` with every field read from ``prefix + name``
    (lists become tuples, as the dataclasses hold pairs).
    """
    values = {}
    for f in fields(cls):
        if f.name.startswith("_") or not f.init:
            continue
        value = p.get(prefix + f.name)
        values[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**values)


def spec_table(specs: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    """``name -> spec``; refuses a name stated twice."""
    table: dict[str, ParamSpec] = {}
    for s in specs:
        if s.name in table:
            raise ValueError(f"parameter {s.name} is declared twice")
        table[s.name] = s
    return table


def check_value(spec: ParamSpec, value: Any, where: str) -> Any:
    """``value`` checked against ``spec``'s type, range and choices; returns it as the spec's type
    (an integer for a double becomes a float, as YAML writes ``40`` for ``40.0``).

    Raises:
        ScenarioError: naming ``where.NAME`` and what is wrong.

    """
    # scenario.* names are shared by every node: "plant.scenario.duration" would mislead
    shared = spec.name.startswith("scenario.")
    name, default = spec.name if shared else f"{where}.{spec.name}", spec.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ScenarioError(f"{name} must be true or false, got {value!r}")
    elif isinstance(default, int | float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{name} must be a number, got {value!r}")
        if isinstance(default, int) and not isinstance(value, int):
            raise ScenarioError(f"{name} must be an integer, got {value!r}")
        if isinstance(default, float):
            value = float(value)
            if not math.isfinite(value):
                raise ScenarioError(f"{name} must be finite, got {value!r}")
        _check_range(spec, [value], name)
    elif isinstance(default, list) and default and isinstance(default[0], str):
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise ScenarioError(f"{name} must be a list of strings, got {value!r}")
        value = list(value)
    elif isinstance(default, list):
        fixed = bool(default) and not spec.variable_length
        if not isinstance(value, list | tuple) or (fixed and len(value) != len(default)):
            raise ScenarioError(f"{name} must be a list of {len(default)} numbers, got {value!r}")
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
            raise ScenarioError(f"{name} must hold numbers only, got {value!r}")
        value = [float(v) for v in value]
        if not all(math.isfinite(v) for v in value):
            raise ScenarioError(f"{name} must be finite, got {value!r}")
        _check_range(spec, value, name)
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise ScenarioError(f"{name} must be a string, got {value!r}")
        if spec.choices and value not in spec.choices:
            raise ScenarioError(f"{name} must be one of {', '.join(spec.choices)}, got {value!r}")
    return value


def _check_range(spec: ParamSpec, values: list[float], name: str) -> None:
    for v in values:
        if (spec.lo is not None and v < spec.lo) or (spec.hi is not None and v > spec.hi):
            raise ScenarioError(f"{name} = {v!r} is outside [{spec.lo}, {spec.hi}]")


@dataclass
class Params:
    """One node's flat parameter values, read through the node's table.

    :meth:`get` returns a value checked against its spec, or the spec's default;
    :meth:`check_unknown` refuses names the table does not have, with a suggestion.

    Args:
        node: node name (for messages).
        values: flat ``name -> value``.
        specs: the node's table.

    """

    node: str
    values: dict[str, Any]
    specs: dict[str, ParamSpec]
    used: set[str] = field(default_factory=set)

    def get(self, key: str) -> Any:
        """The value of ``key`` (checked), or its default.

        Raises:
            KeyError: for a name the node's table does not have (a programming error).
            ScenarioError: for a value of the wrong type or out of range.

        """
        spec = self.specs[key]
        self.used.add(key)
        if key not in self.values:
            return list(spec.default) if isinstance(spec.default, list) else spec.default
        return check_value(spec, self.values[key], self.node)

    def check_unknown(self, ignore: Iterable[str] = ()) -> None:
        """Refuse names that are not in the table (typos), suggesting the closest known name."""
        unknown = sorted(set(self.values) - set(self.specs) - set(ignore))
        if not unknown:
            return
        hints = []
        for key in unknown:
            close = difflib.get_close_matches(key, sorted(self.specs), n=1)
            hints.append(f"{key}" + (f" (did you mean {close[0]}?)" if close else ""))
        raise ScenarioError(f"unknown parameter(s) for {self.node}: {', '.join(hints)}")


def check_timing(duration: float, control_period: float, dt: float) -> int:
    """The time base every part relies on; returns the plant's RK4 steps per control period.

    ``scenario.duration`` at least one control period, ``scenario.control_period`` a positive
    whole multiple of ``plant.dt`` (the plant integrates whole steps between two samples; the
    nodes' stamps are integer nanoseconds, so the multiple is checked in nanoseconds).

    Raises:
        ScenarioError: naming the parameters and their values.

    """
    if not math.isfinite(duration) or duration <= 0.0:
        raise ScenarioError(f"scenario.duration must be > 0 s, got {duration!r}")
    if not math.isfinite(control_period) or control_period <= 0.0:
        raise ScenarioError(f"scenario.control_period must be > 0 s, got {control_period!r}")
    if duration < control_period:
        raise ScenarioError(
            f"scenario.duration = {duration!r} s is shorter than one control period "
            f"(scenario.control_period = {control_period!r} s)"
        )
    n = whole_steps(control_period, dt)
    if not n:
        raise ScenarioError(
            f"scenario.control_period = {control_period!r} s must be a whole multiple of "
            f"plant.dt = {dt!r} s (the plant integrates whole RK4 steps per control period)"
        )
    return n


# parameters rclpy declares on every node (a scenario may set use_sim_time)
FOREIGN_PARAMETERS = ("use_sim_time", "start_type_description_service", "qos_overrides")


# every node's table starts with these (a scenario file gives them under /**)
SCENARIO_SPECS = (
    ParamSpec("scenario.name", "unnamed", "scenario name (metadata)", read_only=True),
    ParamSpec("scenario.duration", 200.0, "simulated horizon (s)", read_only=True, lo=0.0, hi=1e6),
    ParamSpec(
        "scenario.control_period", 0.01, "Ts, control period (s)", read_only=True, lo=1e-4, hi=1.0
    ),
    ParamSpec(
        "scenario.hand_offset",
        0.12,
        "l of the scored point x + l cos psi, y + l sin psi (m), "
        "eq. (8): where the metrics measure the error, the same for every controller",
        read_only=True,
        lo=0.0,
        hi=100.0,
    ),
)

# every node with pinned subscriptions (auv_msgs_py.pinned) declares it
RESOLVE_TIMEOUT = ParamSpec(
    "security.resolve_timeout",
    DEFAULT_RESOLVE_TIMEOUT_S,
    "seconds a publisher's node name may stay unknown to this node's graph (slow discovery) "
    "before its held samples are dropped as foreign (docs/security.md)",
    read_only=True,
    lo=0.0,
    hi=600.0,
)
