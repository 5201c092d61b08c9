# Open-loop turning circle (manoeuvring test): constant tau_u, tau_r, no quantizer, no dead zone.
/**:
  ros__parameters:
    scenario: {name: turning_circle, duration: 120.0, control_period: 0.01}

plant:
  ros__parameters:
    initial_state: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    disturbance: {type: none}

actuator_channel:
  ros__parameters:
    quantizer: {type: none}
    dead_zone: {a_right: [1.0, 1.0], a_left: [1.0, 1.0], b_right: [0.0, 0.0], b_left: [0.0, 0.0]}

controller:
  ros__parameters:
    type: open_loop
    open_loop: {tau_u: 400.0, tau_r: 5.0}
