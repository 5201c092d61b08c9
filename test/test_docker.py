"""Lint of the ROS route's docker/ros/Dockerfile and docker/ros/compose.yaml (its base image,
ros:jazzy, is on Docker Hub, which this machine cannot reach: it is not built here), and of the
pip route's docker/compose.yaml, whose containers `make docker-test` runs (test/docker/)."""

import ast
import json
import os
import re
import shlex
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = ROOT / "docker" / "ros" / "Dockerfile"
COMPOSE = ROOT / "docker" / "ros" / "compose.yaml"
PIP_COMPOSE = ROOT / "docker" / "compose.yaml"
NODE_SERVICES = {"plant", "reference", "actuator_channel", "controller"}


def instructions() -> list[tuple[str, str]]:
    text = re.sub(r"\\\n", " ", DOCKERFILE.read_text())
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            op, _, rest = line.partition(" ")
            out.append((op.upper(), rest.strip()))
    return out


def console_scripts(pkg: str) -> set[str]:
    tree = ast.parse((ROOT / "src" / pkg / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            scripts = ast.literal_eval(node.value)["console_scripts"]
            return {s.split("=")[0].strip() for s in scripts}
    return set()


def test_base_image_is_the_pinned_official_jazzy_image():
    froms = [arg for op, arg in instructions() if op == "FROM"]
    assert len(froms) == 1
    image = froms[0]
    assert re.fullmatch(r"ros:jazzy-ros-base-noble(@sha256:[0-9a-f]{64})?", image), image


def test_copy_sources_exist_and_entrypoint_is_executable():
    copies = [arg.split() for op, arg in instructions() if op == "COPY"]
    assert copies
    for *sources, _dest in copies:
        for src in sources:
            assert (ROOT / src).exists(), f"COPY source {src} does not exist"
    entry = [arg for op, arg in instructions() if op == "ENTRYPOINT"]
    assert len(entry) == 1
    target = yaml.safe_load(entry[0])[0]
    copied = {dest: srcs for *srcs, dest in copies}
    assert target in copied, "the entrypoint must be COPY'd into the image"
    script = ROOT / copied[target][0]
    assert os.access(script, os.X_OK), f"{script} is not executable"
    mode = subprocess.run(
        ["git", "ls-files", "-s", str(script)], cwd=ROOT, capture_output=True, text=True
    )
    if mode.stdout:  # committed: the executable bit must be in git too
        assert mode.stdout.startswith("100755"), mode.stdout
    body = script.read_text()
    assert body.startswith("#!/bin/bash") and "/opt/ros/jazzy/setup.bash" in body
    assert "/ws/install/setup.bash" in body and 'exec "$@"' in body


def test_only_named_packages_are_installed():
    runs = [arg for op, arg in instructions() if op == "RUN"]
    assert any("colcon build" in r for r in runs)
    apt: set[str] = set()
    for run in runs:
        assert not re.search(r"\b(curl|wget)\b|\| *(ba)?sh\b", run), run
        for part in re.split(r"&&|;", run):
            words = shlex.split(part)
            if words[:2] == ["apt-get", "install"]:
                pkgs = [w for w in words[2:] if not w.startswith("-")]
                assert pkgs
                for p in pkgs:
                    assert re.fullmatch(r"[a-z0-9][a-z0-9+.-]+", p), (
                        f"not a plain package name: {p}"
                    )
                apt.update(pkgs)
            if words[:2] in (["pip", "install"], ["pip3", "install"]):
                for p in words[2:]:
                    assert p.startswith("-") or re.fullmatch(
                        r"[A-Za-z0-9_.-]+==[0-9][A-Za-z0-9.]*", p
                    ), p
    assert not any(op == "ADD" for op, _ in instructions()), "use COPY, not ADD"
    # every non-ROS exec_depend of the packages is installed from the archive
    for pkg in ("auv_msgs_py", "auv_plant_sim", "auv_ftc_ros"):
        for dep in ET.parse(ROOT / "src" / pkg / "package.xml").getroot().iter("exec_depend"):
            if dep.text.startswith("python3-"):
                assert dep.text in apt, f"{pkg} needs {dep.text}"


@pytest.fixture(scope="module")
def compose():
    return yaml.safe_load(COMPOSE.read_text())


def test_compose_runs_one_installed_executable_per_service(compose):
    services = compose["services"]
    assert NODE_SERVICES | {"recorder"} <= set(services)
    for name in NODE_SERVICES:
        words = shlex.split(services[name]["command"])
        assert words[:2] == ["ros2", "run"], words
        pkg, exe = words[2], words[3]
        assert exe in console_scripts(pkg), f"{pkg} installs no executable {exe}"
        assert exe == name
        params = words[words.index("--params-file") + 1]
        m = re.fullmatch(r"/ws/install/(\w+)/share/\1/config/(\w+\.yaml)", params)
        assert m and (ROOT / "src" / m.group(1) / "config" / m.group(2)).is_file(), params
    rec = shlex.split(services["recorder"]["command"])
    assert rec[:2] == ["bash", "-c"] and shlex.split(rec[2])[1:4] == ["ros2", "bag", "record"]


def test_compose_shares_one_domain_and_builds_the_dockerfile(compose):
    domains = {str(s["environment"]["ROS_DOMAIN_ID"]) for s in compose["services"].values()}
    assert len(domains) == 1 and domains != {"0"}
    for s in compose["services"].values():
        build = s["build"]
        assert (COMPOSE.parent / build["context"] / build["dockerfile"]).resolve() == DOCKERFILE


def test_ros2_works_in_compose_exec_without_the_entrypoint():
    """`docker compose exec SERVICE ros2 ...` skips the entrypoint, so the image must put a ros2
    on the default PATH (/usr/local/bin) that sources the environment itself."""
    runs = " ".join(rest for op, rest in instructions() if op == "RUN")
    m = re.search(r"printf '([^']*)' > /usr/local/bin/ros2", runs)
    assert m, "no /usr/local/bin/ros2 wrapper"
    script = m.group(1).encode().decode("unicode_escape")
    assert script.startswith("#!/bin/bash\n")
    assert 'exec /entrypoint.sh /opt/ros/jazzy/bin/ros2 "$@"' in script  # absolute: no recursion
    assert "chmod +x /usr/local/bin/ros2" in runs
    entry = (ROOT / "docker" / "ros" / "entrypoint.sh").read_text()
    assert "source /opt/ros/jazzy/setup.bash" in entry and 'exec "$@"' in entry


def test_each_compose_up_records_a_fresh_bag(compose):
    """rosbag2 refuses an existing output directory: a fixed name breaks the second `up`."""
    words = shlex.split(compose["services"]["recorder"]["command"])
    assert words[:2] == ["bash", "-c"]
    inner = shlex.split(words[2])
    assert inner[:4] == ["exec", "ros2", "bag", "record"]
    out = " ".join(inner[inner.index("--output") + 1 :])
    # $$ is compose's escape for a literal $: the shell in the container expands the date
    assert out.startswith("/bags/run_$$(date") and out.endswith(")"), out
    assert (
        "../bags:/bags" in compose["services"]["recorder"]["volumes"]
    )  # the bags folder next to docker/ros


def test_the_live_view_is_an_optional_service_on_the_loopback(compose):
    fox = compose["services"]["foxglove"]
    assert fox["profiles"] == ["foxglove"]
    words = shlex.split(fox["command"])
    assert words[:4] == ["ros2", "run", "auv_ftc_ros", "foxglove"]
    assert words[3] in console_scripts("auv_ftc_ros")
    assert fox["ports"] == ["127.0.0.1:8765:8765"] and "port:=8765" in words
    runs = " ".join(rest for op, rest in instructions() if op == "RUN")
    assert "foxglove-sdk==0.30.3" in runs
    layout = json.loads((ROOT / "src/auv_ftc_ros/foxglove/auv_ftc.json").read_text())
    assert (ROOT / "docs/foxglove_layout.json").read_text() == json.dumps(layout, indent=2) + "\n"


def test_the_pip_compose_runs_each_node_in_its_own_container_on_an_internal_network():
    """docker/compose.yaml: `auv-ftc node NAME` per node service, the launcher supervising them
    (`--external all`) with its run directory on the host; no route out of the DDS network, so
    discovery by static peers that name every service of the graph.
    """
    compose = yaml.safe_load(PIP_COMPOSE.read_text())
    services = compose["services"]
    assert NODE_SERVICES | {"launcher"} <= set(services)
    for name in NODE_SERVICES:
        assert shlex.split(services[name]["command"])[:2] == ["node", name]
    launcher = shlex.split(services["launcher"]["command"])
    assert launcher[:2] == ["sh", "-c"] and "--external all" in launcher[2]
    assert "--out /runs/run_$$(date" in launcher[2]  # a fresh run directory per up
    assert services["launcher"]["volumes"] == ["${AUV_FTC_RUNS:-./runs}:/runs"]
    assert compose["networks"]["dds"]["internal"] is True
    addresses = set()
    for name in NODE_SERVICES | {"launcher"}:
        env = services[name]["environment"]
        assert env == services["plant"]["environment"]  # one environment, one list of peers
        addresses.add(services[name]["networks"]["dds"]["ipv4_address"])
        assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
    # every fixed address is a peer of every container, and outside the dynamic range
    peers = services["launcher"]["environment"]["ROS_STATIC_PEERS"].split(";")
    assert set(peers) == addresses and len(addresses) == 5
    (ipam,) = compose["networks"]["dds"]["ipam"]["config"]
    net = "${AUV_FTC_NET:-10.231.7}"
    assert ipam == {"subnet": f"{net}.0/24", "ip_range": f"{net}.128/25"}
    assert all(a.startswith(net + ".") and int(a.rsplit(".", 1)[1]) < 128 for a in addresses)
    assert services["foxglove"]["ports"] == ["127.0.0.1:8765:8765"]
