planner: rl_ours
seed: 0
checkpoint: rl_ours.pt
train_config:
  planner: rl_ours
  total_timesteps: 800000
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
  out_dir: /tmp/trainlogs/rl_ours
  export_dir: null
  eval_every_steps: 50000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 800768
  wall_time_s: 3224.78
  eval:
  - num_timesteps: 50176
    wall_time_s: 169.534
    ii: 0.10622826218238944
    ii_continuous: 0.11394054436759181
    ii_discrete: 0.09851597999718707
  - num_timesteps: 100352
    wall_time_s: 323.604
    ii: 0.1513755643009834
    ii_continuous: 0.1734649768904697
    ii_discrete: 0.12928615171149704
  - num_timesteps: 150528
    wall_time_s: 505.813
    ii: 0.1554053859243423
    ii_continuous: 0.18520638335668962
    ii_discrete: 0.125604388491995
  - num_timesteps: 200704
    wall_time_s: 676.426
    ii: 0.1759478595431502
    ii_continuous: 0.20696628568070455
    ii_discrete: 0.14492943340559586
  - num_timesteps: 250880
    wall_time_s: 859.359
    ii: 0.16400534267116534
    ii_continuous: 0.18514649018215398
    ii_discrete: 0.1428641951601767
  - num_timesteps: 300032
    wall_time_s: 1036.291
    ii: 0.18010301821471372
    ii_continuous: 0.2061528612745193
    ii_discrete: 0.1540531751549081
  - num_timesteps: 350208
    wall_time_s: 1226.92
    ii: 0.17875872024894957
    ii_continuous: 0.20589972794950076
    ii_discrete: 0.15161771254839834
  - num_timesteps: 400384
    wall_time_s: 1453.285
    ii: 0.1840894471573735
    ii_continuous: 0.2076362858181471
    ii_discrete: 0.16054260849659988
  - num_timesteps: 450560
    wall_time_s: 1663.319
    ii: 0.19424481147668818
    ii_continuous: 0.20687932665011743
    ii_discrete: 0.18161029630325895
  - num_timesteps: 500736
    wall_time_s: 1878.712
    ii: 0.17431700563072697
    ii_continuous: 0.1983684871943535
    ii_discrete: 0.15026552406710048
  - num_timesteps: 550912
    wall_time_s: 2112.809
    ii: 0.19363678285725797
    ii_continuous: 0.2040622723058815
    ii_discrete: 0.18321129340863443
  - num_timesteps: 600064
    wall_time_s: 2333.612
    ii: 0.19120790655491118
    ii_continuous: 0.20419321421071676
    ii_discrete: 0.17822259889910566
  - num_timesteps: 650240
    wall_time_s: 2556.725
    ii: 0.19096300392355933
    ii_continuous: 0.20662869856122457
    ii_discrete: 0.17529730928589415
  - num_timesteps: 700416
    wall_time_s: 2794.024
    ii: 0.19220339563490874
    ii_continuous: 0.21385523906754722
    ii_discrete: 0.17055155220227025
  - num_timesteps: 750592
    wall_time_s: 3011.08
    ii: 0.18824706896094964
    ii_continuous: 0.20317751087963346
    ii_discrete: 0.17331662704226583
  - num_timesteps: 800768
    wall_time_s: 3224.78
    ii: 0.18862112970030143
    ii_continuous: 0.20935459010888036
    ii_discrete: 0.16788766929172247
  selected:
    num_timesteps: 450560
    ii: 0.19424481147668818
    rule: highest held-out eval II
  steps_per_s: 248.3
code_version:
  ippbench: 0.1.0
  git:
    commit: 16fd1f62bc0e94ba4d3b5cf0a140d7222429977b
    dirty: false
