planner: rl_ours_residual
seed: 0
checkpoint: rl_ours_residual.pt
train_config:
  planner: rl_ours_residual
  total_timesteps: 600000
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
  teacher_scores: true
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
  out_dir: /work/train_runs/rl_ours_residual
  export_dir: /work/train_runs/rl_ours_residual
  eval_every_steps: 50000
  resume_every_steps: 5000
  n_eval_missions: 24
  keep_best: true
  resume: false
  progress: false
  torch_threads: 1
training:
  num_timesteps: 600064
  wall_time_s: 3266.259
  eval:
  - num_timesteps: 50176
    wall_time_s: 360.626
    ii: 0.3749344994075814
    ii_continuous: 0.4522561556838859
    ii_discrete: 0.3040563144876353
    n_unscored: 1
  - num_timesteps: 100352
    wall_time_s: 757.135
    ii: 0.3636935051976471
    ii_continuous: 0.4375050104405471
    ii_discrete: 0.29603295872498864
    n_unscored: 1
  - num_timesteps: 150528
    wall_time_s: 1031.161
    ii: 0.3789968803993404
    ii_continuous: 0.4572793835182942
    ii_discrete: 0.30723791920696625
    n_unscored: 1
  - num_timesteps: 200704
    wall_time_s: 1271.04
    ii: 0.37483197382598893
    ii_continuous: 0.44578655356196567
    ii_discrete: 0.3097902757346769
    n_unscored: 1
  - num_timesteps: 250880
    wall_time_s: 1522.501
    ii: 0.3762600405290733
    ii_continuous: 0.45835137526727665
    ii_discrete: 0.3010096503523871
    n_unscored: 1
  - num_timesteps: 300032
    wall_time_s: 1785.014
    ii: 0.38484157639467653
    ii_continuous: 0.46835939630641155
    ii_discrete: 0.30828357480891944
    n_unscored: 1
  - num_timesteps: 350208
    wall_time_s: 2040.5
    ii: 0.3773965035499697
    ii_continuous: 0.45321675867879585
    ii_discrete: 0.30789460301521254
    n_unscored: 1
  - num_timesteps: 400384
    wall_time_s: 2276.112
    ii: 0.3838776907791811
    ii_continuous: 0.46354115186318695
    ii_discrete: 0.3108528514521757
    n_unscored: 1
  - num_timesteps: 450560
    wall_time_s: 2527.214
    ii: 0.38711489506187957
    ii_continuous: 0.47097299556834965
    ii_discrete: 0.3102449695976154
    n_unscored: 1
  - num_timesteps: 500736
    wall_time_s: 2752.63
    ii: 0.3718856136091443
    ii_continuous: 0.44837299386640556
    ii_discrete: 0.3017721817066549
    n_unscored: 1
  - num_timesteps: 550912
    wall_time_s: 3019.61
    ii: 0.37240139165306413
    ii_continuous: 0.45030044969330185
    ii_discrete: 0.3009939217828463
    n_unscored: 1
  - num_timesteps: 600064
    wall_time_s: 3266.259
    ii: 0.3828156147738836
    ii_continuous: 0.46158035453252066
    ii_discrete: 0.31061460332846624
    n_unscored: 1
  selected:
    num_timesteps: 450560
    ii: 0.38711489506187957
    rule: highest held-out eval II
  steps_per_s: 183.7
  renamed_from:
    planner: rl_ours
    sha256: acf222d5d32429ee775490a79df2f113d01960a20f37ab1dc2c047f4c022c523
    why: the residual policy shipped as rl_ours until the pure policy replaced it;
      tensors unchanged
code_version:
  ippbench: 0.1.0
  git:
    commit: 3aa9f5f6598a3e742e52ef5586db751e4be8f1e3
    dirty: false
