# @package _global_
# Paper Table 2: best DDPG+SMSE temperature on walker2d (the paper ran -v3).
loss:
  T: 3
