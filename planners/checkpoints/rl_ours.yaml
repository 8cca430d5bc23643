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
  seed: 0
  out_dir: /tmp/tr8/rl_ours
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 700416
  wall_time_s: 1831.415
  eval:
  - num_timesteps: 50176
    wall_time_s: 122.288
    ii: 0.12701015928783274
    ii_continuous: 0.17336758636802962
    ii_discrete: 0.08065273220763587
  - num_timesteps: 100352
    wall_time_s: 248.644
    ii: 0.15865475141492513
    ii_continuous: 0.17749096347439322
    ii_discrete: 0.13981853935545704
  - num_timesteps: 150528
    wall_time_s: 378.403
    ii: 0.1688262993352777
    ii_continuous: 0.19783888359871535
    ii_discrete: 0.13981371507184004
  - num_timesteps: 200704
    wall_time_s: 520.584
    ii: 0.1801043435550258
    ii_continuous: 0.2048436435191389
    ii_discrete: 0.15536504359091274
  - num_timesteps: 250880
    wall_time_s: 649.132
    ii: 0.17615102770957047
    ii_continuous: 0.20590733195398672
    ii_discrete: 0.14639472346515423
  - num_timesteps: 300032
    wall_time_s: 779.926
    ii: 0.1682522232670697
    ii_continuous: 0.1954538222957125
    ii_discrete: 0.14105062423842687
  - num_timesteps: 350208
    wall_time_s: 910.953
    ii: 0.1847985892672954
    ii_continuous: 0.21270017906316738
    ii_discrete: 0.15689699947142347
  - num_timesteps: 400384
    wall_time_s: 1036.536
    ii: 0.17775859781455047
    ii_continuous: 0.19734606488586134
    ii_discrete: 0.1581711307432396
  - num_timesteps: 450560
    wall_time_s: 1159.698
    ii: 0.18535689894991914
    ii_continuous: 0.20342123184022756
    ii_discrete: 0.16729256605961065
  - num_timesteps: 500736
    wall_time_s: 1291.143
    ii: 0.1933262127112492
    ii_continuous: 0.20905840341293977
    ii_discrete: 0.17759402200955862
  - num_timesteps: 550912
    wall_time_s: 1419.178
    ii: 0.19046779897408458
    ii_continuous: 0.20336088929226773
    ii_discrete: 0.1775747086559014
  - num_timesteps: 600064
    wall_time_s: 1545.937
    ii: 0.19410693153322156
    ii_continuous: 0.21209807247471046
    ii_discrete: 0.17611579059173268
  - num_timesteps: 650240
    wall_time_s: 1685.385
    ii: 0.18676116097393095
    ii_continuous: 0.20494219801577754
    ii_discrete: 0.16858012393208432
  - num_timesteps: 700416
    wall_time_s: 1831.415
    ii: 0.1909906015313897
    ii_continuous: 0.21253304153097755
    ii_discrete: 0.16944816153180184
  selected:
    num_timesteps: 600064
    ii: 0.19410693153322156
    rule: highest held-out eval II
  steps_per_s: 382.4
code_version:
  ippbench: 0.1.0
  git:
    commit: 9a7c98622b3385909ca821cd90a734d22062b1ca
    dirty: false
