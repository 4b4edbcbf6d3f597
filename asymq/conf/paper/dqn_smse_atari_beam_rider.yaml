# @package _global_
# Paper Table 3: best DQN+SMSE temperature on atari_beam_rider.
loss:
  T: 20
