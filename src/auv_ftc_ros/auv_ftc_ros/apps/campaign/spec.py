"""Campaign specifications: what to vary, how to draw it, and the one run each draw makes.

A spec is YAML (``docs/campaigns.md``), validated like a scenario file: an unknown key or a bad
value is refused with the reason, before anything runs or is written. The whole campaign is a
function of the spec: run ``i`` draws its values from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))`` (the ``i``-th child of
``SeedSequence(seed)``), entry by entry in the spec's order, so a run's draws depend neither on
the chunk size nor on which worker computes it. Each run is then the spec's scenario with a list
of ``NODE.NAME=VALUE`` overrides (:meth:`CampaignSpec.overrides`): the fixed ``set`` of the spec,
then the drawn values, whole vectors only, floats in a form YAML reads back as floats, so the
same list given to ``auv-ftc sim --set`` reproduces the run.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_ftc_ros.builders.offline import build_all, configure
from auv_ftc_ros.builders.plugins import controller_names, find_plugin
from auv_ftc_ros.builders.scenario import Scenario, build_trajectory
from auv_ftc_ros.core.controllers.fxtnn import VARIANTS
from auv_msgs_py.contract import NODES
from auv_msgs_py.params import Params, ParamSpec, ScenarioError, check_value, spec_table
from auv_msgs_py.state import hand_point
from auv_msgs_py.yaml_io import load_file

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "choice", "integers", "grid")
START_OFFSET = "start_offset"
# m, rad (world), rad (relative to the path), m/s (surge at t = 0: a rudder steers under way only)
START_FIELDS = ("distance", "bearing", "heading", "speed")
# parameters a campaign cannot vary: they fix the shape of every run (arrays, grids, code paths)
STRUCTURAL = frozenset(
    {
        "plant.dt",
        "scenario.control_period",
        "scenario.duration",
        "controller.nodes",
        "controller.baseline.nodes",
        "actuator_channel.quantizer.levels",
    }
)
# The spec's keys, each stated once: type (from the default), range, meaning (docs/campaigns.md).
# Checked by the same check_value as every node parameter; a key left out takes its default,
# and an empty default ("", 0.0, []) means "the scenario's own".
SPEC_FIELDS = spec_table(
    [
        ParamSpec("scenario", "paper", "packaged scenario name or path of a params-file YAML"),
        ParamSpec("controller", "", "controller.type of every run; '': the scenario's"),
        ParamSpec("variant", "", "fxtnn variant; '': the scenario's", choices=VARIANTS),
        ParamSpec("duration", 0.0, "scenario.duration of every run (s); 0: the scenario's", lo=0.0),
        ParamSpec("runs", 100, "how many runs (a grid: as many as its combinations)", lo=1),
        ParamSpec(
            "seed", 0, "seed of the draws: run i draws from SeedSequence(seed)'s child i", lo=0
        ),
        ParamSpec("set", ["NODE.NAME=VALUE"], "overrides every run shares", variable_length=True),
        ParamSpec("converge_tol", 0.2, "converged: error <= this over the window (m)", lo=0.0),
        ParamSpec(
            "converge_window",
            [0.0, 0.0],
            "[start, end] of the convergence test (s); [0, 0]: the last 20 s",
            lo=0.0,
        ),
        ParamSpec("chunk_size", 128, "runs per chunk (--chunk-size wins)", lo=1),
    ]
)
# mappings, checked by their own rules below
SPEC_MAPPINGS = ("converge_tol_for", "vary")
SPEC_KEYS = (*SPEC_FIELDS, *SPEC_MAPPINGS)
_ELEMENT = re.compile(r"^(?P<name>[a-z_][a-z0-9_.]*)\[(?P<index>\d+)\]$")


def yaml_value(value: Any) -> str:
    """``value`` as YAML that reads back as the same type: ``1e-05`` (a string for YAML 1.1)
    becomes ``1.0e-05``; lists element by element.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        if not math.isfinite(v):
            raise ScenarioError(f"cannot write the non-finite value {v!r}")
        text = repr(v)
        mantissa, e, exponent = text.partition("e")
        if e and "." not in mantissa:
            text = f"{mantissa}.0e{exponent}"
        return text
    if isinstance(value, list | tuple):
        return "[" + ", ".join(yaml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return value
    raise ScenarioError(f"cannot write {value!r} as a parameter value")


@dataclass(frozen=True)
class Entry:
    """One ``vary`` entry: a parameter (or element, or start-offset field) and its distribution.

    Attributes:
        column: the name of its column in ``runs.csv`` (``controller.k21[0]``,
            ``start_offset.distance``).
        kind: one of :data:`DISTRIBUTIONS`.
        args: the distribution's arguments.

    """

    column: str
    kind: str
    args: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        """One value (the ``grid`` kind is not drawn: the runner enumerates it)."""
        a = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        if self.kind == "normal":
            return float(rng.normal(a[0], a[1]))
        if self.kind == "integers":
            return int(rng.integers(a[0], a[1], endpoint=True))
        if self.kind == "choice":
            return a[int(rng.integers(len(a)))]
        raise AssertionError(f"{self.kind} is not drawn")


def _entry(column: str, body: Any) -> Entry:
    where = f"vary.{column}"
    if not isinstance(body, Mapping) or len(body) != 1:
        raise ScenarioError(f"{where}: give one distribution, e.g. {{uniform: [0.3, 1.0]}}")
    ((kind, args),) = body.items()
    if kind not in DISTRIBUTIONS:
        raise ScenarioError(f"{where}: unknown distribution {kind!r}; one of {DISTRIBUTIONS}")
    if not isinstance(args, list) or not args:
        raise ScenarioError(f"{where}: {kind} takes a list, e.g. {kind}: [a, b]")
    numeric = kind in ("uniform", "loguniform", "normal", "integers")
    if numeric:
        if len(args) != 2 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in args
        ):
            raise ScenarioError(f"{where}: {kind} takes two finite numbers, got {args!r}")
        lo, hi = args
        if kind in ("uniform", "loguniform", "integers") and not lo <= hi:
            raise ScenarioError(f"{where}: {kind} needs low <= high, got {args!r}")
        if kind == "loguniform" and not lo > 0.0:
            raise ScenarioError(f"{where}: loguniform needs 0 < low, got {args!r}")
        if kind == "normal" and not hi >= 0.0:
            raise ScenarioError(f"{where}: normal takes [mean, std >= 0], got {args!r}")
        if kind == "integers" and not all(isinstance(v, int) for v in args):
            raise ScenarioError(f"{where}: integers takes two integers, got {args!r}")
    return Entry(column, kind, tuple(args))


@dataclass
class CampaignSpec:
    """A validated campaign (see the module docstring and ``docs/campaigns.md``)."""

    scenario: str
    controller: str | None
    variant: str | None
    duration: float | None
    runs: int
    seed: int
    fixed: list[str]
    converge_tol: float
    converge_window: tuple[float, float] | None
    entries: list[Entry]
    chunk_size: int = 128
    source: dict[str, Any] = field(default_factory=dict)

    # --- loading --------------------------------------------------------------------------

    @classmethod
    def load(
        cls, path: str | Path, extra_set: Sequence[str] = (), seed: int | None = None
    ) -> CampaignSpec:
        """Read and validate a spec file; ``extra_set`` is appended to its ``set`` and ``seed``
        replaces its seed (``auv-ftc campaign --set/--seed``), before validation, so the spec
        written with the results is what ran.

        Raises:
            ScenarioError: naming the key and what is wrong with it.

        """
        p = Path(path)
        if not p.is_file():
            raise ScenarioError(f"campaign spec {p} does not exist")
        doc = load_file(p) or {}
        if (extra_set or seed is not None) and isinstance(doc, Mapping):
            doc = dict(doc)
            if extra_set:
                fixed = doc.get("set") or []
                doc["set"] = [*fixed, *extra_set] if isinstance(fixed, list) else fixed
            if seed is not None:
                doc["seed"] = seed
        return cls.from_dict(doc)

    @classmethod
    def from_dict(cls, doc: Any) -> CampaignSpec:
        """Validate a parsed spec (see :meth:`load`)."""
        if not isinstance(doc, Mapping):
            raise ScenarioError("a campaign spec is a mapping of keys (scenario, runs, vary, ...)")
        unknown = sorted(set(doc) - set(SPEC_KEYS))
        if unknown:
            raise ScenarioError(f"unknown campaign key(s) {unknown}; known: {', '.join(SPEC_KEYS)}")
        given = {k: doc[k] for k in SPEC_FIELDS if doc.get(k) is not None}
        p = Params("campaign", given, SPEC_FIELDS)
        values = {k: p.get(k) for k in SPEC_FIELDS}
        if values["controller"]:
            find_plugin(values["controller"])  # unknown or broken: refused with the reason
        if "duration" in given and values["duration"] == 0.0:
            raise ScenarioError("campaign.duration must be > 0 s (leave it out: the scenario's)")
        if "converge_tol" in given and values["converge_tol"] == 0.0:
            raise ScenarioError("campaign.converge_tol must be > 0 m")
        window = values["converge_window"]
        if "converge_window" in given and not window[0] < window[1]:
            raise ScenarioError(
                f"campaign.converge_window must be [start, end] (s), got {window!r}"
            )
        tol_for = doc.get("converge_tol_for") or {}
        if not isinstance(tol_for, Mapping) or not set(tol_for) <= set(controller_names()):
            raise ScenarioError(
                f"converge_tol_for maps controllers ({', '.join(controller_names())}) to "
                "tolerances (m)"
            )
        for name, tol in tol_for.items():  # each a converge_tol of its own
            own = dataclasses.replace(SPEC_FIELDS["converge_tol"], name=str(name))
            if check_value(own, tol, "campaign.converge_tol_for") == 0.0:
                raise ScenarioError(f"campaign.converge_tol_for.{name} must be > 0 m")
        vary = doc.get("vary", {}) or {}
        if not isinstance(vary, Mapping):
            raise ScenarioError("vary must be a mapping of parameter names to distributions")
        entries = []
        for name, body in vary.items():
            name = str(name)
            if name == START_OFFSET:
                if not isinstance(body, Mapping) or not set(body) <= set(START_FIELDS) or not body:
                    raise ScenarioError(
                        f"vary.start_offset takes {', '.join(START_FIELDS)} (each a distribution)"
                    )
                entries += [_entry(f"{START_OFFSET}.{k}", v) for k, v in body.items()]
            else:
                entries.append(_entry(name, body))
        spec = cls(
            scenario=values["scenario"],
            controller=values["controller"] or None,
            variant=values["variant"] or None,
            duration=values["duration"] or None,
            runs=values["runs"],
            seed=values["seed"],
            fixed=values["set"] if "set" in given else [],
            converge_tol=values["converge_tol"],
            converge_window=(window[0], window[1]) if "converge_window" in given else None,
            entries=entries,
            chunk_size=values["chunk_size"],
            source=dict(doc),
        )
        spec._check(tol_for)
        return spec

    def _check(self, tol_for: Mapping[str, float]) -> None:
        grids = [e for e in self.entries if e.kind == "grid"]
        if grids and len(grids) != len(self.entries):
            raise ScenarioError("grid entries cannot mix with random ones: make every entry a grid")
        if grids:
            self.runs = math.prod(len(e.args) for e in grids)
        base = self.base_scenario()
        build_all(base)  # the scenario with the fixed set is valid (a draw may still be refused)
        # a controller's own tolerance (LOS-PID's residual is ~0.26 m): docs/campaigns.md
        self.converge_tol = float(
            tol_for.get(base.params("controller").get("type"), self.converge_tol)
        )
        end = base.duration
        if self.converge_window is not None and self.converge_window[1] > end + 1e-9:
            raise ScenarioError(
                f"converge_window {list(self.converge_window)} ends after the runs ({end} s)"
            )
        for e in self.entries:
            if e.column.startswith(START_OFFSET + "."):
                continue
            name, _ = _split(e.column)
            if name in STRUCTURAL:
                raise ScenarioError(
                    f"vary.{e.column}: {name} is structural (it fixes the shape of every run) "
                    "and cannot vary inside one campaign; run one campaign per value"
                )
            node, _, key = name.partition(".")
            if node == "scenario":
                node, key = "plant", name
            if node not in NODES:
                raise ScenarioError(f"vary.{e.column}: unknown node {node!r}; expected {NODES}")
            p = base.params(node)
            if key not in p.specs:
                p.values = {key: None}
                p.check_unknown()  # refuses with a suggestion
            default = p.specs[key].default
            if isinstance(default, str):
                raise ScenarioError(
                    f"vary.{e.column}: {name} is structural (a choice of code path) and cannot "
                    "vary inside one campaign; run one campaign per value"
                )
            _, index = _split(e.column)
            if index is not None and not (isinstance(default, list) and index < len(default)):
                raise ScenarioError(f"vary.{e.column}: {name} has no element {index}")
            if index is None and isinstance(default, list):
                raise ScenarioError(f"vary.{e.column}: vary one element, e.g. {name}[0]")

    # --- what each run is ----------------------------------------------------------------

    @property
    def document(self) -> dict[str, Any]:
        """The spec as ``spec.yaml`` stores it and a worker rebuilds it: its source with its
        chunk size (``--chunk-size`` wins over the file's).
        """
        return self.source | {"chunk_size": self.chunk_size}

    @property
    def window(self) -> tuple[float, float]:
        """The convergence window (s): the spec's, else the last 20 s of the runs."""
        if self.converge_window is not None:
            return self.converge_window
        end = self.base_scenario().duration
        return (max(0.0, end - 20.0), end)

    def loaded_scenario(self) -> Scenario:
        """The spec's scenario as loaded, parsed once per process and file version (8 ms of
        YAML a run otherwise); every configured copy is a deep copy, so it is never changed.
        """
        path = Path(self.scenario)
        return _load(self.scenario, path.stat().st_mtime_ns if path.is_file() else 0)

    def base_scenario(self) -> Scenario:
        """The scenario with the spec's controller, variant, duration and fixed set."""
        return configure(
            self.loaded_scenario(), self.controller, self.variant, self.duration, self.fixed
        )

    def draws(self, run: int) -> dict[str, Any]:
        """The drawn values of run ``run`` (``column -> value``)."""
        if not 0 <= run < self.runs:
            raise IndexError(f"run {run} outside 0..{self.runs - 1}")
        if self.entries and all(e.kind == "grid" for e in self.entries):
            combo = next(
                itertools.islice(itertools.product(*(e.args for e in self.entries)), run, None)
            )
            return {e.column: v for e, v in zip(self.entries, combo, strict=True)}
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(run,)))
        return {e.column: e.draw(rng) for e in self.entries}

    def overrides(self, draws: Mapping[str, Any], base: Scenario | None = None) -> list[str]:
        """The ``--set`` list of one run: the fixed set, then the drawn values as whole
        parameters (``plant.initial_state=[...]`` for a start offset).
        """
        base = base or self.base_scenario()
        out = list(self.fixed)
        vectors: dict[str, list[Any]] = {}
        start = {k.split(".", 1)[1]: v for k, v in draws.items() if k.startswith(START_OFFSET)}
        for column, value in draws.items():
            if column.startswith(START_OFFSET + "."):
                continue
            name, index = _split(column)
            if index is None:
                out.append(f"{name}={yaml_value(value)}")
                continue
            if name not in vectors:
                node, _, key = name.partition(".")
                vectors[name] = list(base.params(node).get(key))
            vectors[name][index] = value
        out += [f"{name}={yaml_value(vec)}" for name, vec in vectors.items()]
        if start:
            out.append(f"plant.initial_state={yaml_value(start_state(base, **start))}")
        return out


def start_state(
    scenario: Scenario,
    distance: float = 0.0,
    bearing: float = 0.0,
    heading: float = 0.0,
    speed: float = 0.0,
) -> list[float]:
    """``[x, y, psi, speed, 0, 0]``: the scored point (``scenario.hand_offset`` ahead, eq. (8))
    ``distance`` m from ``eta_d(0)`` in the world direction ``bearing``, the heading ``heading``
    from the reference's direction of travel at ``t = 0`` (at rest: its direction a second later,
    else east), moving ahead at ``speed`` (default at rest).
    """
    traj = build_trajectory(scenario.params("reference"))
    ref = traj.sample(0.0)
    vx, vy = ref.vel
    if math.hypot(vx, vy) < 1e-9:
        later = traj.sample(1.0).pos
        vx, vy = later[0] - ref.pos[0], later[1] - ref.pos[1]
    course = math.atan2(vy, vx) if math.hypot(vx, vy) > 1e-12 else 0.0
    psi = course + heading
    psi = math.atan2(math.sin(psi), math.cos(psi))
    px = ref.pos[0] + distance * math.cos(bearing)
    py = ref.pos[1] + distance * math.sin(bearing)
    l = scenario.hand_offset
    x, y = hand_point(px, py, math.cos(psi), math.sin(psi), -l)  # eq. (8) walked back
    return [x, y, psi, speed, 0.0, 0.0]


def _split(column: str) -> tuple[str, int | None]:
    m = _ELEMENT.match(column)
    if m:
        return m.group("name"), int(m.group("index"))
    return column, None


@functools.lru_cache(maxsize=8)
def _load(scenario: str, _version: int) -> Scenario:
    return Scenario.load(scenario)
