# @package _global_
# Paper B.4: DDPG+L̂2 over T in {1.2, 1.5, 2.0} on the six MuJoCo envs, 5 seeds (90 runs).
# Run: python -m asymq sweep=l2_grid [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/l2_grid          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: "hopper,walker2d,halfcheetah,ant,humanoid,swimmer"
      seed: "1,2,3,4,5"
    grids:
      - algo: ddpg
        loss: l2
        loss.T: "1.2,1.5,2.0"
