# @package _global_
# The recipe of the shipped planners/checkpoints/rl_ours_residual.pt (trained, as rl_ours, at
# 3aa9f5f): ippbench train recipe=rl_ours_residual. A named variant, not the paper's method
# (the values below replace train.yaml's; any key can still be overridden after it).
# Selection: the policy of the held-out evaluation (training-distribution missions from
# seed 10_000 + seed, never the benchmark seeds) with the highest II (keep_best).
planner: rl_ours_residual
total_timesteps: 600000
activation: tanh
# the paper's reward scaling: eq. 6 divided by the prior's uncertainty H_0, not by H_t
# (chosen over normalise=step on held-out missions, never the benchmark seeds: README,
# "Learned planners"); the policy's observation does not depend on it
normalise: prior
# a residual policy over the greedy teacher (chosen over the plain policy on 100 held-out
# Varying missions per feature, root seed 10002: docs/training.md)
teacher_scores: true
keep_best: true
n_eval_missions: 24
eval_every_steps: 50000
seed: 0
export_dir: null
