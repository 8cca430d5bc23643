# @package _global_
# The recipe of the shipped planners/checkpoints/rl_base_d.pt: ippbench train recipe=rl_base_d
# (the values below replace train.yaml's; any key can still be overridden after it).
planner: rl_base_d
# Method (the same for rl_ours, rl_base_c and rl_base_d; only the planner, and with it the
# formulation and the training missions, differs): DAgger of MCTS under the planner's own
# formulation (8 iterations x 150 training missions), then PPO fine-tuning with the
# formulation's rewards from the imitation policy (value head warmed up first).
# Selection: the policy of the held-out evaluation (training-distribution missions from
# seed 10_000 + seed, never the benchmark seeds) with the highest II (keep_best), over
# both stages.
imitation_teacher: mcts
imitation_iterations: 8
imitation_episodes: 150
imitation_epochs: 8
total_timesteps: 100000
learning_rate: 0.0001
ent_coef: 0.001
value_warmup_steps: 20000
eval_every_steps: 25000
activation: relu
keep_best: true
n_eval_missions: 24
seed: 0
export_dir: null
