"""The shape of the code: the dependency arrows of docs/architecture.md go one way, no module
cycle, and every package.xml declares what its package imports (rosdep and colcon read them).
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = ("auv_msgs_py", "auv_plant_sim", "auv_ftc_ros")

# docs/architecture.md, bottom to top; a module may import its own layer and the ones below
BOTTOM = {
    "auv_msgs_py." + m
    for m in (
        "contract",
        "frames",
        "timebase",
        "state",
        "errors",
        "params",
        "source_gate",
        "hull",
        "realtime",
        "yaml_io",
        "transport",
    )
}
ADAPTERS = {"auv_msgs_py." + m for m in ("node_tools", "cdr", "convert", "pinned", "lifecycle")}
# one folder per layer in auv_ftc_ros (its package docstring says so): a module is placed by the
# folder it sits in; ``api`` (the public controller API) is a builder at the package's top
FOLDERS = {
    "auv_ftc_ros.core": "core",
    "auv_ftc_ros.builders": "builders",
    "auv_ftc_ros.nodes": "nodes",
    "auv_ftc_ros.apps": "apps",
    "auv_ftc_ros.bench": "bench",
    "auv_plant_sim": "plant",
}
BUILDERS = {"auv_ftc_ros.api"}
NODES = {"auv_plant_sim.plant_node"}
ROS = {
    "rclpy",
    "builtin_interfaces",
    "diagnostic_msgs",
    "geometry_msgs",
    "nav_msgs",
    "rcl_interfaces",
    "rosgraph_msgs",
    "std_msgs",
    "std_srvs",
    "trajectory_msgs",
    "visualization_msgs",
    "tf2_msgs",
    "launch",
    "launch_ros",
}
# import name -> the package.xml key that provides it
ROSDEP = {"numpy": "python3-numpy", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib"}
# PyPI-only (no rosdep key): documented in auv_ftc_ros/package.xml, installed by the pip route
PIP_ONLY = {"rosbags", "mcap", "mcap_ros2", "dask", "distributed", "foxglove", "websockets"}


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in (SRC / pkg).rglob("*.py"):
            rel = f.relative_to(SRC / pkg)
            if rel.parts[0] in ("setup.py", "launch"):
                continue
            name = ".".join(rel.with_suffix("").parts)
            out[name.removesuffix(".__init__")] = f
    return out


def imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at module level or inside functions."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return found


def layer(module: str) -> str:
    """The layer of a module; every module is placed here by name or by its folder.

    Raises:
        LookupError: a module no layer names (a new module must be placed).

    """
    if module in BOTTOM:
        return "bottom"
    if module in ADAPTERS:
        return "adapters"
    if module in NODES:
        return "nodes"
    if module in BUILDERS:
        return "builders"
    for folder, name in FOLDERS.items():
        if module == folder or module.startswith(folder + "."):
            return name
    raise LookupError(f"{module}: in no layer (test/test_layout.py, docs/architecture.md)")


ALLOWED = {
    "bottom": {"bottom"},
    "plant": {"bottom", "plant"},
    "core": {"bottom", "core"},
    "adapters": {"bottom", "adapters"},
    "builders": {"bottom", "plant", "core", "adapters", "builders"},
    "nodes": {"bottom", "plant", "core", "adapters", "builders", "nodes"},
    "apps": {"bottom", "plant", "core", "adapters", "builders", "apps"},
    # the instruments' wing, above the product: what a user runs never stands on it
    "bench": {"bottom", "plant", "core", "adapters", "builders", "apps", "bench"},
}
# the one arrow into the wing: the CLI registers ``auv-ftc bench``'s parser
INTO_BENCH = {("auv_ftc_ros.apps.cli", "auv_ftc_ros.bench.cli")}


def project_imports(path: Path, known: dict[str, Path]) -> set[str]:
    return {m for m in imports(path) if m in known}


def test_every_module_is_placed_in_a_layer():
    unplaced = []
    for name in modules():
        if name not in PACKAGES:
            try:
                layer(name)
            except LookupError as exc:
                unplaced.append(str(exc))
    assert not unplaced, "\n".join(unplaced)
    named = BOTTOM | ADAPTERS | BUILDERS | NODES | set(FOLDERS)
    assert all(m in modules() for m in named)  # no stale name


def test_every_module_has_a_layer_and_the_arrows_go_down():
    known = modules()
    wrong = []
    for name, path in known.items():
        if name in PACKAGES:
            continue
        here = layer(name)
        for dep in project_imports(path, known):
            if dep in PACKAGES:
                continue
            if (name, dep) in INTO_BENCH:
                continue
            if layer(dep) not in ALLOWED[here]:
                wrong.append(f"{name} ({here}) imports {dep} ({layer(dep)})")
        if here in ("bottom", "plant", "core"):
            ros = {m.split(".")[0] for m in imports(path)} & ROS
            if ros:
                wrong.append(f"{name} ({here}) imports ROS: {sorted(ros)}")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle():
    known = modules()
    graph = {
        n: {d for d in project_imports(p, known) if d not in PACKAGES} for n, p in known.items()
    }
    state: dict[str, int] = {}

    def visit(n: str, stack: list[str]) -> None:
        state[n] = 1
        for d in sorted(graph.get(n, ())):
            if state.get(d) == 1:
                pytest.fail("import cycle: " + " -> ".join([*stack[stack.index(d) :], d]))
            if d not in state:
                visit(d, [*stack, d])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_what_the_package_imports(pkg):
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == pkg
    assert root.find("export/build_type").text == "ament_python"
    declared = {e.text for e in root.findall("exec_depend")}
    used = set()
    for f in (SRC / pkg).rglob("*.py"):
        if f.name != "setup.py":
            used |= {m.split(".")[0] for m in imports(f)}
    used -= set(sys.stdlib_module_names) | {pkg, "__future__"}
    needed = {ROSDEP.get(m, m) for m in used - PIP_ONLY}
    assert needed <= declared, f"{pkg}/package.xml lacks {sorted(needed - declared)}"
    project = {p for p in PACKAGES if p != pkg}
    extra = declared - needed - {ROSDEP[m] for m in ROSDEP} - project
    assert not extra, f"{pkg}/package.xml declares unused {sorted(extra)}"


def test_the_bench_wing_holds_the_instruments():
    """Benchmarks, the bare graph, the numpy call counter and the load generator live in
    ``auv_ftc_ros/bench/``, and the product enters the wing only through the CLI's parser.
    """
    known = modules()
    wing = {n for n in known if n not in PACKAGES and layer(n) == "bench"}
    for instrument in ("sim", "sil", "campaign", "bare_graph", "numpy_calls", "load_publisher"):
        assert f"auv_ftc_ros.bench.{instrument}" in wing
    entering = {
        (n, d)
        for n, p in known.items()
        if n not in wing
        for d in project_imports(p, known)
        if d in wing and n not in PACKAGES
    }
    assert entering == INTO_BENCH
