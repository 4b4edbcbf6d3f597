# @package _global_
# Results stage 6: Humanoid-v4, DDPG with MSE and with SMSE at Table 2's T = 20, and TD3 with MSE,
# seeds 1-5, 1M steps each (paper Table 1: DDPG 1.74 -> 5.16, TD3 5.34 x 10^3). Humanoid's 376-dim
# observations make each step costlier than Ant's.
# Trained at fp32: the bf16 parity arm (stage1_bf16) measured DDPG on Hopper only, and passes on the
# final return alone.
# Run: scripts/campaign.sh stage6
defaults:
  - _base

env: {total_steps: 1000000}

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage6
  sweeper:
    params:
      env: humanoid
      seed: "1,2,3,4,5"
    grids:
      - {algo: ddpg, loss: mse}
      - {algo: ddpg, loss: smse, loss.T: 20}
      - {algo: td3, loss: mse}
