# @package _global_
# Paper Table 4: best DQN+SMSE temperature on minatar_space_invaders.
loss:
  T: 1
