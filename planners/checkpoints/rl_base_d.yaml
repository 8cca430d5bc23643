planner: rl_base_d
seed: 0
checkpoint: rl_base_d.pt
train_config:
  planner: rl_base_d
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
  normalise: step
  seed: 0
  out_dir: /work/train_runs/rl_base_d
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
  wall_time_s: 3647.109
  eval:
  - stage: imitation
    iteration: 0
    num_timesteps: 0
    env_steps: 4227
    rows: 4227
    beta: 1.0
    flown_agreement: 1.0
    loss: 1.47254
    train_agreement: 0.49207
    ii: 0.2256514612833943
    ii_discrete: 0.2256514612833943
    n_unscored: 0
    wall_time_s: 325.111
  - stage: imitation
    iteration: 1
    num_timesteps: 0
    env_steps: 8348
    rows: 8348
    beta: 0.5
    flown_agreement: 0.709293860713419
    loss: 1.11533
    train_agreement: 0.62446
    ii: 0.2844754790942698
    ii_discrete: 0.2844754790942698
    n_unscored: 0
    wall_time_s: 713.681
  - stage: imitation
    iteration: 2
    num_timesteps: 0
    env_steps: 12435
    rows: 12435
    beta: 0.25
    flown_agreement: 0.7002691460729141
    loss: 0.67744
    train_agreement: 0.76068
    ii: 0.28902317854555243
    ii_discrete: 0.28902317854555243
    n_unscored: 0
    wall_time_s: 1177.958
  - stage: imitation
    iteration: 3
    num_timesteps: 0
    env_steps: 16610
    rows: 16610
    beta: 0.125
    flown_agreement: 0.7554491017964072
    loss: 0.5838
    train_agreement: 0.79187
    ii: 0.29089416918831734
    ii_discrete: 0.29089416918831734
    n_unscored: 0
    wall_time_s: 1589.954
  - stage: imitation
    iteration: 4
    num_timesteps: 0
    env_steps: 20775
    rows: 20775
    beta: 0.0625
    flown_agreement: 0.7394957983193278
    loss: 0.51399
    train_agreement: 0.81343
    ii: 0.2889466005241193
    ii_discrete: 0.2889466005241193
    n_unscored: 0
    wall_time_s: 2102.593
  - stage: imitation
    iteration: 5
    num_timesteps: 0
    env_steps: 25006
    rows: 25006
    beta: 0.03125
    flown_agreement: 0.7303238005199716
    loss: 0.42877
    train_agreement: 0.84172
    ii: 0.28934387938527273
    ii_discrete: 0.28934387938527273
    n_unscored: 0
    wall_time_s: 2490.289
  - stage: imitation
    iteration: 6
    num_timesteps: 0
    env_steps: 29245
    rows: 29245
    beta: 0.015625
    flown_agreement: 0.7277659825430526
    loss: 0.36536
    train_agreement: 0.86391
    ii: 0.29496178439391146
    ii_discrete: 0.29496178439391146
    n_unscored: 0
    wall_time_s: 2866.629
  - stage: imitation
    iteration: 7
    num_timesteps: 0
    env_steps: 33426
    rows: 33426
    beta: 0.0078125
    flown_agreement: 0.7031810571633581
    loss: 0.32997
    train_agreement: 0.87797
    ii: 0.2894365558461654
    ii_discrete: 0.2894365558461654
    n_unscored: 0
    wall_time_s: 3285.918
  - stage: ppo
    num_timesteps: 25600
    env_steps: 59026
    wall_time_s: 3459.594
    ii: 0.29727357229697843
    ii_discrete: 0.29727357229697843
    n_unscored: 0
  - stage: ppo
    num_timesteps: 50176
    env_steps: 83602
    wall_time_s: 3647.109
    ii: 0.2949454241392418
    ii_discrete: 0.2949454241392418
    n_unscored: 0
  selected:
    stage: ppo
    env_steps: 59026
    num_timesteps: 25600
    ii: 0.29727357229697843
    rule: highest held-out eval II
  steps_per_s: 13.8
code_version:
  ippbench: 0.1.0
  git:
    commit: 667c016ef068111757de9966091410afceb15bae
    dirty: true
