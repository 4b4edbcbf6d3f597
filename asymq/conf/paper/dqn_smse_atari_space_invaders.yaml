# @package _global_
# Paper Table 3: best DQN+SMSE temperature on atari_space_invaders.
loss:
  T: 1
