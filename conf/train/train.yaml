# ippbench train: PPO training of a learned planner (schema: ippbench.planners.ppo.train.TrainConfig).
#   ippbench train planner=rl_base_d total_timesteps=300000 export_dir=planners/checkpoints
# The planner fixes the formulation and the training missions (rl_ours: ours, continuous +
# discrete, varying; rl_base_c / rl_base_d: prev, continuous / discrete, static).
# Per-policy recipes (conf/train/recipe/): `ippbench train recipe=rl_ours` reproduces the
# shipped planners/checkpoints/rl_ours.pt (the recipe's values replace these defaults).
defaults:
  - train_schema
  - _self_
  - recipe: null
  - override hydra/help: ippbench_train  # ippbench train --help (ippbench.shell)
  - override hydra/hydra_logging: ippbench  # Hydra's own lines, on stderr too
  - override hydra/job_logging: ippbench  # library messages on stderr (ippbench.shell)

planner: rl_ours
total_timesteps: 200000
n_envs: 8
n_steps: 128
batch_size: 256
n_epochs: 4
learning_rate: 0.0003
gamma: 0.99
gae_lambda: 0.95
ent_coef: 0.01
clip_range: 0.2
vf_coef: 0.5
max_grad_norm: 0.5
obs_size: 16
pose_channel: true
teacher_scores: false   # true: residual policy over greedy's one-step scores (network.py)
reward_scale: null      # null: 10 / n_cells
discrete_reward_weight: null  # null: 8 for rl_ours (mixed feature types), else 1
cnn_channels: [16, 32, 32]
cnn_features: 256
vector_features: 64
head_units: [64]
activation: relu        # relu | tanh (tanh heads saturate on the IMPALA features; see TrainConfig)
beta: 1.0               # prev-C confidence factor (rl_base_c)
undecided_margin: 0.05  # prev-D undecided band (rl_base_d)
normalise: step         # ours: eq. 6 as printed (step) | prior-normalised (prior); rl_ours
seed: 0
out_dir: results/train/${planner}-seed${seed}   # git-ignored
export_dir: null        # null: the policy goes to out_dir
eval_every_steps: 20000
resume_every_steps: 5000 # also save resume.zip this often between evaluations (0: never)
n_eval_missions: 8
keep_best: false         # export the held-out-eval-best policy instead of the last
resume: false
progress: true
torch_threads: 1        # 2 only on an otherwise idle machine (see TrainConfig)
# imitation stage before PPO (DAgger of a search planner; planners/ppo/imitation.py)
imitation_teacher: null # null: PPO from scratch | mcts | greedy (under the planner's formulation)
imitation_iterations: 4 # iteration i flies the teacher's move with probability 0.5^i
imitation_episodes: 100 # training missions per iteration
imitation_epochs: 8     # passes over all rows collected so far, after each iteration
imitation_batch_size: 256
imitation_learning_rate: 0.001
imitation_workers: 2    # processes collecting episodes (the policy does not depend on it)
value_warmup_steps: 0   # first PPO steps that train only the value head (actor frozen)

hydra:
  run:
    dir: ${out_dir}
  output_subdir: null
  job:
    chdir: false
