planner: rl_ours
seed: 0
checkpoint: rl_ours.pt
train_config:
  planner: rl_ours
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
  discrete_reward_weight: null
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
  normalise: prior
  seed: 0
  out_dir: /work/train_runs/rl_ours_h0
  export_dir: null
  eval_every_steps: 50000
  resume_every_steps: 5000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 700416
  wall_time_s: 3602.949
  eval:
  - num_timesteps: 50176
    wall_time_s: 327.878
    ii: 0.1318628141636673
    ii_continuous: 0.12326190162139912
    ii_discrete: 0.13974698399407978
    n_unscored: 1
  - num_timesteps: 100352
    wall_time_s: 571.341
    ii: 0.23378795370717084
    ii_continuous: 0.278543274956675
    ii_discrete: 0.192762242561792
    n_unscored: 1
  - num_timesteps: 150528
    wall_time_s: 785.773
    ii: 0.2925245435465032
    ii_continuous: 0.366156186077941
    ii_discrete: 0.2250288712260187
    n_unscored: 1
  - num_timesteps: 200704
    wall_time_s: 1022.059
    ii: 0.2741085493199894
    ii_continuous: 0.2943721330185977
    ii_discrete: 0.2555335975962651
    n_unscored: 1
  - num_timesteps: 250880
    wall_time_s: 1242.693
    ii: 0.32241182795104484
    ii_continuous: 0.38658820886220585
    ii_discrete: 0.26358347878248073
    n_unscored: 1
  - num_timesteps: 300032
    wall_time_s: 1492.243
    ii: 0.32885607373916254
    ii_continuous: 0.3962291762559571
    ii_discrete: 0.2670973964321008
    n_unscored: 1
  - num_timesteps: 350208
    wall_time_s: 1718.462
    ii: 0.32245496605914115
    ii_continuous: 0.37154797843603277
    ii_discrete: 0.27745303804699034
    n_unscored: 1
  - num_timesteps: 400384
    wall_time_s: 1946.463
    ii: 0.31954160885541333
    ii_continuous: 0.37555324683706987
    ii_discrete: 0.26819760737222814
    n_unscored: 1
  - num_timesteps: 450560
    wall_time_s: 2238.996
    ii: 0.32809784707122963
    ii_continuous: 0.38744960596953726
    ii_discrete: 0.2736920680811144
    n_unscored: 1
  - num_timesteps: 500736
    wall_time_s: 2545.188
    ii: 0.3245732064273192
    ii_continuous: 0.39608300623357234
    ii_discrete: 0.2590225566049205
    n_unscored: 1
  - num_timesteps: 550912
    wall_time_s: 2886.75
    ii: 0.33575667979141316
    ii_continuous: 0.40328045060452417
    ii_discrete: 0.27385988987939486
    n_unscored: 1
  - num_timesteps: 600064
    wall_time_s: 3127.102
    ii: 0.33336170610460236
    ii_continuous: 0.3995801957230514
    ii_discrete: 0.2726614239543575
    n_unscored: 1
  - num_timesteps: 650240
    wall_time_s: 3364.963
    ii: 0.33597177200374145
    ii_continuous: 0.3816615868082559
    ii_discrete: 0.29408944176626994
    n_unscored: 1
  - num_timesteps: 700416
    wall_time_s: 3602.949
    ii: 0.33508188528253335
    ii_continuous: 0.413214539968671
    ii_discrete: 0.2634602851535738
    n_unscored: 1
  selected:
    num_timesteps: 650240
    ii: 0.33597177200374145
    rule: highest held-out eval II
  steps_per_s: 194.4
code_version:
  ippbench: 0.1.0
  git:
    commit: 2b02d94d70ac51174eff015fc2186f4ede76daa7
    dirty: false
