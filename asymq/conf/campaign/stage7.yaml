# @package _global_
# Results stage 7: DDPG with the paper's two other asymmetric losses (Eq 8), L̂1 and L̂2, on
# Hopper-v4, Walker2d-v4 and Ant-v4, seeds 1-5, 1M steps each (paper Table 1: L̂1 3.27 / 3.67 /
# 5.24, L̂2 3.34 / 4.26 / 4.98 x 10^3). L̂2 at T = 1.5 ("works for all environments", paper B.4).
# L̂1's temperature: the paper gives none; conf/paper/ borrows Table 2's DDPG+SMSE temperatures
# (Hopper 3, Walker2d 3, Ant 20), and the results page says so.
# Baselines: the DDPG+MSE arms of stage 1 (Hopper, fp32) and stage 5 (Ant, fp32). Stage 2's
# Walker2d MSE arm trained at bf16, so this stage trains a matching fp32 Walker2d DDPG+MSE arm: every
# comparison is between arms of one precision.
# Run: scripts/campaign.sh stage7
defaults:
  - _base

env: {total_steps: 1000000}

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage7
  sweeper:
    params:
      algo: ddpg
      seed: "1,2,3,4,5"
    grids:
      - {env: "hopper,walker2d,ant", loss: l1}
      - {env: "hopper,walker2d,ant", loss: l2, loss.T: 1.5}
      - {env: walker2d, loss: mse}
