# REMUS 100 (Hydroid): Prestero's derivative set (MIT/WHOI thesis, 2001, Appendix C), as
# corrected in docs/vehicles.md: Y_v|v| -131 (the table prints -1310, ten times its own
# Z_w|w| of an axisymmetric hull) and N_r|r| -9.4 (the table prints -94; a strip integral over
# the 1.33 m hull gives about -10). Origin at the centre of buoyancy, x_g = 0. The added-mass
# cross terms (X_vr, Y_ura, N_uva, N_ura) are C_A of this M (checked), so only the lift and
# cross-flow parts are given here. Prestero has no linear damping; sway and yaw get MSS's
# (remus100.m: D_22 = M_22 / 20 s, D_66 = M_66 / 1 s) so that they decay at rest.
name: remus100
description: torpedo AUV, one propeller and a rudder (Prestero 2001, corrected)
sources:
  - "T. Prestero, Verification of a six-degree of freedom simulation model for the REMUS AUV, MIT/WHOI thesis, 2001"
  - "cybergalactic/MSS CRAFT/AUV/models/remus100.m (linear terms, rudder limit)"
  - "cybergalactic/PythonVehicleSimulator vehicles/remus100.py (propeller lag 1 s, after PVS#17)"
munk: true
hydro:
  mass: 30.48
  inertia_z: 3.45
  X_udot: -0.93
  Y_vdot: -35.5
  Y_rdot: 1.93
  N_vdot: 1.93
  N_rdot: -4.88
  Y_v: -3.30          # MSS, M_22 / 20 s
  N_r: -8.33          # MSS, M_66 / 1 s
  X_uu: -1.62
  Y_vv: -131.0        # corrected from -1310
  Y_rr: 0.632
  N_vv: -3.18
  N_rr: -9.4          # corrected from -94
  Y_uv: -28.6         # body and fin lift
  Y_ur: 6.15          # fin lift (Prestero's total 5.22 less C_A's -0.93)
  N_uv: 10.6          # body lift 4.47 and fin lift 6.15 (Prestero's total -24.0 less the Munk -34.6)
  N_ur: -3.93         # fin lift (Prestero's total -2.00 less C_A's +1.93)
thrusters:
  # T = 1.5698e-4 n|n|, n in rad/s, 1525 rpm at most (3.9 N: 1.55 m/s against X_u|u|);
  # no reverse thrust is published, so none is modelled
  - {name: propeller, x: -0.7, y: 0.0, k_forward: 1.5698e-4, k_reverse: 1.5698e-4,
     n_max: 159.7, n_min: 0.0, time_constant: 1.0}
fins:
  # Y = Y_uudr u^2 delta, N = N_uudr u^2 delta; |delta| <= 15 deg (PVS), lag 0.1 s
  - {name: rudder, lift_y: 9.64, lift_n: -6.15, angle_max: 0.2618, time_constant: 0.1}
