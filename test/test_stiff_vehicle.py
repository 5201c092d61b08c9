"""A vehicle RK4 cannot integrate at the plant's ``dt`` is refused before anything runs, in the
file's terms (its fastest rate, RK4's limit, what to change); every packaged vehicle and the
paper's hull pass (auv_plant_sim/simulator.py: check_rates, vehicle_file.py: check_step).
"""

from __future__ import annotations

import math

import pytest

from auv_ftc_ros.builders.scenario import Scenario, build_plant
from auv_msgs_py.params import ScenarioError
from auv_plant_sim.simulator import DEFAULT_DT, RK4_STABILITY, rk4_max_step
from auv_plant_sim.vehicle_file import VEHICLE_DIR, check_step, list_vehicles, load_vehicle
from conftest import vehicle_cli

# positive definite, so accepted by check_vehicle: its yaw damping over its inertia is 5e13 s^-1
STIFF = (VEHICLE_DIR / "otter.yaml").read_text().replace("name: otter", "name: stiff")
for old, new in (
    ("inertia_z: 14.83", "inertia_z: 1.0e-12"),
    ("N_rdot: -25.22", ""),
    ("x_g: 0.153", ""),
):
    STIFF = STIFF.replace(old, new)


def test_rk4s_limit_is_where_its_region_meets_the_real_axis():
    assert rk4_max_step(1.0) == pytest.approx(2.7853, abs=1e-4)
    assert RK4_STABILITY == pytest.approx(rk4_max_step(1.0), abs=1e-3)
    z = 1.0 * complex(math.cos(2.15), math.sin(2.15))  # the region's nearest edge: |z| = 2.62
    assert rk4_max_step(-z) == pytest.approx(2.616, abs=1e-3)
    assert rk4_max_step(0.0) == math.inf and rk4_max_step(complex(-1e-17, 0.0)) == math.inf


@pytest.mark.parametrize("name", list_vehicles())
def test_every_packaged_vehicle_passes_at_the_default_dt(name):
    check_step(load_vehicle(name), DEFAULT_DT, f"vehicle {name}")  # raises if refused
    build_plant(Scenario.load("paper").with_overrides([f"plant.vehicle={name}"]).params("plant"))


def test_the_paper_hull_passes_and_a_stiff_one_is_refused():
    paper = Scenario.load("paper")
    build_plant(paper.params("plant"))
    stiff = paper.with_overrides(["plant.mass=[200.0, 250.0, 1e-2]"])  # d33 / m33 = 5000 s^-1
    with pytest.raises(ScenarioError, match=r"the paper's hull .*in yaw .*m33 = 0.01 kg m\^2"):
        build_plant(stiff.params("plant"))
    # the same hull at a step RK4 can integrate it at
    build_plant(stiff.with_overrides(["plant.dt=1e-4"]).params("plant"))


def test_a_scaled_vehicle_past_the_limit_is_refused_naming_the_scales(tmp_path):
    s = Scenario.load("paper").with_overrides(
        [
            "plant.vehicle=otter",
            "plant.vehicle.scale.inertia=1e-4",
            "plant.vehicle.scale.added_mass=1e-4",
        ]
    )
    with pytest.raises(
        ScenarioError, match=r"vehicle otter with .*vehicle.scale.*cannot integrate"
    ):
        build_plant(s.params("plant"))


@pytest.mark.parametrize("command", ["sim", "sil"])
def test_the_stiff_vehicle_is_refused_before_anything_runs(tmp_path, command):
    path = tmp_path / "stiff.yaml"
    path.write_text(STIFF)
    load_vehicle(str(path))  # a vehicle the file checks accept
    out = tmp_path / "out"
    res = vehicle_cli(command, path, out)
    assert res.returncode == 2, res.stderr
    err = res.stderr
    assert "Traceback" not in err and f"vehicle {path}: RK4 at plant.dt = 0.001 s" in err, err
    assert "its fastest rate, in yaw" in err and "hydro.inertia_z - hydro.N_rdot = 1e-12" in err
    assert "is 4.005e+13 s^-1" in err and "stable up to 2785 s^-1" in err, err
    assert "a larger inertia (hydro.inertia_z" in err and "smaller damping (hydro.N_r" in err
    assert "or a plant.dt of at most" in err
    assert not out.exists()  # nothing written, no process started
