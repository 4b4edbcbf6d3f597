# CartPole-v1 (classic control): the small test env for the discrete algorithms; not in the paper.
name: cartpole
family: classic
actions: discrete
num_envs: 1
version: v1
id: CartPole-${.version}
total_steps: 500000    # CleanRL dqn.py's budget
eval_epsilon: 0.0      # greedy evaluation
max_episode_steps: null    # gymnasium's TimeLimit of 500 applies
