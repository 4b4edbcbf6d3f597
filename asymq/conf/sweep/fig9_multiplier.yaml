# @package _global_
# Paper Fig 9: three multipliers for DDPG+SMSE* on Ant, 3 seeds. The paper does not print its
# values; these span two orders of magnitude around our default 1.01.
# Run: python -m asymq sweep=fig9_multiplier [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/fig9_multiplier          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: ant
      seed: "1,2,3"
    grids:
      - algo: ddpg
        loss: smse_star
        loss.multiplier: "1.001,1.01,1.1"
