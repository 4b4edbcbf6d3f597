# TD3 (CleanRL's td3_continuous_action.py): two critics, min target, target-policy smoothing,
# delayed actor. Same class as DDPG; only these knobs differ.
defaults:
  - ddpg
  - _self_
name: td3
num_critics: 2
target: min
policy_noise: 0.2         # scaled by action_scale, as in CleanRL
noise_clip: 0.5
