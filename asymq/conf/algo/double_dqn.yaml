# DoubleDQN (van Hasselt et al. 2016): DQN whose target evaluates the online net's argmax with the
# target net. Note: Tianshou's "DQN" (what the paper's Atari runs used) is double by default
# (is_double=True); asymq's dqn is the plain max, this file the double one.
defaults:
  - dqn
  - _self_
name: double_dqn
target: double
