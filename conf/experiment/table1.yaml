# Table I of the paper: every planner on the simulated missions (continuous and discrete,
# Static and Varying mission hyperparameters). As in the paper, the online search planners
# (and coverage, which ignores the belief) use the map-specific formulation (prev-C / prev-D),
# the learned RL-Ours the unified one, and RL-Base-C/D their own feature type. The residual
# variant (RL-Ours-Residual: greedy's one-step scores in its input) is its own row.
#   ippbench reproduce table1 [--quick]
title: "Table I: planners on simulated missions"
tables: [table1]
# A sweep launches its jobs in this order on every core, so the slowest planners come first
# and the quick ones fill the cores at the end (the order changes no result or table row)
runs:
  - planner: cmaes,mcts,greedy,coverage
    formulation: prev
    mission: continuous,discrete
    protocol: static,varying
  - planner: rl_ours,rl_ours_residual
    formulation: ours
    mission: continuous,discrete
    protocol: static,varying
  - planner: rl_base_c
    formulation: prev
    mission: continuous
    protocol: static,varying
  - planner: rl_base_d
    formulation: prev
    mission: discrete
    protocol: static,varying
# the paper's protocol: 3 root seeds x 100 missions per cell (seeds 3-5: the evaluation
# seeds, used for nothing else)
full: {seeds: [3, 4, 5], n_missions: 100}
quick: {seeds: [3], n_missions: 2}
