# DDPG: the paper uses Fujimoto et al.'s DDPG variant via CleanRL's ddpg_continuous_action.py
# (appendix B.2). One critic, no target-policy smoothing.
_target_: asymq.agents.deterministic.DeterministicAgent
name: ddpg
num_critics: 1
target: min               # reduction over target critics: min | mean (no effect with one critic)
policy_frequency: 2       # actor + target updates every 2 env steps: the CleanRL commit the paper
                          # cites (eba6452) used 2; Fujimoto's own DDPG used 1
exploration_noise: 0.1    # N(0, 0.1·action_scale), clipped to the action bounds
policy_noise: 0.0         # target-policy smoothing (TD3); off
noise_clip: 0.0
learning_starts: 25000    # paper B.2: 25,000 start steps for all algorithms (uniform random actions)
buffer_size: 1000000
batch_size: 256
gamma: 0.99
tau: 0.005
lr: 3.0e-4                # paper B.2: 3e-4 for actor and critic
hidden: [256, 256]
utd: 1                   # critic updates per env step
n_step: 1                 # n-step returns (1: plain TD)
