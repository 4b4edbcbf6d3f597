# @package _global_
# Paper Table 3: best DQN+SMSE temperature on atari_road_runner.
loss:
  T: 10
