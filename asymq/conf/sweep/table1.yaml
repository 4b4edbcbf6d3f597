# @package _global_
# Paper Table 1: the nine methods on the six MuJoCo envs, 5 seeds (270 runs), at Table 2's
# temperatures (conf/paper/; L̂1 uses DDPG+SMSE's, SMSE* starts from loss.T).
# Run: python -m asymq sweep=table1 [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/table1          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: "hopper,walker2d,halfcheetah,ant,humanoid,swimmer"
      seed: "1,2,3,4,5"
    grids:
      - algo: "ddpg,td3,sac_d,sac_s"
        loss: mse
      - algo: "ddpg,sac_s"
        loss: smse
      - algo: ddpg
        loss: "smse_star,l1,l2"
