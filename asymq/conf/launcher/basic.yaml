# @package _global_
# Run jobs one after another in this process (Hydra's basic launcher).
defaults:
  - override /hydra/launcher: basic
