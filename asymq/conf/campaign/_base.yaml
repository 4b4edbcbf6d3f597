# @package _global_
# What every stage of the results campaign shares (scripts/campaign.sh; docs/results.md lists the
# stages). The run dirs live outside any work tree, at one fixed path per stage, so relaunching the
# same command resumes what is unfinished and skips what is finished.
defaults:
  - override /hydra/sweeper: union
  - override /launcher: packed

precision: fp32            # stages 1, 1b, 4; stages 2 and 3 set bf16 (stage1_bf16 passed the parity rule)
checkpoint_every: 50000    # at most 50k steps lost when the machine goes away

hydra:
  mode: MULTIRUN
