"""The packages build with colcon into the layout ros2 run / ros2 launch look for, and an
installed node executable runs against the others."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_ftc_ros.apps.launcher import run_sil
from auv_ftc_ros.builders.offline import configure, run_offline
from conftest import fresh_domain

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "auv_msgs_py": [],
    "auv_plant_sim": ["plant"],
    "auv_ftc_ros": ["reference", "actuator_channel", "controller", "auv-ftc"],
}


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    assert colcon, "colcon-core and colcon-ros are pinned in requirements.txt"
    ws = tmp_path_factory.mktemp("ws")
    res = subprocess.run(
        [
            colcon,
            "build",
            "--base-paths",
            str(ROOT / "src"),
            "--build-base",
            str(ws / "build"),
            "--install-base",
            str(ws / "install"),
        ],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return ws / "install"


def test_install_tree_has_what_ros2_run_and_launch_need(install):
    for pkg, exes in PACKAGES.items():
        share = install / pkg / "share"
        assert (share / "ament_index" / "resource_index" / "packages" / pkg).is_file()
        assert (share / pkg / "package.xml").is_file()
        for exe in exes:
            path = install / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), path
    share = install / "auv_ftc_ros" / "share" / "auv_ftc_ros"
    assert (share / "launch" / "sil.launch.py").is_file()
    assert {p.name for p in (share / "config").glob("*.yaml")} >= {"paper.yaml", "line.yaml"}


def test_installed_controller_runs_against_the_others(install, tmp_path, paper):
    site = sorted(str(p) for p in install.glob("*/lib/python3*/site-packages"))
    exe = str(install / "auv_ftc_ros" / "lib" / "auv_ftc_ros" / "controller")
    pythonpath = os.pathsep.join(site)
    where = subprocess.run(
        [sys.executable, "-c", "import auv_ftc_ros.nodes.controller as m; print(m.__file__)"],
        env=dict(os.environ, PYTHONPATH=pythonpath),
        capture_output=True,
        text=True,
        check=True,
    )
    assert where.stdout.startswith(str(install))
    scenario = configure(paper, duration=2.0)
    res = run_sil(
        scenario,
        tmp_path,
        commands={"controller": ["env", f"PYTHONPATH={pythonpath}", exe]},
        domain_id=fresh_domain(),
    )
    assert res.code == 0, res.message
    off = run_offline(scenario).result.series
    assert res.series is not None and len(res.series["t"]) == len(off["t"]) == 200
    assert max(float(np.max(np.abs(res.series[k] - off[k]))) for k in off) <= 1e-9
