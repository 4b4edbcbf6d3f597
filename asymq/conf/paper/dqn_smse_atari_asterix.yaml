# @package _global_
# Paper Table 3: best DQN+SMSE temperature on atari_asterix.
loss:
  T: 10
