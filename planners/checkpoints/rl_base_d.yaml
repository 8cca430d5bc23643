planner: rl_base_d
seed: 0
checkpoint: rl_base_d.pt
train_config:
  planner: rl_base_d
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
  out_dir: /work/train_runs/rl_base_d
  export_dir: null
  eval_every_steps: 50000
  resume_every_steps: 5000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 450560
  wall_time_s: 3477.608
  eval:
  - num_timesteps: 50176
    wall_time_s: 397.732
    ii: 0.2425415836798627
    ii_discrete: 0.2425415836798627
  - num_timesteps: 100352
    wall_time_s: 804.697
    ii: 0.26680940750859117
    ii_discrete: 0.26680940750859117
  - num_timesteps: 150528
    wall_time_s: 1168.949
    ii: 0.259620876596432
    ii_discrete: 0.259620876596432
  - num_timesteps: 200704
    wall_time_s: 1661.762
    ii: 0.27158429346629603
    ii_discrete: 0.27158429346629603
  - num_timesteps: 250880
    wall_time_s: 2155.954
    ii: 0.2673138056630047
    ii_discrete: 0.2673138056630047
  - num_timesteps: 300032
    wall_time_s: 2561.486
    ii: 0.2751813496909861
    ii_discrete: 0.2751813496909861
  - num_timesteps: 350208
    wall_time_s: 2868.305
    ii: 0.2801115547100131
    ii_discrete: 0.2801115547100131
  - num_timesteps: 400384
    wall_time_s: 3180.964
    ii: 0.2804967777046517
    ii_discrete: 0.2804967777046517
  - num_timesteps: 450560
    wall_time_s: 3477.608
    ii: 0.273651799165048
    ii_discrete: 0.273651799165048
  selected:
    num_timesteps: 400384
    ii: 0.2804967777046517
    rule: highest held-out eval II
  steps_per_s: 129.6
code_version:
  ippbench: 0.1.0
  git:
    commit: 0c02fa9e412e36b43d6f38d2d3c3235e647ae953
    dirty: false
