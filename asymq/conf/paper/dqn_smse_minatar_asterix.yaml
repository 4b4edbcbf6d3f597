# @package _global_
# Paper Table 4: best DQN+SMSE temperature on minatar_asterix.
loss:
  T: 1
