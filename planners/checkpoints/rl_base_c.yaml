planner: rl_base_c
seed: 0
checkpoint: rl_base_c.pt
train_config:
  planner: rl_base_c
  total_timesteps: 260000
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
  reward_scale: null
  cnn_channels:
  - 16
  - 32
  - 32
  cnn_features: 256
  vector_features: 64
  head_units:
  - 64
  activation: tanh
  beta: 1.0
  undecided_margin: 0.05
  seed: 0
  out_dir: results/train/rl_base_c-seed0
  export_dir: planners/checkpoints
  eval_every_steps: 25000
  n_eval_missions: 10
  resume: false
  progress: true
  torch_threads: 1
training:
  num_timesteps: 260096
  wall_time_s: 1037.663215305
  eval:
  - num_timesteps: 25600
    wall_time_s: 87.156
    ii: 0.1358867856282742
    ii_continuous: 0.1358867856282742
  - num_timesteps: 50176
    wall_time_s: 183.083
    ii: 0.1652599651813867
    ii_continuous: 0.1652599651813867
  - num_timesteps: 75776
    wall_time_s: 288.311
    ii: 0.17319627831071185
    ii_continuous: 0.17319627831071185
  - num_timesteps: 100352
    wall_time_s: 397.78
    ii: 0.17724221238247911
    ii_continuous: 0.17724221238247911
  - num_timesteps: 125952
    wall_time_s: 511.252
    ii: 0.17919098315649423
    ii_continuous: 0.17919098315649423
  - num_timesteps: 150528
    wall_time_s: 607.199
    ii: 0.18361941047545502
    ii_continuous: 0.18361941047545502
  - num_timesteps: 175104
    wall_time_s: 696.678
    ii: 0.17925560236782462
    ii_continuous: 0.17925560236782462
  - num_timesteps: 200704
    wall_time_s: 782.17
    ii: 0.1841717788560952
    ii_continuous: 0.1841717788560952
  - num_timesteps: 225280
    wall_time_s: 888.613
    ii: 0.18753864618980645
    ii_continuous: 0.18753864618980645
  - num_timesteps: 250880
    wall_time_s: 998.323
    ii: 0.17922122831617937
    ii_continuous: 0.17922122831617937
  - num_timesteps: 260096
    wall_time_s: 1037.663
    ii: 0.1853401852337392
    ii_continuous: 0.1853401852337392
  steps_per_s: 250.7
code_version:
  ippbench: 0.1.0
  git:
    commit: f4aadc681a6c0f8c93941e5833553b81f1e788d5
    dirty: true
