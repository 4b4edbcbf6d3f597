# @package _global_
# Paper Table 2: best DDPG+SMSE temperature on humanoid (the paper ran -v3).
loss:
  T: 20
