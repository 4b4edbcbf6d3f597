# @package _global_
# A campaign stage small enough to try the runner on a laptop in a minute (and the one its tests
# run): Pendulum, DDPG with MSE and with SMSE, seeds 1 and 2, 2,000 steps, checkpoints every 400,
# 64-64 networks.
# Run: scripts/campaign.sh tiny
defaults:
  - _base

env: {total_steps: 2000}
algo: {learning_starts: 200, hidden: [64, 64]}
eval_every: 400
eval_episodes: 2
checkpoint_every: 400

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/tiny
  sweeper:
    params:
      env: pendulum
      algo: ddpg
      seed: "1,2"
    grids:
      - {loss: mse}
      - {loss: smse, loss.T: 3}
