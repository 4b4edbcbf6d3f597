# @package _global_
# Results stage 2: Walker2d-v4, DDPG with MSE and with SMSE at T = 3 (paper Table 2), seeds 1-5,
# 1M steps each (paper Table 1: 1.67 -> 4.15 x 10^3).
# Trained at bf16: stage1_bf16 passed the learning-parity rule at 1M steps (bf16 3261 +- 146
# against fp32 3263 +- 168 on Hopper, docs/results.md#precision-does-bf16-learn-as-fp32).
# Run: scripts/campaign.sh stage2
defaults:
  - _base

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage2
  sweeper:
    params:
      env: walker2d
      algo: ddpg
      seed: "1,2,3,4,5"
      precision: bf16
    grids:
      - {loss: mse}
      - {loss: smse, loss.T: 3}
