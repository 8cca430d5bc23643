planner: rl_base_d
seed: 0
checkpoint: rl_base_d.pt
train_config:
  planner: rl_base_d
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
  out_dir: /tmp/trainlogs/rl_base_d
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 700416
  wall_time_s: 1586.003
  eval:
  - num_timesteps: 50176
    wall_time_s: 136.956
    ii: 0.11337657285955223
    ii_discrete: 0.11337657285955223
  - num_timesteps: 100352
    wall_time_s: 249.418
    ii: 0.14637821083585767
    ii_discrete: 0.14637821083585767
  - num_timesteps: 150528
    wall_time_s: 366.276
    ii: 0.14535312427310568
    ii_discrete: 0.14535312427310568
  - num_timesteps: 200704
    wall_time_s: 497.323
    ii: 0.15091067661550747
    ii_discrete: 0.15091067661550747
  - num_timesteps: 250880
    wall_time_s: 615.278
    ii: 0.15385755082498218
    ii_discrete: 0.15385755082498218
  - num_timesteps: 300032
    wall_time_s: 714.205
    ii: 0.15423950976469686
    ii_discrete: 0.15423950976469686
  - num_timesteps: 350208
    wall_time_s: 813.639
    ii: 0.1460274865835652
    ii_discrete: 0.1460274865835652
  - num_timesteps: 400384
    wall_time_s: 915.826
    ii: 0.16357971174094474
    ii_discrete: 0.16357971174094474
  - num_timesteps: 450560
    wall_time_s: 1014.62
    ii: 0.15089847009000798
    ii_discrete: 0.15089847009000798
  - num_timesteps: 500736
    wall_time_s: 1139.794
    ii: 0.16894106570894743
    ii_discrete: 0.16894106570894743
  - num_timesteps: 550912
    wall_time_s: 1259.254
    ii: 0.16856156636575115
    ii_discrete: 0.16856156636575115
  - num_timesteps: 600064
    wall_time_s: 1363.754
    ii: 0.166867557998951
    ii_discrete: 0.166867557998951
  - num_timesteps: 650240
    wall_time_s: 1479.06
    ii: 0.1740185288256162
    ii_discrete: 0.1740185288256162
  - num_timesteps: 700416
    wall_time_s: 1586.003
    ii: 0.16684637228553537
    ii_discrete: 0.16684637228553537
  selected:
    num_timesteps: 650240
    ii: 0.1740185288256162
    rule: highest held-out eval II
  steps_per_s: 441.6
code_version:
  ippbench: 0.1.0
  git:
    commit: 16fd1f62bc0e94ba4d3b5cf0a140d7222429977b
    dirty: false
