# @package _global_
# Paper Fig 8: SMSE's clip c in {2, 3, 5, 10} and no clip, DDPG+SMSE at T=3 on Walker2d, 5 seeds.
# Run: python -m asymq sweep=fig8_clip [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/fig8_clip          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: walker2d
      seed: "1,2,3,4,5"
    grids:
      - algo: ddpg
        loss: smse
        loss.T: 3
        loss.clip: "2,3,5,10,null"
