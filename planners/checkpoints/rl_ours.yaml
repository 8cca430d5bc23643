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
  out_dir: /tmp/relu_rl_ours
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 700416
  wall_time_s: 3680.372
  eval:
  - num_timesteps: 50176
    wall_time_s: 361.493
    ii: 0.14578064622538944
    ii_continuous: 0.14290068994098
    ii_discrete: 0.14866060250979884
  - num_timesteps: 100352
    wall_time_s: 780.656
    ii: 0.16775688032408068
    ii_continuous: 0.18825944106697837
    ii_discrete: 0.14725431958118299
  - num_timesteps: 150528
    wall_time_s: 1213.017
    ii: 0.17385706375126242
    ii_continuous: 0.2022719489097273
    ii_discrete: 0.1454421785927976
  - num_timesteps: 200704
    wall_time_s: 1583.829
    ii: 0.18292517060610702
    ii_continuous: 0.20273954048976459
    ii_discrete: 0.16311080072244943
  - num_timesteps: 250880
    wall_time_s: 1813.91
    ii: 0.18603657093699288
    ii_continuous: 0.20347551979848402
    ii_discrete: 0.16859762207550175
  - num_timesteps: 300032
    wall_time_s: 2023.884
    ii: 0.18430265351296363
    ii_continuous: 0.204849479471747
    ii_discrete: 0.16375582755418025
  - num_timesteps: 350208
    wall_time_s: 2202.232
    ii: 0.18953269747380883
    ii_continuous: 0.21379967155080457
    ii_discrete: 0.16526572339681309
  - num_timesteps: 400384
    wall_time_s: 2431.449
    ii: 0.1962981302520789
    ii_continuous: 0.21504070732741473
    ii_discrete: 0.17755555317674318
  - num_timesteps: 450560
    wall_time_s: 2625.218
    ii: 0.1927038893337
    ii_continuous: 0.21022730704776993
    ii_discrete: 0.1751804716196301
  - num_timesteps: 500736
    wall_time_s: 2834.901
    ii: 0.19357552754257687
    ii_continuous: 0.2138222213571658
    ii_discrete: 0.17332883372798794
  - num_timesteps: 550912
    wall_time_s: 3039.393
    ii: 0.19233453646431556
    ii_continuous: 0.21111929358056888
    ii_discrete: 0.17354977934806226
  - num_timesteps: 600064
    wall_time_s: 3292.009
    ii: 0.1896771148761945
    ii_continuous: 0.2061472180056276
    ii_discrete: 0.17320701174676137
  - num_timesteps: 650240
    wall_time_s: 3518.129
    ii: 0.191218389205189
    ii_continuous: 0.20549043979119397
    ii_discrete: 0.17694633861918407
  - num_timesteps: 700416
    wall_time_s: 3680.372
    ii: 0.19030873912981514
    ii_continuous: 0.20661087670410416
    ii_discrete: 0.17400660155552608
  selected:
    num_timesteps: 400384
    ii: 0.1962981302520789
    rule: highest held-out eval II
  steps_per_s: 190.3
code_version:
  ippbench: 0.1.0
  git:
    commit: 8ff59f28cbcfb00f1763043c187b8aa2d5091771
    dirty: false
