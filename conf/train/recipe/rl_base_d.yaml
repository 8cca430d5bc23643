# @package _global_
# The recipe of the shipped planners/checkpoints/rl_base_d.pt: ippbench train recipe=rl_base_d
# (the values below replace train.yaml's; any key can still be overridden after it).
planner: rl_base_d
# Method (the same for rl_ours, rl_base_c and rl_base_d; only the planner, and with it the
# formulation and the training missions, differs): DAgger of MCTS under the planner's own
# formulation (8 iterations x 150 training missions), then PPO fine-tuning with the
# formulation's rewards from the imitation policy: 25.6k env steps, the first 20k training
# only the value head (the shipped trainings ran on to 100k; they were stopped after the
# 25.6k evaluation, and rl_ours and rl_base_d after one more at 50k, to free the machine
# for the benchmark, and resumed with total_timesteps=25600 to select and export).
# Selection: the policy of the held-out evaluation (training-distribution missions from
# seed 10_000 + seed, never the benchmark seeds) with the highest II (keep_best), over
# both stages.
imitation_teacher: mcts
imitation_iterations: 8
imitation_episodes: 150
imitation_epochs: 8
total_timesteps: 25600
learning_rate: 0.0001
ent_coef: 0.001
value_warmup_steps: 20000
eval_every_steps: 25000
activation: relu
keep_best: true
n_eval_missions: 24
seed: 0
export_dir: null
