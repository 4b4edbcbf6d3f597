# AVG (the ensemble-average baseline of REDQ's paper, q_target_mode "ave"): REDQ's setting with the
# target averaged over all N target critics.
defaults:
  - redq
  - _self_
name: avg
target: mean
