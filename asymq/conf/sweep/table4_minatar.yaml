# @package _global_
# Paper Table 4: DQN, DoubleDQN and DQN+SMSE over T in {0.5, 1, 5, 10, 20, 100} on the five MinAtar games, 5 seeds (200 runs).
# Run: python -m asymq sweep=table4_minatar [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/table4_minatar          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: "minatar_asterix,minatar_breakout,minatar_freeway,minatar_seaquest,minatar_space_invaders"
      seed: "1,2,3,4,5"
    grids:
      - algo: "dqn,double_dqn"
        loss: mse
      - algo: dqn
        loss: smse
        loss.T: "0.5,1,5,10,20,100"
