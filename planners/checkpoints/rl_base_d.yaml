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
  seed: 0
  out_dir: /tmp/e1_relu
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: true
  progress: false
  torch_threads: 1
training:
  num_timesteps: 450560
  wall_time_s: 2401.204
  eval:
  - num_timesteps: 50176
    wall_time_s: 258.116
    ii: 0.13188888050216477
    ii_discrete: 0.13188888050216477
  - num_timesteps: 100352
    wall_time_s: 454.953
    ii: 0.1392328233881036
    ii_discrete: 0.1392328233881036
  - num_timesteps: 150528
    wall_time_s: 687.656
    ii: 0.16388061890216418
    ii_discrete: 0.16388061890216418
  - num_timesteps: 200704
    wall_time_s: 938.124
    ii: 0.1677950749675922
    ii_discrete: 0.1677950749675922
  - num_timesteps: 250880
    wall_time_s: 1173.158
    ii: 0.17564232993572337
    ii_discrete: 0.17564232993572337
  - num_timesteps: 300032
    wall_time_s: 1369.982
    ii: 0.17515549104306527
    ii_discrete: 0.17515549104306527
  - num_timesteps: 350208
    wall_time_s: 1688.734
    ii: 0.17726409704385748
    ii_discrete: 0.17726409704385748
  - num_timesteps: 400384
    wall_time_s: 2023.341
    ii: 0.17303038299539733
    ii_discrete: 0.17303038299539733
  - num_timesteps: 450560
    wall_time_s: 2401.204
    ii: 0.1718008769415289
    ii_discrete: 0.1718008769415289
  selected:
    num_timesteps: 350208
    ii: 0.17726409704385748
    rule: highest held-out eval II
  steps_per_s: 187.6
code_version:
  ippbench: 0.1.0
  git:
    commit: 258cbddf99f54967243d2fe7cc9ea2a7b790fea0
    dirty: true
