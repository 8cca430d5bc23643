# Table III of the paper: the online planners under the map-specific formulation (prev-C /
# prev-D), the unified one as printed (eq. 6 divided by H_t) and the unified one normalised
# by the prior's uncertainty H_0 (the paper's reward-scaling paragraph), on Varying missions.
#   ippbench reproduce table3 [--quick]
title: "Table III: the unified formulation inside online planners"
tables: [table3]
# slowest planners first, so the quick ones fill the cores at the end of each sweep
runs:
  - planner: cmaes,mcts,greedy
    formulation: prev,ours
    mission: continuous,discrete
    protocol: varying
  - planner: cmaes,mcts,greedy
    formulation: ours
    formulation.normalise: prior
    mission: continuous,discrete
    protocol: varying
full: {seeds: [3, 4, 5], n_missions: 100}
quick: {seeds: [3], n_missions: 2}
