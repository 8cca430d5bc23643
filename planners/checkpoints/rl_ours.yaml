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
  activation: tanh
  warmstart_steps: 0
  warmstart_teacher: greedy
  warmstart_epochs: 10
  beta: 1.0
  undecided_margin: 0.05
  normalise: step
  seed: 0
  out_dir: /work/train_runs/rl_ours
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
  wall_time_s: 4535.862
  eval:
  - num_timesteps: 50176
    wall_time_s: 346.043
    ii: 0.11683745645623142
    ii_continuous: 0.11164578303450733
    ii_discrete: 0.1215964904261451
    n_unscored: 1
  - num_timesteps: 100352
    wall_time_s: 720.083
    ii: 0.1934046957998394
    ii_continuous: 0.20508482993931543
    ii_discrete: 0.18269790617198645
    n_unscored: 1
  - num_timesteps: 150528
    wall_time_s: 1161.585
    ii: 0.2745637858339042
    ii_continuous: 0.3080039851211267
    ii_discrete: 0.2439102698206169
    n_unscored: 1
  - num_timesteps: 200704
    wall_time_s: 1614.689
    ii: 0.24892186033204303
    ii_continuous: 0.2640481286527999
    ii_discrete: 0.2350561143713492
    n_unscored: 1
  - num_timesteps: 250880
    wall_time_s: 1928.448
    ii: 0.2700618627488144
    ii_continuous: 0.30376590000616005
    ii_discrete: 0.23916649526291425
    n_unscored: 1
  - num_timesteps: 300032
    wall_time_s: 2204.638
    ii: 0.29952583301143065
    ii_continuous: 0.34806646963184135
    ii_discrete: 0.25503024944272096
    n_unscored: 1
  - num_timesteps: 350208
    wall_time_s: 2462.691
    ii: 0.3126824746222111
    ii_continuous: 0.37532200224448536
    ii_discrete: 0.25526290763512627
    n_unscored: 1
  - num_timesteps: 400384
    wall_time_s: 2866.091
    ii: 0.3055313572341495
    ii_continuous: 0.3636724944309998
    ii_discrete: 0.2522353148037033
    n_unscored: 1
  - num_timesteps: 450560
    wall_time_s: 3201.996
    ii: 0.32562819815982263
    ii_continuous: 0.38267600127431806
    ii_discrete: 0.27333437863820187
    n_unscored: 1
  - num_timesteps: 500736
    wall_time_s: 3536.703
    ii: 0.32263275418419035
    ii_continuous: 0.359842742389094
    ii_discrete: 0.2885235983296954
    n_unscored: 1
  - num_timesteps: 550912
    wall_time_s: 3789.344
    ii: 0.3227952057383105
    ii_continuous: 0.3955047770372613
    ii_discrete: 0.256144765380939
    n_unscored: 1
  - num_timesteps: 600064
    wall_time_s: 4053.53
    ii: 0.29863923630303235
    ii_continuous: 0.3356156706711323
    ii_discrete: 0.2647441714656075
    n_unscored: 1
  - num_timesteps: 650240
    wall_time_s: 4312.237
    ii: 0.30041084118535494
    ii_continuous: 0.3394775334934658
    ii_discrete: 0.2645997065695867
    n_unscored: 1
  - num_timesteps: 700416
    wall_time_s: 4535.862
    ii: 0.3261560171669667
    ii_continuous: 0.3832747613039765
    ii_discrete: 0.27379716837470774
    n_unscored: 1
  selected:
    num_timesteps: 700416
    ii: 0.3261560171669667
    rule: highest held-out eval II
  steps_per_s: 154.4
code_version:
  ippbench: 0.1.0
  git:
    commit: null
    dirty: null
