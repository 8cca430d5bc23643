planner: rl_base_d
seed: 0
checkpoint: rl_base_d.pt
train_config:
  planner: rl_base_d
  total_timesteps: 300000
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
  out_dir: results/train/rl_base_d-seed0
  export_dir: planners/checkpoints
  eval_every_steps: 25000
  n_eval_missions: 10
  resume: false
  progress: true
  torch_threads: 1
training:
  num_timesteps: 300032
  wall_time_s: 943.3371208940002
  eval:
  - num_timesteps: 25600
    wall_time_s: 58.405
    ii: 0.11333168627176797
    ii_discrete: 0.11333168627176797
  - num_timesteps: 50176
    wall_time_s: 133.752
    ii: 0.11835392219923872
    ii_discrete: 0.11835392219923872
  - num_timesteps: 75776
    wall_time_s: 218.203
    ii: 0.12154286767452568
    ii_discrete: 0.12154286767452568
  - num_timesteps: 100352
    wall_time_s: 318.531
    ii: 0.11950012060393486
    ii_discrete: 0.11950012060393486
  - num_timesteps: 125952
    wall_time_s: 436.372
    ii: 0.122826394824779
    ii_discrete: 0.122826394824779
  - num_timesteps: 150528
    wall_time_s: 504.577
    ii: 0.1324753761263458
    ii_discrete: 0.1324753761263458
  - num_timesteps: 175104
    wall_time_s: 575.628
    ii: 0.13152824039918415
    ii_discrete: 0.13152824039918415
  - num_timesteps: 200704
    wall_time_s: 647.369
    ii: 0.13187618119762035
    ii_discrete: 0.13187618119762035
  - num_timesteps: 225280
    wall_time_s: 712.167
    ii: 0.14073482952334668
    ii_discrete: 0.14073482952334668
  - num_timesteps: 250880
    wall_time_s: 786.053
    ii: 0.1427756347989158
    ii_discrete: 0.1427756347989158
  - num_timesteps: 275456
    wall_time_s: 867.613
    ii: 0.15865306847412425
    ii_discrete: 0.15865306847412425
  - num_timesteps: 300032
    wall_time_s: 943.337
    ii: 0.15290288856181428
    ii_discrete: 0.15290288856181428
  steps_per_s: 318.1
code_version:
  ippbench: 0.1.0
  git:
    commit: 3f2baec9be4077cd49065f32fc70681979d5414d
    dirty: false
