# The reference rollout MCTS (the group's earlier code: depth 5, gamma 0.95, epsilon-greedy
# rollouts with epsilon 0.5, reward per second of flight, mean backup), as a named variant of
# our mcts. Why our defaults differ: planners/mcts.py's module docstring; the measured
# difference: docs/calibration_report.md (benchmarks/calibration.py).
defaults:
  - mcts
  - _self_

label: mcts-reference
params:
  depth: 5
  gamma: 0.95
  epsilon_rollout: 0.5
  objective: rate
  backup: mean
