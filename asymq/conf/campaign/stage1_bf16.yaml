# @package _global_
# Results stage 1, bf16: Hopper-v4, DDPG with SMSE at T = 3 as in stage 1 but in bf16, seeds 1-5,
# 1M steps each. The learning-parity test at the campaign's budget (the speed work's 200k-step test
# was too short to decide): its verdict against stage 1's fp32 arm sets the precision of stages 2
# and 3 (docs/benchmarks.md#precision). Stage 1b stays at fp32 beside stage 1.
# Run: scripts/campaign.sh stage1_bf16
defaults:
  - _base

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage1_bf16
  sweeper:
    params:
      env: hopper
      algo: ddpg
      loss: smse
      loss.T: 3
      precision: bf16
      seed: "1,2,3,4,5"
