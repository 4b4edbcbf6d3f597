seed: 5
device: auto
total_steps: 1000000
eval_every: 100000
eval_episodes: 10
families:
  mujoco:
    eval_every: 5000
    eval_episodes: 10
  classic:
    eval_every: 5000
    eval_episodes: 10
  minatar:
    eval_every: 100000
    eval_episodes: 10
  atari:
    eval_every: 100000
    eval_episodes: 10
eval_video_every: 0
checkpoint_every: 50000
log_every: 1000
precision: fp32
threads: 1
bias:
  points: 0
  source: fresh
  noise: 0.1
  transitions: 20000
  pairs: 10000
  horizon: 500
  rollouts: 3
  envs: 64
wandb:
  mode: disabled
  project: asymq
  entity: null
algo:
  _target_: asymq.agents.dqn.DQNAgent
  name: dqn
  target: max
  num_critics: 1
  policy_frequency: 1
  tau: 1.0
  target_every: 1000
  lr: 0.00025
  optimizer: rmsprop
  rmsprop_alpha: 0.95
  rmsprop_eps: 0.01
  buffer_size: 100000
  batch_size: 32
  learning_starts: 5000
  utd: 1
  n_step: 1
  gamma: 0.99
  eps_start: 1.0
  eps_end: 0.1
  eps_decay_steps: 100000
  eps_decay_begin: 5000
  eval_epsilon: 0.05
  torso: minatar
  hidden: []
  obs_scale: 1.0
  families:
    minatar:
      lr: 0.00025
      optimizer: rmsprop
      buffer_size: 100000
      batch_size: 32
      learning_starts: 5000
      utd: 1
      n_step: 1
      target_every: 1000
      eps_end: 0.1
      eps_decay_steps: 100000
      eps_decay_begin: 5000
      torso: minatar
      hidden: []
      obs_scale: 1.0
    atari:
      lr: 0.0001
      optimizer: adam
      buffer_size: 100000
      batch_size: 32
      learning_starts: 320
      utd: 0.1
      n_step: 3
      target_every: 500
      eps_end: 0.05
      eps_decay_steps: 1000000
      eps_decay_begin: 0
      torso: nature
      hidden: []
      obs_scale: 1.0
    classic:
      lr: 0.00025
      optimizer: adam
      buffer_size: 10000
      batch_size: 128
      learning_starts: 10000
      utd: 0.1
      n_step: 1
      target_every: 50
      eps_end: 0.05
      eps_decay_steps: 250000
      eps_decay_begin: 0
      torso: mlp
      hidden:
      - 120
      - 84
      obs_scale: 1.0
loss:
  _target_: asymq.losses.MSE
  name: mse
env:
  family: minatar
  actions: discrete
  num_envs: 1
  version: v0
  total_steps: 1000000
  eval_epsilon: 0.05
  max_episode_steps: null
  name: minatar_breakout
  id: MinAtar/Breakout-v0
