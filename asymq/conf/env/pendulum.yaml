# Pendulum-v1 (classic control): the small test env; not in the paper.
name: pendulum
family: classic
actions: continuous
num_envs: 1
version: v1
id: Pendulum-${.version}
total_steps: 30000    # our choice: DDPG/TD3/SAC reach about -200 well within this
