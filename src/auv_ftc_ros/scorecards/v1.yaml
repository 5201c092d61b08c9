# The scorecard battery v1 (docs/scorecard.md): every condition the testbed makes, each a
# campaign of fixed draws (its own seed) run for every law judged, each judged against the
# envelope stated here. A battery version never changes once published: a change of any cell,
# seed or threshold is a new version (v2), so two papers citing "auv-ftc scorecard v1" compare.
# The envelopes were written before v1's full tier was first run for any law, from the reasons
# given beside them; one bound was dropped after the first quick look (a peak-surge bound on the
# paper hull: docs/scorecard.md says why) and none was moved to fit a result. The seeds were
# never run before v1's first report.
battery: v1
description: >-
  The paper's scenario and random starts, saturation, each generalized fault kind, an impaired
  link, an ocean current, three vehicles, a model mismatch, a thruster fault and two navigation
  grades.
# every cell unless it says otherwise
envelope:
  converged_pct: {min: 90.0}   # 9 runs in 10 inside the cell's tolerance over its whole window
# --quick: a first look, never the verdict (fewer starts and shorter runs; docs/scorecard.md)
quick:
  runs: 8

# starts around the paper's circle (as campaigns/paper_starts.yaml): the scored point 1-50 m
# from eta_d(0), any bearing, any heading, at rest
_far_starts: &far_starts
  distance: {loguniform: [1.0, 50.0]}
  bearing: {uniform: [0.0, 6.283185307179586]}
  heading: {uniform: [-3.141592653589793, 3.141592653589793]}
# near the path, heading within 45 deg of it: on the path when a fault comes at 40 s
_near_starts: &near_starts
  distance: {loguniform: [1.0, 10.0]}
  bearing: {uniform: [0.0, 6.283185307179586]}
  heading: {uniform: [-0.7853981633974483, 0.7853981633974483]}
# the faults of the packaged paper scenario moved after the runs: a cell states its own
_no_fault: &no_fault [actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false]
# the paper hull's cells: 80 s, judged over the last 20 s, 0.2 m (the paper's accuracy)
_paper_80: &paper_80
  scenario: paper
  duration: 80.0
  runs: 64
  converge_tol: 0.2
  converge_window: [60.0, 80.0]
# half the run to settle for good. Peaks and chatter are reported, not bounded: the paper hull
# has ideal actuators and no stated limit (the saturation and vehicle cells bound the actuators)
_paper_envelope: &paper_envelope
  settle_s_p95: {max: 40.0}
_paper_quick: &paper_quick
  duration: 40.0
  converge_window: [30.0, 40.0]
# a generalized fault (eq. (10)) on the paper hull at 40 s, after the vehicle reached the path:
# back within 0.2 m over 60-80 s, never more than 1 m (five tolerances) off after it
_fault_envelope: &fault_envelope
  post_fault_error_m_p95: {max: 1.0}
_fault_quick: &fault_quick
  duration: 40.0
  converge_window: [30.0, 40.0]
  set: [actuator_channel.fault.u.start=20.0, actuator_channel.fault.r.start=20.0]

cells:
  - name: paper
    why: "The paper's own case (Section IV): its start, its faults at 40 s, its 200 s."
    spec: {scenario: paper, duration: 200.0, runs: 1, seed: 2026122301, converge_tol: 0.2,
           converge_window: [180.0, 200.0]}
    envelope: {settle_s_p95: {max: 100.0}, post_fault_error_m_p95: {max: 1.0}}
    quick: {duration: 80.0, converge_window: [60.0, 80.0]}

  - name: random_starts
    why: "Convergence from anywhere within 50 m, any heading (the fixed-time claim of Theorem 1)."
    spec: {<<: *paper_80, seed: 2026122302, set: *no_fault, vary: {start_offset: *far_starts}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: saturation
    why: "The same starts with actuators bounded at 2000 N and 1500 N m (paper_saturated)."
    spec: {<<: *paper_80, scenario: paper_saturated, seed: 2026122303, set: *no_fault,
           vary: {start_offset: *far_starts}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: fault_loe
    why: "Loss of effectiveness, half of both actuators from 40 s (gamma = 0.5 in eq. (10))."
    spec:
      <<: *paper_80
      seed: 2026122304
      set: [actuator_channel.fault.u.loe=0.5, actuator_channel.fault.u.bias=0.0,
            actuator_channel.fault.r.loe=0.5, actuator_channel.fault.r.bias=0.0]
      vary: {start_offset: *near_starts}
    envelope: *fault_envelope
    quick: *fault_quick

  - name: fault_bias
    why: "Bias faults from 40 s, 100 N on surge and 50 N m on yaw (chi in eq. (10))."
    spec:
      <<: *paper_80
      seed: 2026122305
      set: [actuator_channel.fault.u.loe=1.0, actuator_channel.fault.u.bias=100.0,
            actuator_channel.fault.r.loe=1.0, actuator_channel.fault.r.bias=50.0]
      vary: {start_offset: *near_starts}
    envelope: *fault_envelope
    quick: *fault_quick

  - name: fault_lock
    why: "The surge actuator locked in place at 40 s at the value it had (Remark 2); yaw healthy."
    spec:
      <<: *paper_80
      seed: 2026122306
      set: [actuator_channel.fault.u.lock=true, actuator_channel.fault.u.loe=1.0,
            actuator_channel.fault.u.bias=0.0, actuator_channel.fault.r.enabled=false]
      vary: {start_offset: *near_starts}
    envelope: *fault_envelope
    quick: *fault_quick

  - name: fault_intermittent
    why: "Both actuators at 30 % effectiveness half of every 10 s from 40 s (intermittent)."
    spec:
      <<: *paper_80
      seed: 2026122307
      set: [actuator_channel.fault.u.loe=0.3, actuator_channel.fault.u.bias=0.0,
            actuator_channel.fault.u.profile=intermittent, actuator_channel.fault.r.loe=0.3,
            actuator_channel.fault.r.bias=0.0, actuator_channel.fault.r.profile=intermittent]
      vary: {start_offset: *near_starts}
    envelope: *fault_envelope
    quick: *fault_quick

  - name: fault_ramp
    why: "Both actuators losing effectiveness to 30 % over 10 s from 40 s (a ramp)."
    spec:
      <<: *paper_80
      seed: 2026122308
      set: [actuator_channel.fault.u.loe=0.3, actuator_channel.fault.u.bias=0.0,
            actuator_channel.fault.u.profile=ramp, actuator_channel.fault.u.ramp_duration=10.0,
            actuator_channel.fault.r.loe=0.3, actuator_channel.fault.r.bias=0.0,
            actuator_channel.fault.r.profile=ramp, actuator_channel.fault.r.ramp_duration=10.0]
      vary: {start_offset: *near_starts}
    envelope: *fault_envelope
    quick: *fault_quick

  - name: link_loss
    why: "20 % of the commands lost on the controller-to-actuator link, the last one held."
    spec: {<<: *paper_80, seed: 2026122309, set: [actuator_channel.link.loss=0.2,
                 actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false],
           vary: {start_offset: *near_starts, actuator_channel.link.seed: {integers: [1, 1000000]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: link_delay_jitter
    why: "50 ms of delay and up to 50 ms of jitter on the link (5 to 10 control periods)."
    spec: {<<: *paper_80, seed: 2026122310,
           set: [actuator_channel.link.delay=0.05, actuator_channel.link.jitter=0.05,
                 actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false],
           vary: {start_offset: *near_starts, actuator_channel.link.seed: {integers: [1, 1000000]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: link_burst
    why: "Burst loss (Gilbert-Elliott, bursts of 3.3 commands on average, 3 % of the time)."
    spec: {<<: *paper_80, seed: 2026122311, set: [actuator_channel.link.burst.enabled=true,
                 actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false],
           vary: {start_offset: *near_starts, actuator_channel.link.seed: {integers: [1, 1000000]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: current
    why: "A 0.5 m/s ocean current with Gauss-Markov gusts instead of the paper's disturbance."
    spec: {<<: *paper_80, seed: 2026122312, set: [plant.disturbance.type=current,
                 actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false],
           vary: {start_offset: *near_starts, plant.disturbance.current.seed: {integers: [1, 1000000]},
                  plant.disturbance.current.direction: {uniform: [0.0, 6.283185307179586]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: model_mismatch
    why: "The paper hull's inertia and damping each off by up to 30 %, the laws told the nominal."
    spec: {<<: *paper_80, seed: 2026122313, set: *no_fault,
           vary: {start_offset: *near_starts,
                  plant.vehicle.scale.inertia: {uniform: [0.7, 1.3]},
                  plant.vehicle.scale.damping: {uniform: [0.7, 1.3]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: nav_grade
    why: "A navigation-grade INS/DVL between the vehicle and the law (docs/navigation.md)."
    spec: {<<: *paper_80, seed: 2026122314, converge_tol: 1.0, set: [plant.navigation.preset=nav_grade,
                 actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false],
           vary: {start_offset: *near_starts, plant.navigation.seed: {integers: [0, 1000000]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  - name: low_cost_nav
    why: "A low-cost MEMS heading and a USBL fix at 1 Hz (docs/navigation.md); 3 m = 3 sigma of it."
    spec: {<<: *paper_80, seed: 2026122315, converge_tol: 3.0, set: [plant.navigation.preset=low_cost,
                 actuator_channel.fault.u.enabled=false, actuator_channel.fault.r.enabled=false],
           vary: {start_offset: *near_starts, plant.navigation.seed: {integers: [0, 1000000]}}}
    envelope: *paper_envelope
    quick: *paper_quick

  # the vehicles: 0.5 m (as docs/vehicles.md's campaigns), two thirds of the run to settle for
  # good (they are slower than the paper hull: 1-3 m/s against its 6.3 m/s), starts within 20 m
  - name: otter
    why: "The Otter USV's hull and two thrusters (differential thrust, shaft lag; docs/vehicles.md)."
    spec: {scenario: otter, duration: 150.0, runs: 32, seed: 2026122316, converge_tol: 0.5,
           converge_window: [110.0, 150.0], vary: {start_offset: {<<: *far_starts,
           distance: {loguniform: [1.0, 20.0]}}}}
    envelope: {settle_s_p95: {max: 100.0}}
    quick: {duration: 80.0, converge_window: [60.0, 80.0]}

  - name: otter_thruster_fault
    why: "The Otter with its port thruster at half effectiveness from 75 s (a per-actuator fault)."
    spec: {scenario: otter, duration: 150.0, runs: 32, seed: 2026122317, converge_tol: 0.5,
           converge_window: [110.0, 150.0],
           set: [plant.actuator.port.fault.mode=loe, plant.actuator.port.fault.start=75.0],
           vary: {start_offset: *near_starts}}
    envelope: {post_fault_error_m_p95: {max: 2.5}}
    quick: {duration: 80.0, converge_window: [60.0, 80.0], set: [plant.actuator.port.fault.start=40.0]}

  - name: remus100
    why: "The REMUS 100 (propeller and rudder: yaw authority only under way), started at 0.8-1.2 m/s."
    spec: {scenario: remus100, duration: 200.0, runs: 32, seed: 2026122318, converge_tol: 0.5,
           converge_window: [150.0, 200.0], vary: {start_offset: {<<: *far_starts,
           distance: {loguniform: [1.0, 20.0]}, speed: {uniform: [0.8, 1.2]}}}}
    envelope: {settle_s_p95: {max: 130.0}}
    quick: {duration: 80.0, converge_window: [60.0, 80.0]}

  - name: paper_mismatch
    why: "A real hull (added mass, quadratic damping, lift) behind the paper's nominal model."
    spec: {scenario: paper_mismatch, duration: 150.0, runs: 32, seed: 2026122319,
           converge_tol: 0.5, converge_window: [110.0, 150.0],
           vary: {start_offset: {<<: *far_starts, distance: {loguniform: [1.0, 20.0]}}}}
    envelope: {settle_s_p95: {max: 100.0}}
    quick: {duration: 80.0, converge_window: [60.0, 80.0]}
