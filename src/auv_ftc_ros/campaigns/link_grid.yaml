# Where the link breaks the loop (docs/link.md): the paper scenario (its faults at 40 s) through
# a link with Bernoulli loss 0-50 % and fixed delay 0-200 ms, eight link seeds per cell; converged
# = within 0.2 m over 60-80 s. Run with --compare baseline,los_pid.
scenario: paper
controller: fxtnn
variant: practical
duration: 80.0
seed: 20261217
converge_tol: 0.2
converge_window: [60.0, 80.0]
vary:
  actuator_channel.link.loss: {grid: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]}
  actuator_channel.link.delay: {grid: [0.0, 0.01, 0.02, 0.03, 0.05, 0.1, 0.2]}
  actuator_channel.link.seed: {grid: [1, 2, 3, 4, 5, 6, 7, 8]}
