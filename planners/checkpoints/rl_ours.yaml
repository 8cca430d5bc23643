planner: rl_ours
seed: 0
checkpoint: rl_ours.pt
train_config:
  planner: rl_ours
  total_timesteps: 25600
  n_envs: 8
  n_steps: 128
  batch_size: 256
  n_epochs: 4
  learning_rate: 0.0001
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.001
  clip_range: 0.2
  vf_coef: 0.5
  max_grad_norm: 0.5
  obs_size: 16
  pose_channel: true
  teacher_scores: false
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
  activation: relu
  beta: 1.0
  undecided_margin: 0.05
  normalise: prior
  seed: 0
  out_dir: /work/train_runs/rl_ours
  export_dir: null
  eval_every_steps: 25000
  resume_every_steps: 5000
  n_eval_missions: 24
  keep_best: true
  resume: true
  progress: false
  torch_threads: 1
  imitation_teacher: mcts
  imitation_iterations: 8
  imitation_episodes: 150
  imitation_epochs: 8
  imitation_batch_size: 256
  imitation_learning_rate: 0.001
  imitation_workers: 2
  value_warmup_steps: 20000
training:
  num_timesteps: 50176
  wall_time_s: 3850.959
  eval:
  - stage: imitation
    iteration: 0
    num_timesteps: 0
    env_steps: 4215
    rows: 4215
    beta: 1.0
    flown_agreement: 1.0
    loss: 1.5217
    train_agreement: 0.47355
    ii: 0.2852320366097451
    ii_continuous: 0.3167362283987595
    ii_discrete: 0.2563531941364819
    n_unscored: 1
    wall_time_s: 120.444
  - stage: imitation
    iteration: 1
    num_timesteps: 0
    env_steps: 8360
    rows: 8360
    beta: 0.5
    flown_agreement: 0.7013268998793727
    loss: 0.93877
    train_agreement: 0.68959
    ii: 0.3745438523328038
    ii_continuous: 0.4469045674333165
    ii_discrete: 0.30821319682400056
    n_unscored: 1
    wall_time_s: 252.424
  - stage: imitation
    iteration: 2
    num_timesteps: 0
    env_steps: 12461
    rows: 12461
    beta: 0.25
    flown_agreement: 0.750792489636674
    loss: 0.68827
    train_agreement: 0.76888
    ii: 0.367595927592956
    ii_continuous: 0.44859739173747837
    ii_discrete: 0.2933445854604772
    n_unscored: 1
    wall_time_s: 668.289
  - stage: imitation
    iteration: 3
    num_timesteps: 0
    env_steps: 16585
    rows: 16585
    beta: 0.125
    flown_agreement: 0.7393307468477207
    loss: 0.56863
    train_agreement: 0.80259
    ii: 0.37532058832691
    ii_continuous: 0.4538300215093012
    ii_discrete: 0.3033536079097181
    n_unscored: 1
    wall_time_s: 1341.078
  - stage: imitation
    iteration: 4
    num_timesteps: 0
    env_steps: 20746
    rows: 20746
    beta: 0.0625
    flown_agreement: 0.7402066810862773
    loss: 0.49935
    train_agreement: 0.82329
    ii: 0.37291811604829045
    ii_continuous: 0.4527533947311411
    ii_discrete: 0.29973577725567735
    n_unscored: 1
    wall_time_s: 1821.714
  - stage: imitation
    iteration: 5
    num_timesteps: 0
    env_steps: 24916
    rows: 24916
    beta: 0.03125
    flown_agreement: 0.7390887290167866
    loss: 0.41641
    train_agreement: 0.85367
    ii: 0.37721375544109476
    ii_continuous: 0.45436049720725313
    ii_discrete: 0.30649590882211625
    n_unscored: 1
    wall_time_s: 2377.056
  - stage: imitation
    iteration: 6
    num_timesteps: 0
    env_steps: 29148
    rows: 29148
    beta: 0.015625
    flown_agreement: 0.7332230623818525
    loss: 0.35331
    train_agreement: 0.87361
    ii: 0.3803942833197153
    ii_continuous: 0.46016816299866664
    ii_discrete: 0.30726822694734324
    n_unscored: 1
    wall_time_s: 2818.902
  - stage: imitation
    iteration: 7
    num_timesteps: 0
    env_steps: 33342
    rows: 33342
    beta: 0.0078125
    flown_agreement: 0.7544110634239389
    loss: 0.30019
    train_agreement: 0.89266
    ii: 0.3759732331756382
    ii_continuous: 0.4538310086167901
    ii_discrete: 0.3046036056879157
    n_unscored: 1
    wall_time_s: 3241.265
  - stage: ppo
    num_timesteps: 25600
    env_steps: 58942
    wall_time_s: 3581.313
    ii: 0.3453042354735757
    ii_continuous: 0.3926529633925773
    ii_discrete: 0.30190123488115755
    n_unscored: 1
  - stage: ppo
    num_timesteps: 50176
    env_steps: 83518
    wall_time_s: 3850.959
    ii: 0.3427163391889695
    ii_continuous: 0.4065838659704175
    ii_discrete: 0.2841711063059755
    n_unscored: 1
  selected:
    stage: imitation
    iteration: 6
    env_steps: 29148
    num_timesteps: 0
    ii: 0.3803942833197153
    rule: highest held-out eval II
  steps_per_s: 13.0
code_version:
  ippbench: 0.1.0
  git:
    commit: 667c016ef068111757de9966091410afceb15bae
    dirty: true
