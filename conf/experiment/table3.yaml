# Table III of the paper: the online planners under the map-specific formulation (prev-C /
# prev-D), the unified one as printed (eq. 6 divided by H_t) and the unified one normalised
# by the prior's uncertainty H_0 (the paper's reward-scaling paragraph), on Varying missions.
#   ippbench reproduce table3 [--quick]
title: "Table III: the unified formulation inside online planners"
tables: [table3]
runs:
  - planner: greedy,mcts,cmaes
    formulation: prev,ours
    mission: continuous,discrete
    protocol: varying
  - planner: greedy,mcts,cmaes
    formulation: ours
    formulation.normalise: prior
    mission: continuous,discrete
    protocol: varying
full: {seeds: [3, 4, 5], n_missions: 100}
quick: {seeds: [3], n_missions: 2}
