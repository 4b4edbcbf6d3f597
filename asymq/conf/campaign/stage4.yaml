# @package _global_
# Results stage 4: MinAtar Breakout, DQN with MSE and with SMSE at Table 4's T = 20, seeds 1-5, 1M
# steps each: short of the MinAtar paper's 5M frames, whose hyperparameters the paper used (paper
# Table 4: DQN 17.15 +- 0.94, DQN+SMSE 17.53 +- 2.28).
# Run: scripts/campaign.sh stage4
defaults:
  - _base

env: {total_steps: 1000000}

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage4
  sweeper:
    params:
      env: minatar_breakout
      algo: dqn
      seed: "1,2,3,4,5"
    grids:
      - {loss: mse}
      - {loss: smse, loss.T: 20}
