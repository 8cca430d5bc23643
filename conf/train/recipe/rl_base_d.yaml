# @package _global_
# The recipe of the shipped planners/checkpoints/rl_base_d.pt: ippbench train recipe=rl_base_d
# (the values below replace train.yaml's; any key can still be overridden after it).
# Selection: the policy of the held-out evaluation (training-distribution missions from
# seed 10_000 + seed, never the benchmark seeds) with the highest II (keep_best).
planner: rl_base_d
total_timesteps: 450000
activation: relu
keep_best: true
n_eval_missions: 24
eval_every_steps: 50000
seed: 0
export_dir: null
