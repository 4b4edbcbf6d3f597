# @package _global_
# Paper Table 3: best DQN+SMSE temperature on atari_seaquest.
loss:
  T: 1
