planner: rl_base_c
seed: 0
checkpoint: rl_base_c.pt
train_config:
  planner: rl_base_c
  total_timesteps: 700000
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
  out_dir: /tmp/trainlogs/rl_base_c
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 700416
  wall_time_s: 3128.244
  eval:
  - num_timesteps: 50176
    wall_time_s: 230.353
    ii: 0.16716342632155823
    ii_continuous: 0.16716342632155823
  - num_timesteps: 100352
    wall_time_s: 540.323
    ii: 0.17457533497756572
    ii_continuous: 0.17457533497756572
  - num_timesteps: 150528
    wall_time_s: 879.628
    ii: 0.18133936800250217
    ii_continuous: 0.18133936800250217
  - num_timesteps: 200704
    wall_time_s: 1115.383
    ii: 0.18228743751588808
    ii_continuous: 0.18228743751588808
  - num_timesteps: 250880
    wall_time_s: 1342.822
    ii: 0.17944428291336667
    ii_continuous: 0.17944428291336667
  - num_timesteps: 300032
    wall_time_s: 1568.294
    ii: 0.1809469678179454
    ii_continuous: 0.1809469678179454
  - num_timesteps: 350208
    wall_time_s: 1756.131
    ii: 0.1827659070672557
    ii_continuous: 0.1827659070672557
  - num_timesteps: 400384
    wall_time_s: 1945.952
    ii: 0.1799029742998847
    ii_continuous: 0.1799029742998847
  - num_timesteps: 450560
    wall_time_s: 2128.273
    ii: 0.18151445967225255
    ii_continuous: 0.18151445967225255
  - num_timesteps: 500736
    wall_time_s: 2335.053
    ii: 0.18088646049859122
    ii_continuous: 0.18088646049859122
  - num_timesteps: 550912
    wall_time_s: 2546.895
    ii: 0.17923431225616962
    ii_continuous: 0.17923431225616962
  - num_timesteps: 600064
    wall_time_s: 2733.861
    ii: 0.18169835498015088
    ii_continuous: 0.18169835498015088
  - num_timesteps: 650240
    wall_time_s: 2905.597
    ii: 0.17644549827456468
    ii_continuous: 0.17644549827456468
  - num_timesteps: 700416
    wall_time_s: 3128.244
    ii: 0.17732630770487612
    ii_continuous: 0.17732630770487612
  selected:
    num_timesteps: 350208
    ii: 0.1827659070672557
    rule: highest held-out eval II
  steps_per_s: 223.9
code_version:
  ippbench: 0.1.0
  git:
    commit: 16fd1f62bc0e94ba4d3b5cf0a140d7222429977b
    dirty: false
