seed: 1
device: auto
total_steps: 1000000
eval_every: 5000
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
  points: 10
  source: fresh
  noise: 0.1
  transitions: 20000
  pairs: 1000
  horizon: 500
  rollouts: 3
  envs: 64
wandb:
  mode: disabled
  project: asymq
  entity: null
algo:
  learning_starts: 25000
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  lr: 0.0003
  hidden:
  - 256
  - 256
  utd: 1
  n_step: 1
  _target_: asymq.agents.deterministic.DeterministicAgent
  name: ddpg
  num_critics: 1
  target: min
  policy_frequency: 2
  exploration_noise: 0.1
  policy_noise: 0.0
  noise_clip: 0.0
loss:
  _target_: asymq.losses.SMSE
  name: smse
  T: 20
  clip: 2
env:
  family: mujoco
  actions: continuous
  num_envs: 1
  version: v4
  total_steps: 1000000
  name: ant
  id: Ant-v4
  mbpo_target_entropy: -4
