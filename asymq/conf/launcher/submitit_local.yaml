# @package _global_
# Jobs as local subprocesses through submitit (hydra-submitit-launcher).
defaults:
  - override /hydra/launcher: submitit_local
