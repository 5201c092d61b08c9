# The paper's scale with the mismatch a real hull has: the inertia of hfekrmandi/FIRM's
# NDI_Startup.m for the same family of vehicle (m = [215, 265, 80]: more surge and sway inertia
# than the paper's 200, 250), the paper's linear damping, FIRM's quadratic damping
# (100, 200, 100), and two stern thrusters with a 0.1 s lag in place of ideal generalized
# forces. The controller is still told the paper's hull (ControllerContext.nominal).
name: paper_mismatch
description: the paper's vehicle with quadratic damping, more inertia and two lagging thrusters
sources:
  - "hfekrmandi/FIRM Functions/NDI_Startup.m (inertia, quadratic damping)"
  - "Section IV of the paper (linear damping)"
munk: true
hydro:
  mass: 180.0
  inertia_z: 60.0
  X_udot: -35.0       # M_11 = 215
  Y_vdot: -85.0       # M_22 = 265
  N_rdot: -20.0       # M_33 = 80
  X_u: -70.0
  Y_v: -100.0
  N_r: -50.0
  X_uu: -100.0
  Y_vv: -200.0
  N_rr: -100.0
thrusters:
  # 400 N ahead, 300 N astern each; tau_r = 0.5 (T_starboard - T_port)
  - {name: port, x: -1.5, y: 0.5, k_forward: 0.04, k_reverse: 0.03, n_max: 100.0,
     n_min: -100.0, time_constant: 0.1}
  - {name: starboard, x: -1.5, y: -0.5, k_forward: 0.04, k_reverse: 0.03, n_max: 100.0,
     n_min: -100.0, time_constant: 0.1}
