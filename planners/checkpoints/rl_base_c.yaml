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
  seed: 0
  out_dir: /tmp/relu_rl_base_c
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: true
  progress: false
  torch_threads: 1
training:
  num_timesteps: 450560
  wall_time_s: 2847.672
  eval:
  - num_timesteps: 50176
    wall_time_s: 383.421
    ii: 0.17649718322495214
    ii_continuous: 0.17649718322495214
  - num_timesteps: 100352
    wall_time_s: 862.69
    ii: 0.18171993062447334
    ii_continuous: 0.18171993062447334
  - num_timesteps: 150528
    wall_time_s: 1369.489
    ii: 0.1767244762019793
    ii_continuous: 0.1767244762019793
  - num_timesteps: 200704
    wall_time_s: 1687.401
    ii: 0.19028312408975956
    ii_continuous: 0.19028312408975956
  - num_timesteps: 250880
    wall_time_s: 1935.976
    ii: 0.18842381623611867
    ii_continuous: 0.18842381623611867
  - num_timesteps: 300032
    wall_time_s: 2145.435
    ii: 0.18871094891967222
    ii_continuous: 0.18871094891967222
  - num_timesteps: 350208
    wall_time_s: 2400.79
    ii: 0.19156063368652285
    ii_continuous: 0.19156063368652285
  - num_timesteps: 400384
    wall_time_s: 2616.237
    ii: 0.19037833642652924
    ii_continuous: 0.19037833642652924
  - num_timesteps: 450560
    wall_time_s: 2847.672
    ii: 0.18578668606634027
    ii_continuous: 0.18578668606634027
  selected:
    num_timesteps: 350208
    ii: 0.19156063368652285
    rule: highest held-out eval II
  steps_per_s: 158.2
code_version:
  ippbench: 0.1.0
  git:
    commit: 8ff59f28cbcfb00f1763043c187b8aa2d5091771
    dirty: false
