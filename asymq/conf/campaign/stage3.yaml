# @package _global_
# Results stage 3: Hopper-v4, TD3 and SAC-S, each with MSE and with SMSE, seeds 1-5, 1M steps
# (paper Table 1: TD3 3.40, SAC-S 1.83 -> 3.21 x 10^3). SAC-S+SMSE uses Table 2's T = 5. The paper
# has no TD3+SMSE; it runs at DDPG's Hopper temperature, T = 3, and is reported without a paper
# number.
# Trained at bf16: stage1_bf16 passed the learning-parity rule at 1M steps (bf16 3261 +- 146
# against fp32 3263 +- 168 on Hopper, docs/results.md#precision-does-bf16-learn-as-fp32).
# That test ran DDPG; TD3 and SAC-S share its MLPs and its bf16 scheme (their output layers,
# SAC's mean and log-std heads among them, stay fp32), but their own parity is not measured.
# Run: scripts/campaign.sh stage3
defaults:
  - _base

hydra:
  sweep:
    dir: ${oc.env:ASYMQ_CAMPAIGN_DIR,${oc.env:HOME}/.cache/asymq/campaign}/stage3
  sweeper:
    params:
      env: hopper
      seed: "1,2,3,4,5"
      precision: bf16
    grids:
      - {algo: "td3,sac_s", loss: mse}
      - {algo: td3, loss: smse, loss.T: 3}
      - {algo: sac_s, loss: smse, loss.T: 5}
