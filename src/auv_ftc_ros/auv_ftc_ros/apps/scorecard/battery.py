"""Scorecard batteries: a versioned, packaged list of cells, each a campaign of fixed draws and the
envelope its numbers are judged against (``docs/scorecard.md``).

A battery file is YAML: ``battery`` (its version name), ``description``, ``envelope`` (the bounds
of every cell unless the cell states its own for the same number), ``quick`` (what ``--quick``
changes in every cell) and ``cells``. A cell is ``name``, ``why``, ``spec`` (a campaign spec,
``docs/campaigns.md``, without ``controller`` or ``variant``: the scorecard sets the law),
``envelope`` and ``quick`` (its own ``runs``, ``duration``, ``converge_window``; its ``set``
is appended to the spec's). Keys starting with ``_`` are YAML anchors for the cells to share,
and read as nothing else. A bad file is refused with the reason, before anything runs.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_ftc_ros.apps.campaign.spec import SPEC_FIELDS, SPEC_KEYS
from auv_ftc_ros.builders.scenario import share_dirs
from auv_msgs_py.params import ScenarioError
from auv_msgs_py.yaml_io import load_text

DEFAULT_BATTERY = "v1"
TIERS = ("full", "quick")
BATTERY_KEYS = ("battery", "description", "envelope", "quick", "cells")
CELL_KEYS = ("name", "why", "spec", "envelope", "quick")
QUICK_KEYS = ("runs", "duration", "converge_window", "set")
# the scorecard chooses these for every cell: the law judged, and one chunk per cell
SCORECARD_SET_KEYS = ("controller", "variant", "chunk_size")


@dataclass(frozen=True)
class Stat:
    """One number of a cell, for one law.

    Attributes:
        key: its name in ``scorecard.json`` and in envelopes.
        label: its column heading.
        unit: its unit.
        column: the ``runs.csv`` column it summarises (``None``: the share converged).
        quantile: the quantile over the cell's runs (the empirical one, no interpolation).

    """

    key: str
    label: str
    unit: str
    column: str | None
    quantile: float | None


# Over every run of the cell that was not refused; a diverged run counts as +inf in every
# quantile (it did not settle, its error and its peaks are unbounded), a run that never settled
# into the tolerance as +inf in the settle time.
STATS = (
    Stat("converged_pct", "converged", "%", None, None),
    Stat("rms_m_p50", "RMS error p50", "m", "rms_error_m", 0.50),
    Stat("settle_s_p95", "settle p95", "s", "settle_tol_time_s", 0.95),
    Stat("post_fault_error_m_p95", "error after fault p95", "m", "max_error_post_fault_m", 0.95),
    Stat("tv_mu_u_p50", "TV(mu_u) p50", "N/s", "mu_total_variation_per_s.u", 0.50),
    Stat("tv_mu_r_p50", "TV(mu_r) p50", "N m/s", "mu_total_variation_per_s.r", 0.50),
    Stat("peak_surge_m_s_p95", "peak surge p95", "m/s", "peak_surge_speed_m_s", 0.95),
    Stat("peak_yaw_rate_rad_s_p95", "peak yaw rate p95", "rad/s", "peak_yaw_rate_rad_s", 0.95),
)
STAT_KEYS = tuple(s.key for s in STATS)
BOUND_OPS = ("min", "max")


@dataclass(frozen=True)
class Bound:
    """One threshold of an envelope: ``stat >= value`` (``min``) or ``stat <= value`` (``max``)."""

    stat: str
    op: str
    value: float

    def holds(self, x: float | None) -> bool:
        """Whether ``x`` meets it (no value meets no bound)."""
        if x is None or math.isnan(x):
            return False
        return x >= self.value if self.op == "min" else x <= self.value

    @property
    def text(self) -> str:
        """``>= 90`` or ``<= 40``."""
        return f"{'>=' if self.op == 'min' else '<='} {self.value:g}"


@dataclass(frozen=True)
class Cell:
    """One condition of the battery (see the module docstring)."""

    name: str
    why: str
    spec: Mapping[str, Any]
    envelope: tuple[Bound, ...]
    quick: Mapping[str, Any]

    def doc(self, controller: str, tier: str, extra_set: Sequence[str] = ()) -> dict[str, Any]:
        """The campaign spec document of this cell for ``controller`` in ``tier``
        (``extra_set`` appended to its set: the judged law's own ``--set``).
        """
        doc = dict(self.spec) | {"controller": controller}
        if tier == "quick":
            for key, value in self.quick.items():
                if key == "set":
                    doc["set"] = [*doc.get("set", []), *value]
                elif key == "runs":  # the first runs of the full tier's draws
                    doc["runs"] = min(int(doc.get("runs", SPEC_FIELDS["runs"].default)), value)
                else:
                    doc[key] = value
        if extra_set:
            doc["set"] = [*doc.get("set", []), *extra_set]
        return doc


@dataclass(frozen=True)
class Battery:
    """A loaded battery: its version name, text and cells."""

    name: str
    description: str
    cells: tuple[Cell, ...]
    path: Path
    sha256: str

    @classmethod
    def load(cls, which: str = DEFAULT_BATTERY) -> Battery:
        """A packaged battery by name (``v1``) or a battery file's path.

        Raises:
            ScenarioError: an unknown name, or a file that is not a valid battery (the key and
                the reason).

        """
        path = battery_path(which)
        text = path.read_text()
        doc = load_text(text, str(path))
        return cls.from_dict(doc, path, hashlib.sha256(text.encode()).hexdigest())

    @classmethod
    def from_dict(cls, doc: Any, path: Path, sha256: str = "") -> Battery:
        """Validate a parsed battery (see :meth:`load`)."""
        where = str(path)
        if not isinstance(doc, Mapping):
            raise ScenarioError(f"{where}: a battery is a mapping (battery, cells, ...)")
        keys = {k for k in doc if not str(k).startswith("_")}
        unknown = sorted(keys - set(BATTERY_KEYS))
        if unknown:
            raise ScenarioError(f"{where}: unknown key(s) {unknown}; known: {BATTERY_KEYS}")
        name = doc.get("battery")
        if not isinstance(name, str) or not name:
            raise ScenarioError(f"{where}: 'battery' names the version, e.g. battery: v1")
        default = _envelope(doc.get("envelope") or {}, f"{where}: envelope")
        quick = _quick(doc.get("quick") or {}, f"{where}: quick")
        cells_doc = doc.get("cells")
        if not isinstance(cells_doc, list) or not cells_doc:
            raise ScenarioError(f"{where}: 'cells' is a list of cells (name, why, spec, ...)")
        cells: list[Cell] = []
        for i, c in enumerate(cells_doc):
            cells.append(_cell(c, f"{where}: cells[{i}]", default, quick))
        names = [c.name for c in cells]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ScenarioError(f"{where}: cell names must be unique; repeated: {dupes}")
        return cls(name, str(doc.get("description") or ""), tuple(cells), path, sha256)

    def select(self, names: Sequence[str] | None) -> tuple[Cell, ...]:
        """The cells named (all when ``None``), in the battery's order.

        Raises:
            ScenarioError: a name that is not a cell of the battery.

        """
        if names is None:
            return self.cells
        known = [c.name for c in self.cells]
        missing = [n for n in names if n not in known]
        if missing:
            raise ScenarioError(f"--cells: {missing} not in battery {self.name}: {known}")
        return tuple(c for c in self.cells if c.name in names)


def battery_path(which: str) -> Path:
    """The file of a packaged battery name, or ``which`` as a path.

    Raises:
        ScenarioError: neither a packaged battery nor an existing file.

    """
    path = Path(which)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise ScenarioError(f"battery file {path} does not exist")
        return path
    for d in share_dirs("scorecards"):
        candidate = d / f"{which}.yaml"
        if candidate.is_file():
            return candidate
    raise ScenarioError(f"unknown battery {which!r}; packaged: {', '.join(packaged_batteries())}")


def packaged_batteries() -> list[str]:
    """The names of the packaged batteries."""
    return sorted({f.stem for d in share_dirs("scorecards") for f in d.glob("*.yaml")})


def _envelope(doc: Any, where: str) -> dict[str, Bound | None]:
    if not isinstance(doc, Mapping):
        raise ScenarioError(
            f"{where}: a mapping of numbers to bounds, e.g. converged_pct: {{min: 90}}"
        )
    out: dict[str, Bound | None] = {}
    for stat, body in doc.items():
        if stat not in STAT_KEYS:
            raise ScenarioError(f"{where}: unknown number {stat!r}; one of {STAT_KEYS}")
        if body is None:  # a cell may drop a bound of the battery's default
            out[str(stat)] = None
            continue
        if not isinstance(body, Mapping) or len(body) != 1:
            raise ScenarioError(f"{where}.{stat}: one bound, {{min: X}} or {{max: X}}")
        ((op, value),) = body.items()
        if op not in BOUND_OPS:
            raise ScenarioError(f"{where}.{stat}: the bound is min or max, got {op!r}")
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise ScenarioError(f"{where}.{stat}.{op}: a finite number, got {value!r}")
        out[str(stat)] = Bound(str(stat), str(op), float(value))
    return out


def _quick(doc: Any, where: str) -> dict[str, Any]:
    if not isinstance(doc, Mapping) or not set(doc) <= set(QUICK_KEYS):
        raise ScenarioError(f"{where}: a mapping of {', '.join(QUICK_KEYS)}")
    if "set" in doc and not isinstance(doc["set"], list):
        raise ScenarioError(f"{where}.set: a list of NODE.NAME=VALUE")
    if "runs" in doc and (isinstance(doc["runs"], bool) or not isinstance(doc["runs"], int)):
        raise ScenarioError(f"{where}.runs: an integer")
    return dict(doc)


def _cell(
    doc: Any, where: str, default: Mapping[str, Bound | None], quick: Mapping[str, Any]
) -> Cell:
    if not isinstance(doc, Mapping):
        raise ScenarioError(f"{where}: a cell is a mapping ({', '.join(CELL_KEYS)})")
    unknown = sorted(set(doc) - set(CELL_KEYS))
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown}; known: {CELL_KEYS}")
    name = doc.get("name")
    if not isinstance(name, str) or not name.replace("_", "").isalnum() or not name.islower():
        raise ScenarioError(f"{where}: name is lower case, digits and _, got {name!r}")
    where = f"{where} ({name})"
    if not isinstance(doc.get("why"), str) or not doc["why"].strip():
        raise ScenarioError(f"{where}: 'why' says what the cell tests")
    spec = doc.get("spec")
    if not isinstance(spec, Mapping):
        raise ScenarioError(f"{where}: 'spec' is a campaign spec (docs/campaigns.md)")
    bad = sorted(set(spec) & set(SCORECARD_SET_KEYS))
    if bad:
        raise ScenarioError(f"{where}: spec cannot set {bad}: the scorecard sets the law")
    unknown = sorted(set(spec) - set(SPEC_KEYS))
    if unknown:
        raise ScenarioError(f"{where}: unknown campaign key(s) {unknown}")
    if "seed" not in spec:
        raise ScenarioError(f"{where}: a cell states its seed (its draws are part of the battery)")
    envelope = dict(default) | _envelope(doc.get("envelope") or {}, f"{where}: envelope")
    own_quick = dict(quick) | _quick(doc.get("quick") or {}, f"{where}: quick")
    return Cell(
        name=name,
        why=doc["why"].strip(),
        spec=dict(spec),
        envelope=tuple(b for b in envelope.values() if b is not None),
        quick=own_quick,
    )
