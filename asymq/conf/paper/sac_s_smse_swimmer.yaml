# @package _global_
# Paper Table 2: best SAC-S+SMSE temperature on swimmer (the paper ran -v3).
loss:
  T: 10
