planner: rl_ours
seed: 0
checkpoint: rl_ours.pt
train_config:
  planner: rl_ours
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
  out_dir: results/train/rl_ours-seed0
  export_dir: planners/checkpoints
  eval_every_steps: 25000
  n_eval_missions: 10
  resume: false
  progress: true
  torch_threads: 1
training:
  num_timesteps: 450560
  wall_time_s: 1577.3711398670002
  eval:
  - num_timesteps: 25600
    wall_time_s: 82.784
    ii: 0.0919334864760433
    ii_continuous: 0.07740254535177468
    ii_discrete: 0.10646442760031191
  - num_timesteps: 50176
    wall_time_s: 167.047
    ii: 0.11846077892420523
    ii_continuous: 0.10237525244622048
    ii_discrete: 0.13454630540218998
  - num_timesteps: 75776
    wall_time_s: 266.409
    ii: 0.12868309114327578
    ii_continuous: 0.18068689613159772
    ii_discrete: 0.07667928615495387
  - num_timesteps: 100352
    wall_time_s: 351.191
    ii: 0.15790723114287658
    ii_continuous: 0.17226422919049594
    ii_discrete: 0.14355023309525727
  - num_timesteps: 125952
    wall_time_s: 433.37
    ii: 0.1566597579511856
    ii_continuous: 0.1729038352222317
    ii_discrete: 0.14041568068013952
  - num_timesteps: 150528
    wall_time_s: 519.972
    ii: 0.17079591601984628
    ii_continuous: 0.21319717968300966
    ii_discrete: 0.12839465235668285
  - num_timesteps: 175104
    wall_time_s: 610.851
    ii: 0.18219925718716284
    ii_continuous: 0.2104455576652314
    ii_discrete: 0.1539529567090943
  - num_timesteps: 200704
    wall_time_s: 696.907
    ii: 0.18264361210996977
    ii_continuous: 0.2267824175900155
    ii_discrete: 0.138504806629924
  - num_timesteps: 225280
    wall_time_s: 786.38
    ii: 0.19076197396720063
    ii_continuous: 0.189045733825326
    ii_discrete: 0.19247821410907534
  - num_timesteps: 250880
    wall_time_s: 882.284
    ii: 0.17745304708718246
    ii_continuous: 0.21008417389605843
    ii_discrete: 0.14482192027830643
  - num_timesteps: 275456
    wall_time_s: 969.695
    ii: 0.19648130356099025
    ii_continuous: 0.24031994600907258
    ii_discrete: 0.15264266111290792
  - num_timesteps: 300032
    wall_time_s: 1063.862
    ii: 0.19436643234520773
    ii_continuous: 0.20231990570237784
    ii_discrete: 0.1864129589880376
  - num_timesteps: 325632
    wall_time_s: 1150.084
    ii: 0.18705163339471914
    ii_continuous: 0.200456275122334
    ii_discrete: 0.1736469916671043
  - num_timesteps: 350208
    wall_time_s: 1231.528
    ii: 0.1743641316538816
    ii_continuous: 0.2158794485504325
    ii_discrete: 0.13284881475733065
  - num_timesteps: 375808
    wall_time_s: 1323.335
    ii: 0.1712085853139431
    ii_continuous: 0.19357092494049916
    ii_discrete: 0.14884624568738708
  - num_timesteps: 400384
    wall_time_s: 1405.588
    ii: 0.2015064714100241
    ii_continuous: 0.22668235946457377
    ii_discrete: 0.17633058335547447
  - num_timesteps: 425984
    wall_time_s: 1492.718
    ii: 0.17922563611985373
    ii_continuous: 0.22122396795038593
    ii_discrete: 0.13722730428932153
  - num_timesteps: 450560
    wall_time_s: 1577.371
    ii: 0.19906024778312154
    ii_continuous: 0.22239265590931628
    ii_discrete: 0.17572783965692676
  steps_per_s: 285.6
code_version:
  ippbench: 0.1.0
  git:
    commit: f4aadc681a6c0f8c93941e5833553b81f1e788d5
    dirty: true
