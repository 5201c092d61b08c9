# A battery of two short cells for the tests (test/test_scorecard.py): the machinery of v1 at a
# few seconds a run. The tolerance is wide on purpose: the tests judge the scorecard, not a law.
battery: mini
description: Two short cells for the tests.
envelope:
  converged_pct: {min: 50.0}
quick:
  runs: 2
cells:
  - name: near
    why: "Starts 1-2 m from the reference."
    spec: {scenario: paper, duration: 6.0, runs: 16, seed: 11, converge_tol: 50.0,
           converge_window: [4.0, 6.0], set: [actuator_channel.fault.u.start=3.0],
           vary: {start_offset: {distance: {uniform: [1.0, 2.0]}}}}
    envelope: {settle_s_p95: {max: 5.0}}
    quick: {duration: 4.0, converge_window: [2.0, 4.0]}
  - name: far
    why: "Starts 30-40 m from the reference."
    spec: {scenario: paper, duration: 6.0, runs: 16, seed: 12, converge_tol: 50.0,
           converge_window: [4.0, 6.0], vary: {start_offset: {distance: {uniform: [30.0, 40.0]}}}}
    envelope: {post_fault_error_m_p95: null}
