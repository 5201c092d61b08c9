# The Otter USV (Maritime Robotics) as Fossen models it: MSS CRAFT/USV/models/otter.m and
# PythonVehicleSimulator vehicles/otter.py, with the 25 kg payload. The 3-DOF rows and columns
# (u, v, r) of its 6-DOF M: M = [[85.28, 0, 0], [0, 162.5, 12.25], [0, 12.25, 40.05]].
# MSS's frame is FRD; in this plant's FLU frame the coefficients are the same (a rotation by pi
# about x flips y and z, and every sway-yaw product keeps its sign) and the port thruster is at
# y = +0.395. docs/vehicles.md has the arithmetic and its checks.
name: otter
description: twin-thruster USV, differential thrust (MSS otter.m with payload)
sources:
  - "cybergalactic/MSS CRAFT/USV/models/otter.m (2026-07 snapshot 736a3d1)"
  - "cybergalactic/PythonVehicleSimulator vehicles/otter.py (snapshot c717e07)"
munk: true
hydro:
  mass: 80.0          # 55 kg hull + 25 kg payload
  x_g: 0.153          # (55 * 0.2 + 25 * 0.05) / 80: M_23 = m x_g = 12.25
  inertia_z: 14.83    # M_33 = 2.7 I_z = 40.05 with N_rdot = -1.7 I_z (otter.m:153-158)
  X_udot: -5.28       # -2.7 rho V^(5/3) / L^2
  Y_vdot: -82.5       # -1.5 m (hull only)
  N_rdot: -25.22      # -1.7 I_z
  X_u: -77.55         # -24.4 g / U_max, U_max = 6 kn
  Y_v: -162.5         # -M22 / (1 s)
  N_r: -40.05         # -M33 / (1 s)
  N_rr: -400.5        # N = N_r (1 + 10 |r|) r
thrusters:
  - {name: port, x: -1.0, y: 0.395, k_forward: 0.01108, k_reverse: 0.006445,
     n_max: 103.9, n_min: -101.7, time_constant: 0.1}
  - {name: starboard, x: -1.0, y: -0.395, k_forward: 0.01108, k_reverse: 0.006445,
     n_max: 103.9, n_min: -101.7, time_constant: 0.1}
