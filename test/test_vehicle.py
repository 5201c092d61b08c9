"""Vehicles (auv_plant_sim/vehicle.py, vehicle_file.py): the presets against physics, the
allocation and the per-actuator faults, the general integrator against the paper's, vehicle
files refused with their reasons, and a vehicle over the node graph (lock-step equal to `sim`, a
per-thruster fault set live).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import fsolve

from auv_ftc_ros.apps.analysis.bag_run import fault_timeline
from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.recording.bag import read_bag
from auv_ftc_ros.builders.scenario import Scenario, envelope_note, vehicle_record
from auv_msgs_py.hull import Hull
from auv_plant_sim.simulator import PlantSimulator, rk4_period
from auv_plant_sim.vehicle import (
    ActuatorFault,
    Hydrodynamics,
    Vehicle,
    VehicleModel,
    rk4_vehicle_period,
)
from auv_plant_sim.vehicle_file import VEHICLE_DIR, list_vehicles, load_vehicle
from conftest import (
    fresh_domain,
    installed_dist,
    long_sil_run,
    param_set,
    vehicle_cli,
    wait_recorded_past,
    wait_simulated,
)
from test_fault_time import assert_live_fault_measured

ROOT = Path(__file__).resolve().parents[1]
TS = 0.01


def _plant(name: str, state=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), faults=None) -> PlantSimulator:
    plant = PlantSimulator(Hull(), list(state), vehicle=load_vehicle(name))
    if faults is not None:
        plant.set_actuator_faults(faults)
    return plant


def _hold(plant: PlantSimulator, tau: tuple[float, float], seconds: float) -> None:
    for _ in range(round(seconds / TS)):
        plant.step(tau, TS)


def test_the_packaged_vehicles_load_and_are_checked():
    assert list_vehicles() == ["otter", "paper_mismatch", "remus100"]
    for name in list_vehicles():
        v = load_vehicle(name)
        assert v.name == name and v.actuators and not v.is_paper_model()


# long enough to settle to 1e-6: surge decays in M_11 / (d drag / du), 1-6 s for these hulls
SETTLE_S = {"otter": 30.0, "paper_mismatch": 30.0, "remus100": 150.0}


@pytest.mark.parametrize("name", ["otter", "paper_mismatch", "remus100"])
def test_top_speed_is_the_root_of_thrust_equals_drag(name):
    """Full thrust ahead, straight: the steady surge speed solves ``T_max = -X_u u - X_uu u^2``
    (a symmetric vehicle stays straight: its allocation is symmetric to the bit).
    """
    v = load_vehicle(name)
    plant = _plant(name)
    _hold(plant, (1e5, 0.0), SETTLE_S[name])
    thrust = sum(t.k_forward * t.n_max**2 for t in v.thrusters)
    a, b = -v.hydro.X_uu, -v.hydro.X_u  # a u^2 + b u = thrust
    u = (-b + math.sqrt(b * b + 4 * a * thrust)) / (2 * a) if a else thrust / b
    assert v.top_speed() == pytest.approx(u, rel=1e-12)  # what the envelope note says
    _, y, _, u_sim, v_sim, r_sim = plant.state
    assert u_sim == pytest.approx(u, rel=1e-6)
    assert v_sim == 0.0 and r_sim == 0.0 and y == 0.0
    if name == "otter":  # MSS otter.m: U_max about 3 m/s (its X_u is -24.4 g / U_max, 6 kn)
        assert 2.9 < u_sim < 3.2


def test_a_shaft_follows_its_lag_exactly():
    """A step of the shaft-speed set-point: after one time constant, 1 - 1/e of it (the lag is
    discretised exactly at dt), the thrust ``k n|n|`` then at (1 - 1/e)^2 of its final value.
    """
    v = load_vehicle("otter")
    model = VehicleModel([v], 0.001)
    model.allocate(200.0, 0.0, 0.0)  # 100 N per thruster: below their limits
    n_c = model.setpoint[0]
    t_n = v.thrusters[0].time_constant
    for k in range(round(t_n / 0.001)):
        model.advance(k * 0.001)
    assert model.state[0] == pytest.approx(n_c * (1.0 - math.exp(-1.0)), rel=1e-12)
    assert model.output[0] == pytest.approx(100.0 * (1.0 - math.exp(-1.0)) ** 2, rel=1e-9)
    assert n_c == pytest.approx(math.sqrt(100.0 / v.thrusters[0].k_forward), rel=1e-12)


def test_the_otters_turning_circle_is_the_steady_turn_of_its_equations():
    """Differential thrust held (port full ahead, starboard at rest): the radius of the circle
    the simulation settles on is ``U / r`` of the steady state of the hull's equations solved
    on their own (no published turning radius was found for this parameter set: the check is
    the integrator against the equations, docs/vehicles.md).
    """
    v = load_vehicle("otter")
    plant = _plant("otter")
    port = v.thrusters[0]
    t_port = port.k_forward * port.n_max**2
    tau = (t_port, -port.y * t_port)  # what the port thruster alone makes
    _hold(plant, tau, 120.0)
    u, vv, r = plant.state[3:]
    model = VehicleModel([v], 0.001)
    act = (t_port, 0.0, -port.y * t_port, 0.0, 0.0, 0.0)

    def rates(x):
        return model.accelerations(x[0], x[1], x[2], 0.0, 0.0, act, (0.0, 0.0, 0.0))

    steady = fsolve(rates, [u, vv, r], xtol=1e-13)
    radius = math.hypot(steady[0], steady[1]) / abs(steady[2])
    assert math.hypot(u, vv) / abs(r) == pytest.approx(radius, rel=1e-6)
    assert abs(plant.actuator_record()[5]) < 1e-9  # the starboard thruster made nothing


def test_the_allocation_keeps_the_direction_of_tau_and_says_so():
    v = load_vehicle("otter")
    model = VehicleModel([v], 0.001)
    model.allocate(100.0, 10.0, 0.0)
    assert model.scale == 1.0
    model.allocate(1000.0, 100.0, 0.0)  # beyond the thrusters
    assert 0.0 < model.scale < 1.0
    t = [p.k_forward * n * abs(n) for p, n in zip(v.thrusters, model.setpoint, strict=True)]
    made = (sum(t), sum(-p.y * f for p, f in zip(v.thrusters, t, strict=True)))
    assert made[1] / made[0] == pytest.approx(100.0 / 1000.0, rel=1e-9)  # the direction kept
    assert max(t) == pytest.approx(v.thrusters[0].k_forward * v.thrusters[0].n_max ** 2)


@pytest.mark.parametrize(
    "fault, check",
    [
        (ActuatorFault(mode="dead"), lambda out, healthy: out == 0.0),
        (
            ActuatorFault(mode="loe", loe=0.25),
            lambda out, healthy: out == pytest.approx(0.75 * healthy),
        ),
        (
            ActuatorFault(mode="bias", bias=7.0),
            lambda out, healthy: out == pytest.approx(healthy + 7.0),
        ),
    ],
)
def test_a_thruster_fault_acts_on_its_output(fault, check):
    healthy, faulty = _plant("otter"), _plant("otter", faults=[fault, ActuatorFault()])
    for p in (healthy, faulty):
        _hold(p, (150.0, 0.0), 0.05)
    assert check(faulty.actuator_record()[2], healthy.actuator_record()[2])
    assert faulty.actuator_record()[5] == healthy.actuator_record()[5]  # the other thruster


def test_a_stuck_thruster_keeps_its_state_where_it_was_or_at_its_value():
    held = _plant("otter", faults=[ActuatorFault(mode="stuck", start=0.5), ActuatorFault()])
    _hold(held, (150.0, 0.0), 0.5)
    at_start = held.actuator_record()[1]
    _hold(held, (-150.0, 0.0), 1.0)
    assert held.actuator_record()[1] == at_start and held.actuator_record()[4] < 0.0
    fixed = ActuatorFault(mode="stuck", stuck_hold=False, stuck_value=20.0)
    at = _plant("otter", faults=[fixed, ActuatorFault()])
    _hold(at, (150.0, 0.0), 0.2)
    assert at.actuator_record()[1] == 20.0


def test_a_rudder_has_no_authority_at_rest_and_some_at_speed():
    rest = _plant("remus100")
    _hold(rest, (0.0, 1.0), 1.0)
    assert rest.state[5] == 0.0  # no flow over the rudder: no yaw
    moving = _plant("remus100", state=(0, 0, 0, 1.5, 0, 0))
    _hold(moving, (3.0, 1.0), 1.0)
    assert moving.actuator_record()[5] != 0.0 and abs(moving.state[5]) > 0.01


def test_the_general_integrator_agrees_with_the_papers():
    """The paper's hull in Fossen's form with ideal actuators, through this module's RK4, follows
    the paper's own integrator to rounding over 20 s of changing input.
    """
    h = Hull()
    hydro = Hydrodynamics(
        mass=h.m11, inertia_z=h.m33, X_udot=0.0, Y_vdot=h.m11 - h.m22, N_rdot=0.0,
        X_u=-h.d11, Y_v=-h.d22, N_r=-h.d33,
    )  # fmt: skip
    model = VehicleModel([Vehicle("paper_form", hydro)], 0.001)
    a = b = [0.0, 0.0, 0.0, 0.5, 0.0, 0.0]
    zeros = [0.0] * 63
    scaled = [0.0] * 63
    rng = np.random.default_rng(1)
    for k in range(2000):
        tau = (float(rng.normal(100.0, 50.0)), float(rng.normal(0.0, 30.0)))
        a = rk4_period(a, tau[0], tau[1], scaled, None, 0.001, h)
        model.allocate(tau[0], tau[1], b[3])
        b = rk4_vehicle_period(b, model, zeros, None, k * TS, 10)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9), (a, b)


OTTER = yaml.safe_load((VEHICLE_DIR / "otter.yaml").read_text())


def _bad(**changes):
    data = json.loads(json.dumps(OTTER))
    for path, value in changes.items():
        node = data
        keys = path.split("__")
        for key in keys[:-1]:
            node = node[int(key)] if key.isdigit() else node[key]
        if value is None:
            del node[keys[-1]]
        else:
            node[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = value
    return data


BAD_FILES = [
    (_bad(hydor={}), r"unknown key 'hydor' \(did you mean hydro\?\)"),
    (_bad(hydro__X_udt=-5.0), r"hydro: unknown key 'X_udt' \(did you mean X_udot\?\)"),
    (_bad(thrusters__0__k_fwd=0.01), r"thrusters\[0\] \(port\): unknown key 'k_fwd'"),
    (_bad(hydro__mass="heavy"), r"hydro.mass must be a number"),
    (_bad(hydro__Y_rdot=2.0), r"M is not symmetric: hydro.Y_rdot = 2.0 but hydro.N_vdot = 0.0"),
    (_bad(hydro__x_g=3.0), r"M is not positive definite"),
    (_bad(hydro__Y_vdot=90.0), r"hydro.Y_vdot = 90.0 is positive"),
    (_bad(hydro__X_u=10.0), r"hydro.X_u = 10.0 is not dissipative"),
    (_bad(hydro__Y_r=-500.0), r"linear sway-yaw damping is not dissipative"),
    (_bad(thrusters__1__y=0.395), r"cannot make a yaw moment apart from the surge force"),
    (_bad(thrusters__0__k_reverse=-0.006), r"thrust map T = k n\|n\| is not monotone"),
    (_bad(thrusters__0__n_max=-1.0), r"n_max must be > 0"),
    (_bad(thrusters__1__name="port"), r"two actuators share a name"),
    (_bad(thrusters__0__time_constant=-0.1), r"time_constant must be >= 0"),
    (_bad(name=None), r"name must be an identifier"),
]


@pytest.mark.parametrize("data, reason", BAD_FILES, ids=[r for _, r in BAD_FILES])
def test_a_bad_vehicle_file_is_refused_with_its_reason(tmp_path, data, reason):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=reason):
        load_vehicle(str(path))


@pytest.mark.parametrize("command", ["sim", "sil"])
def test_the_cli_refuses_a_bad_vehicle_before_anything_runs(tmp_path, command):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_bad(hydro__Y_vdot=90.0)))
    out = tmp_path / "out"
    res = vehicle_cli(command, path, out)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and "hydro.Y_vdot = 90.0 is positive" in res.stderr
    assert not out.exists()  # nothing written, no process started


def test_scaled_coefficients_move_the_plant_and_the_paper_refuses_what_it_has_not():
    base = configure(Scenario.load("line"), duration=5.0, overrides=["plant.vehicle=otter"])
    heavy = base.with_overrides(["plant.vehicle.scale.added_mass=1.3"])
    a, b = run_offline(base).result.series, run_offline(heavy).result.series
    assert not np.array_equal(a["u"], b["u"])
    from auv_msgs_py.params import ScenarioError

    paper = configure(Scenario.load("paper"), overrides=["plant.vehicle.scale.lift=1.2"])
    with pytest.raises(ScenarioError, match=r"vehicle\.scale\.lift"):
        run_offline(paper)


def test_one_coefficient_is_a_parameter_recorded_with_the_run_and_checked():
    """``plant.vehicle.hydro.NAME`` and ``plant.actuator.NAME.COEFFICIENT`` (defaults the file's:
    the same run bit for bit), the values in ``vehicle.yaml``, an unphysical one refused.
    """
    base = configure(Scenario.load("line"), duration=3.0, overrides=["plant.vehicle=otter"])
    same = base.with_overrides(["plant.vehicle.hydro.X_u=-77.55"])
    slow = base.with_overrides(["plant.vehicle.hydro.X_u=-120.0", "plant.actuator.port.n_max=90.0"])
    a, b = run_offline(base).result.series, run_offline(same).result.series
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(a["u"], run_offline(slow).result.series["u"])
    record = yaml.safe_load(vehicle_record(slow) or "")
    assert record["hydro"]["X_u"] == -120.0 and record["thrusters"][0]["n_max"] == 90.0
    from auv_msgs_py.params import ScenarioError

    lopsided = base.with_overrides(["plant.vehicle.hydro.Y_rdot=2.0"])
    with pytest.raises(ScenarioError, match=r"M is not symmetric: hydro.Y_rdot = 2.0"):
        run_offline(lopsided)


def test_a_vehicle_over_the_graph_equals_sim_and_takes_a_thruster_fault_live(tmp_path):
    """``auv-ftc sil --vehicle FILE`` (a file of your own: the Otter renamed) in lock-step: its
    record equals ``auv-ftc sim``'s up to the live change; ``auv-ftc param set /plant
    actuator.port.fault.mode dead`` then acts from the next sample on, and the bag's fault
    timeline says when.
    """
    mine = tmp_path / "my_vehicle.yaml"
    shutil.copy(VEHICLE_DIR / "otter.yaml", mine)
    mine.write_text(mine.read_text().replace("name: otter", "name: my_vehicle"))
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    run = tmp_path / "run"
    args = ("--no-figures", "--scenario", "line", "--vehicle", str(mine))
    with long_sil_run(run, *args, env=env) as proc:
        wait_simulated(env, 2.0)
        param_set(env, "/plant", "actuator.port.fault.mode", "dead")
        # the dead thruster's samples in the recorder (which may lag) before the Ctrl-C
        wait_recorded_past(env, lambda v: v["act_port_output"] == 0.0, "auv/vehicle/actuators")
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err
    s = np.load(run / "timeseries.npz")
    out = s["act_port_output"]
    k = int(np.argmax(out == 0.0))
    assert 0 < k < len(out) - 1 and np.all(out[k:] == 0.0), "the fault never acted"
    assert np.all(s["act_starboard_output"][k:] != 0.0)
    offline = run_offline(
        configure(
            Scenario.load("line"), duration=float(s["t"][-1]) + TS,
            overrides=[f"plant.vehicle={mine}"],
        )
    ).result.series  # fmt: skip
    before = slice(0, k)
    for key in s:
        assert np.array_equal(s[key][before], offline[key][before]), key
    # the bag's fault timeline (what auv-ftc analyze writes as fault_timeline.json)
    timeline = fault_timeline(read_bag(run / "bag"), None)
    changed = [e for e in timeline if "actuator.port.fault.mode=dead" in e["what"]]
    assert changed and changed[0]["t"] <= float(s["t"][k]) + 1e-9, timeline
    # measured as a fault from sample k: the record at a stamp is the period it begins, the
    # first the plant integrated with the thruster dead (and announced as its onset)
    assert_live_fault_measured(run, float(s["t"][k]))


def test_a_vehicle_plug_in_is_found_by_name_and_checked_as_a_file_is(tmp_path, monkeypatch):
    """``auv_ftc.vehicles`` entry points: a mapping in the file's format by name, the CLI lists
    its actuators' parameters, a broken or unphysical one is refused with its reason.
    """
    otter = yaml.safe_load((VEHICLE_DIR / "otter.yaml").read_text())
    installed_dist(tmp_path, "my_boat", "my_boat", f"PLUGIN = {dict(otter, name='my_boat')!r}\n",
                   group="auv_ftc.vehicles")  # fmt: skip
    bad = dict(otter, name="bad_boat", hydro=dict(otter["hydro"], X_u=10.0))
    installed_dist(tmp_path, "bad_boat", "bad_boat", f"def PLUGIN():\n    return {bad!r}\n",
                   group="auv_ftc.vehicles")  # fmt: skip
    installed_dist(tmp_path, "gone_boat", "gone_boat", "import no_such_module\n",
                   group="auv_ftc.vehicles")  # fmt: skip
    monkeypatch.syspath_prepend(str(tmp_path))
    boat = load_vehicle("my_boat")
    assert boat.name == "my_boat" and boat.hydro == load_vehicle("otter").hydro
    with pytest.raises(ValueError, match=r"bad_boat .*hydro.X_u = 10.0 is not dissipative"):
        load_vehicle("bad_boat")
    with pytest.raises(ValueError, match=r"gone_boat .*fails to load: ModuleNotFoundError"):
        load_vehicle("gone_boat")
    with pytest.raises(ValueError, match=r"no plug-in \(bad_boat, gone_boat, my_boat\)"):
        load_vehicle("no_boat")
    res = subprocess.run(
        [sys.executable, "-m", "auv_ftc_ros.apps.cli", "params", "plant", "--vehicle", "my_boat"],
        capture_output=True, text=True, timeout=60,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path])),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "actuator.starboard.fault.loe" in res.stdout


def test_an_actuator_fault_is_the_runs_fault_time():
    """The metrics after the fault count from a thruster's fault as from the channel's."""
    s = configure(Scenario.load("otter"), duration=2.0, overrides=[
        "plant.actuator.port.fault.mode=loe", "plant.actuator.port.fault.start=1.0"])  # fmt: skip
    m = run_offline(s).metrics
    assert m["fault_time_s"] == 1.0 and m["max_error_post_fault_m"] is not None
    assert (
        run_offline(configure(Scenario.load("otter"), duration=2.0)).metrics["fault_time_s"] is None
    )


def test_a_reference_the_vehicle_cannot_follow_is_said_before_the_run():
    fast = configure(Scenario.load("paper"), overrides=["plant.vehicle=otter"])
    note = envelope_note(fast) or ""
    assert "6.28 m/s" in note and "top speed of 3.08 m/s" in note and "--scenario otter" in note
    assert envelope_note(Scenario.load("otter")) is None  # 1.5 m/s: it can
    assert envelope_note(Scenario.load("paper")) is None  # ideal actuators: no limit to say
