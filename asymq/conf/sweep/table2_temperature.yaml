# @package _global_
# Paper Table 2: the MuJoCo temperature grid for DDPG+SMSE and SAC-S+SMSE, 5 seeds (300 runs).
# Run: python -m asymq sweep=table2_temperature [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/table2_temperature          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: "hopper,walker2d,halfcheetah,ant,humanoid,swimmer"
      seed: "1,2,3,4,5"
    grids:
      - algo: "ddpg,sac_s"
        loss: smse
        loss.T: "3,5,10,20,50"
