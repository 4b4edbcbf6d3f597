# @package _global_
# Paper Table 3: DQN, DoubleDQN and DQN+SMSE over T in {0.5, 1, 5, 10, 20, 100} on the seven Atari games, 5 seeds (280 runs).
# Run: python -m asymq sweep=table3_atari [overrides, e.g. launcher=slurm or seed=1]
defaults:
  - override /hydra/sweeper: union

hydra:
  mode: MULTIRUN
  sweep:
    dir: sweeps/table3_atari          # fixed: relaunching the same command completes the unfinished runs
  sweeper:
    params:
      env: "atari_breakout,atari_space_invaders,atari_seaquest,atari_road_runner,atari_beam_rider,atari_riverraid,atari_asterix"
      seed: "1,2,3,4,5"
    grids:
      - algo: "dqn,double_dqn"
        loss: mse
      - algo: dqn
        loss: smse
        loss.T: "0.5,1,5,10,20,100"
