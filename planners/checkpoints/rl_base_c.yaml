planner: rl_base_c
seed: 0
checkpoint: rl_base_c.pt
train_config:
  planner: rl_base_c
  total_timesteps: 450000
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
  egocentric: false
  reward_scale: null
  reward_objective: step
  discrete_reward_weight: null
  cnn_channels:
  - 16
  - 32
  - 32
  cnn_features: 256
  vector_features: 64
  head_units:
  - 64
  activation: relu
  warmstart_steps: 0
  warmstart_teacher: greedy
  warmstart_epochs: 10
  beta: 1.0
  undecided_margin: 0.05
  normalise: step
  seed: 0
  out_dir: /work/train_runs/rl_base_c
  export_dir: null
  eval_every_steps: 50000
  resume_every_steps: 5000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: true
  torch_threads: 1
training:
  num_timesteps: 450560
  wall_time_s: 2410.958
  eval:
  - num_timesteps: 50176
    wall_time_s: 227.719
    ii: 0.28044273615625825
    ii_continuous: 0.28044273615625825
    n_unscored: 0
  - num_timesteps: 100352
    wall_time_s: 477.201
    ii: 0.3374851465229614
    ii_continuous: 0.3374851465229614
    n_unscored: 0
  - num_timesteps: 150528
    wall_time_s: 697.953
    ii: 0.3430803995982788
    ii_continuous: 0.3430803995982788
    n_unscored: 0
  - num_timesteps: 200704
    wall_time_s: 928.845
    ii: 0.333162191144646
    ii_continuous: 0.333162191144646
    n_unscored: 0
  - num_timesteps: 250880
    wall_time_s: 1314.742
    ii: 0.34656056157804693
    ii_continuous: 0.34656056157804693
    n_unscored: 0
  - num_timesteps: 300032
    wall_time_s: 1664.511
    ii: 0.36861924811391145
    ii_continuous: 0.36861924811391145
    n_unscored: 0
  - num_timesteps: 350208
    wall_time_s: 1965.39
    ii: 0.3865089897361451
    ii_continuous: 0.3865089897361451
    n_unscored: 0
  - num_timesteps: 400384
    wall_time_s: 2198.407
    ii: 0.37665848831624443
    ii_continuous: 0.37665848831624443
    n_unscored: 0
  - num_timesteps: 450560
    wall_time_s: 2410.958
    ii: 0.38440090535488247
    ii_continuous: 0.38440090535488247
    n_unscored: 0
  selected:
    num_timesteps: 350208
    ii: 0.3865089897361451
    rule: highest held-out eval II
  steps_per_s: 186.9
code_version:
  ippbench: 0.1.0
  git:
    commit: null
    dirty: null
