# @package _global_
# Results stage 5: Ant-v4, DDPG with MSE and with SMSE at Table 2's T = 20, and TD3 with MSE, seeds
# 1-5, 1M steps each (the env's default budget is 1.5M; paper Table 1: DDPG 1.29 -> 5.66, TD3 5.37
# x 10^3). Seeds 1 and 2 of every arm measure estimation bias (Fig 3b) at 10 points over 1,000
# pairs, as stage 1 does.
# Trained at fp32: the bf16 parity arm (stage1_bf16) measured DDPG on Hopper only, on native bf16.
# Run: scripts/campaign.sh stage5
defaults:
  - _base

env: {total_steps: 1000000}

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage5
  sweeper:
    params:
      env: ant
    grids:
      - {algo: ddpg, loss: mse, seed: "1,2", bias.points: 10, bias.pairs: 1000}
      - {algo: ddpg, loss: smse, loss.T: 20, seed: "1,2", bias.points: 10, bias.pairs: 1000}
      - {algo: td3, loss: mse, seed: "1,2", bias.points: 10, bias.pairs: 1000}
      - {algo: ddpg, loss: mse, seed: "3,4,5"}
      - {algo: ddpg, loss: smse, loss.T: 20, seed: "3,4,5"}
      - {algo: td3, loss: mse, seed: "3,4,5"}
