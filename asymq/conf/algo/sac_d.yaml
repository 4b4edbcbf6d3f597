# SAC-D: SAC with two critics and the clipped double-Q min target (paper §5.1).
defaults:
  - sac_s
  - _self_
name: sac_d
num_critics: 2
target: min
