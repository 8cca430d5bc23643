planner: rl_base_c
seed: 0
checkpoint: rl_base_c.pt
train_config:
  planner: rl_base_c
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
  out_dir: /work/train_runs/rl_base_c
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
  num_timesteps: 25600
  wall_time_s: 3642.339
  eval:
  - stage: imitation
    iteration: 0
    num_timesteps: 0
    env_steps: 4219
    rows: 4219
    beta: 1.0
    flown_agreement: 1.0
    loss: 1.25013
    train_agreement: 0.58663
    ii: 0.32853437294195503
    ii_continuous: 0.32853437294195503
    n_unscored: 0
    wall_time_s: 338.013
  - stage: imitation
    iteration: 1
    num_timesteps: 0
    env_steps: 8398
    rows: 8398
    beta: 0.5
    flown_agreement: 0.7573582196697775
    loss: 0.70394
    train_agreement: 0.7597
    ii: 0.41340101310470523
    ii_continuous: 0.41340101310470523
    n_unscored: 0
    wall_time_s: 790.321
  - stage: imitation
    iteration: 2
    num_timesteps: 0
    env_steps: 12582
    rows: 12582
    beta: 0.25
    flown_agreement: 0.7944550669216062
    loss: 0.50307
    train_agreement: 0.82086
    ii: 0.42801760812290895
    ii_continuous: 0.42801760812290895
    n_unscored: 0
    wall_time_s: 1325.425
  - stage: imitation
    iteration: 3
    num_timesteps: 0
    env_steps: 16778
    rows: 16778
    beta: 0.125
    flown_agreement: 0.7957578646329838
    loss: 0.40786
    train_agreement: 0.85171
    ii: 0.4244336152523091
    ii_continuous: 0.4244336152523091
    n_unscored: 0
    wall_time_s: 1794.491
  - stage: imitation
    iteration: 4
    num_timesteps: 0
    env_steps: 20977
    rows: 20977
    beta: 0.0625
    flown_agreement: 0.8311502738747321
    loss: 0.33591
    train_agreement: 0.8762
    ii: 0.4344670850908538
    ii_continuous: 0.4344670850908538
    n_unscored: 0
    wall_time_s: 2234.063
  - stage: imitation
    iteration: 5
    num_timesteps: 0
    env_steps: 25201
    rows: 25201
    beta: 0.03125
    flown_agreement: 0.8428030303030303
    loss: 0.29393
    train_agreement: 0.89096
    ii: 0.429624071109159
    ii_continuous: 0.429624071109159
    n_unscored: 0
    wall_time_s: 2627.483
  - stage: imitation
    iteration: 6
    num_timesteps: 0
    env_steps: 29416
    rows: 29416
    beta: 0.015625
    flown_agreement: 0.8362989323843416
    loss: 0.24386
    train_agreement: 0.90937
    ii: 0.4346649266678099
    ii_continuous: 0.4346649266678099
    n_unscored: 0
    wall_time_s: 3010.873
  - stage: imitation
    iteration: 7
    num_timesteps: 0
    env_steps: 33625
    rows: 33625
    beta: 0.0078125
    flown_agreement: 0.8548348776431456
    loss: 0.20621
    train_agreement: 0.92526
    ii: 0.43312316961518854
    ii_continuous: 0.43312316961518854
    n_unscored: 0
    wall_time_s: 3406.223
  - stage: ppo
    num_timesteps: 25600
    env_steps: 59225
    wall_time_s: 3642.339
    ii: 0.43906457968265983
    ii_continuous: 0.43906457968265983
    n_unscored: 0
  selected:
    stage: ppo
    env_steps: 59225
    num_timesteps: 25600
    ii: 0.43906457968265983
    rule: highest held-out eval II
  steps_per_s: 7.0
code_version:
  ippbench: 0.1.0
  git:
    commit: 667c016ef068111757de9966091410afceb15bae
    dirty: true
