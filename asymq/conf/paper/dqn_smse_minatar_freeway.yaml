# @package _global_
# Paper Table 4: best DQN+SMSE temperature on minatar_freeway.
loss:
  T: 20
