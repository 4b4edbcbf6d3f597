# @package _global_
# Results stage 8: HalfCheetah-v4 and Swimmer-v4, DDPG with MSE and with SMSE at Table 2's T = 50,
# seeds 1-5, 1M steps each (paper Table 1: HalfCheetah 11.2 -> 10.2 x 10^3, Swimmer 0.147 -> 0.143 x
# 10^3). The paper's own null result: SMSE does not help there, and a framework that reproduces only
# gains proves little; this stage checks that asymq makes none up.
# Trained at fp32, as stages 5-7.
# Run: scripts/campaign.sh stage8
defaults:
  - _base

env: {total_steps: 1000000}

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage8
  sweeper:
    params:
      algo: ddpg
      env: "halfcheetah,swimmer"
      seed: "1,2,3,4,5"
    grids:
      - {loss: mse}
      - {loss: smse, loss.T: 50}
