"""Your controller in the testbed (docs/your-controller.md): a plug-in package outside the project,
installed with pip, found by name in ``sim``, ``campaign`` (batch engine), ``sil`` and ``params``;
the same law as an external ROS node that imports nothing from auv-ftc; broken and branching
plug-ins refused or rerouted with their reason.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from conftest import fresh_domain, ros_scope

ROOT = Path(__file__).resolve().parents[1]
EXTERNAL = ROOT / "examples" / "external_controller" / "hand_pd_node.py"


def cli(env: dict[str, str], *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="session")
def hand_pd_sim(plugin_env, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hand_pd_sim")
    res = cli(
        plugin_env,
        "sim",
        "--controller",
        "hand_pd",
        "--duration",
        "3",
        "--out",
        str(out),
        "--no-figures",
        "--compare",
        "fxtnn",
    )
    assert res.returncode == 0, res.stderr
    return out


def test_the_plug_in_is_found_by_name_in_params_and_sim(plugin_env, hand_pd_sim):
    res = cli(plugin_env, "params", "controller")
    assert res.returncode == 0, res.stderr
    assert "hand_pd.kp" in res.stdout and "position gain (1/s^2)" in res.stdout
    listed = "fxtnn | baseline | los_pid | open_loop | branching_law | diverging_law | hand_pd"
    assert listed + " | raising_law" in res.stdout
    m = json.loads((hand_pd_sim / "metrics.json").read_text())
    assert m["controller"] == "hand_pd" and m["diverged_at_s"] is None
    s = np.load(hand_pd_sim / "timeseries.npz")
    assert {"s1_1", "s1_2", "hand_accel_1", "hand_accel_2"} <= set(s.files)  # its own internals
    assert np.all(np.isfinite(s["mu_u"])) and np.any(s["mu_u"] != 0.0)
    compared = json.loads((hand_pd_sim / "fxtnn" / "metrics.json").read_text())
    assert compared["controller"] == "fxtnn"


def test_unknown_and_broken_plug_ins_are_refused_up_front(plugin_env, tmp_path):
    res = cli(plugin_env, "sim", "--controller", "nope", "--out", str(tmp_path / "a"))
    assert res.returncode == 2 and "installed: fxtnn, baseline" in res.stderr, res.stderr
    assert "hand_pd" in res.stderr and "broken_law" in res.stderr  # usable, and not
    res = cli(plugin_env, "sim", "--controller", "broken_law", "--out", str(tmp_path / "b"))
    assert res.returncode == 2, res.stderr
    assert "fails to import: ImportError: no module named scipy_fancy" in res.stderr
    res = cli(plugin_env, "sil", "--controller", "broken_law", "--out", str(tmp_path / "c"))
    assert res.returncode == 2 and "fails to import" in res.stderr
    assert not any((tmp_path / d).exists() for d in ("a", "b", "c"))  # nothing written
    assert "Traceback" not in res.stderr


def _campaign(tmp_path: Path, controller: str, runs: int = 8) -> Path:
    spec = tmp_path / f"{controller}.yaml"
    spec.write_text(
        textwrap.dedent(f"""\
        scenario: paper
        controller: {controller}
        duration: 12.0
        runs: {runs}
        seed: 3
        converge_window: [8.0, 12.0]
        vary:
          start_offset:
            distance: {{loguniform: [1.0, 20.0]}}
            bearing: {{uniform: [0.0, 6.283185307179586]}}
            heading: {{uniform: [-3.141592653589793, 3.141592653589793]}}
          controller.hand_pd.kp: {{uniform: [2.0, 6.0]}}
    """)
    )
    return spec


def _rows(out: Path) -> list[dict[str, str]]:
    return list(csv.DictReader((out / "runs.csv").open()))


def test_the_plug_in_runs_on_the_batch_engine_as_on_the_scalar_one(plugin_env, tmp_path):
    """Written once: the same law on arrays over the runs equals it run by run (metrics 1e-9)."""
    spec = _campaign(tmp_path, "hand_pd")
    outs = {}
    for engine in ("batch", "scalar"):
        outs[engine] = tmp_path / engine
        res = cli(
            plugin_env,
            "campaign",
            str(spec),
            "--out",
            str(outs[engine]),
            "--engine",
            engine,
            "--workers",
            "1",
            "--no-figures",
        )
        assert res.returncode == 0, res.stderr
    batch, scalar = _rows(outs["batch"]), _rows(outs["scalar"])
    assert len(batch) == len(scalar) == 8
    summary = json.loads((outs["batch"] / "summary.json").read_text())
    assert summary["engine"] == "batch"
    for a, b in zip(batch, scalar, strict=True):
        for key in (
            "window_error_max_m",
            "peak_yaw_rate_rad_s",
            "peak_surge_speed_m_s",
            "tau_u_range_max",
            "settle_tol_time_s",
        ):
            if key in a and a[key] not in ("", "nan"):
                assert float(a[key]) == pytest.approx(float(b[key]), rel=1e-9, abs=1e-12), key


def test_a_law_that_branches_runs_on_the_scalar_engine_and_says_why(plugin_env, tmp_path):
    out = tmp_path / "c"
    res = cli(
        plugin_env,
        "campaign",
        str(_campaign(tmp_path, "branching_law", runs=2)),
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-figures",
    )
    assert res.returncode == 0, res.stderr
    assert "branching_law: scalar engine (the batch engine cannot run it" in res.stderr
    assert json.loads((out / "summary.json").read_text())["engine"] == "scalar"


def test_the_plug_in_in_the_lock_step_graph_equals_its_sim_run(plugin_env, hand_pd_sim, tmp_path):
    out = tmp_path / "sil"
    res = cli(
        plugin_env,
        "sil",
        "--controller",
        "hand_pd",
        "--duration",
        "3",
        "--out",
        str(out),
        "--no-figures",
    )
    assert res.returncode == 0, res.stderr
    sil, sim = np.load(out / "timeseries.npz"), np.load(hand_pd_sim / "timeseries.npz")
    assert sorted(sil.files) == sorted(sim.files)
    for key in sim.files:
        assert np.array_equal(sil[key], sim[key]), key


def test_the_plug_in_gains_are_live_parameters(plugin_env):
    """The controller node loads the plug-in by name and declares its gains as parameters
    (in-process, own Context): a change in range is applied to the running law, one out of
    range is refused with the reason and changes nothing.
    """
    from rclpy.parameter import Parameter

    from auv_ftc_ros.builders import plugins
    from auv_ftc_ros.nodes.controller import ControllerNode

    site = plugin_env["PYTHONPATH"].split(os.pathsep)[0]
    sys.path.insert(0, site)
    plugins.registry(refresh=True)
    try:
        with ros_scope(fresh_domain()) as ros:
            node = ros.node(
                ControllerNode,
                parameter_overrides=[
                    Parameter("type", value="hand_pd"),
                    Parameter("ref_speed", value=6.28),
                ],
            )
            assert node.ctl.name == "hand_pd" and node.get_parameter("hand_pd.kp").value == 4.0
            [ok] = node.set_parameters([Parameter("hand_pd.kp", value=6.0)])
            assert ok.successful and node.ctl.law.gains.kp == 6.0
            [bad] = node.set_parameters([Parameter("hand_pd.kp", value=500.0)])
            assert not bad.successful and "hand_pd.kp" in bad.reason, bad.reason
            assert node.ctl.law.gains.kp == 6.0 and node.get_parameter("hand_pd.kp").value == 6.0
    finally:
        sys.path.remove(site)
        plugins.registry(refresh=True)  # the other tests see the project's own controllers


def test_an_external_node_that_imports_nothing_of_auv_ftc_keeps_the_contract(
    plugin_env, hand_pd_sim, tmp_path
):
    """The same law as a plain rclpy node: lock-step, bit-identical to the plug-in's sim run,
    its internals (its own labelled layout) recorded, nothing foreign.
    """
    assert "auv_ftc" not in "".join(
        ln for ln in EXTERNAL.read_text().splitlines() if ln.startswith(("import", "from"))
    )
    out = tmp_path / "ext"
    res = cli(
        plugin_env,
        "sil",
        "--controller",
        "hand_pd",
        "--duration",
        "3",
        "--out",
        str(out),
        "--no-figures",
        "--exec",
        f"controller={sys.executable} {EXTERNAL}",
    )
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["foreign_commands"] == 0 and m["failsafe_without_command"] == 0
    ext, sim = np.load(out / "timeseries.npz"), np.load(hand_pd_sim / "timeseries.npz")
    assert sorted(ext.files) == sorted(sim.files)
    for key in sim.files:
        assert np.array_equal(ext[key], sim[key]), key


def test_a_contract_violation_is_named_within_seconds(plugin_env, tmp_path):
    """A node stamping ``mu`` with the wrong time (here: a second ahead) is stopped at once with
    the topic and the stamps, not left to hang until the stall timeout.
    """
    wrong = tmp_path / "wrong_stamp_node.py"
    text = EXTERNAL.read_text().replace(
        'out.header.stamp, out.header.frame_id = header.stamp, "base_link"',
        'out.header.stamp, out.header.frame_id = header.stamp, "base_link"\n'
        "        out.header.stamp.sec += 1",
    )
    assert text != EXTERNAL.read_text()
    wrong.write_text(text)
    res = cli(
        plugin_env,
        "sil",
        "--duration",
        "60",
        "--out",
        str(tmp_path / "run"),
        "--no-figures",
        "--exec",
        f"controller={sys.executable} {wrong}",
    )
    assert res.returncode == 4, res.stderr
    assert "contract violation on /auv/control/mu: mu stamped 1000000000 ns" in res.stderr
    assert "the same stamp" in res.stderr
    events = json.loads((tmp_path / "run" / "events.json").read_text())
    assert any(e["kind"] == "contract_violation" for e in events)
