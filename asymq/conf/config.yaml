# asymq's primary config. Groups pick the algorithm, the loss and the environment; the
# optional `paper` file for the (algo, loss, env) triple sets the paper's defaults (Table 2's
# temperatures); anything typed on the command line wins over all of these.
defaults:
  - _self_
  - algo: ddpg
  - loss: smse
  - env: hopper
  - launcher: basic
  - optional paper: ${algo}_${loss}_${env}
  - sweep: null             # sweep=NAME runs a preset of conf/sweep/ (the paper's sweeps)
  - campaign: null          # campaign=STAGE: a stage of the results campaign (conf/campaign/, scripts/campaign.sh)
  - debug: null             # debug=tiny: a run of seconds, to try things (conf/debug/)
  - override hydra/sweeper: union   # every --multirun: checks every job before the first starts

seed: 1
device: auto              # auto | cpu | cuda
total_steps: ${env.total_steps}   # environment transitions per run; per-env budgets in conf/env
eval_every: ${families.${env.family}.eval_every}        # env steps between evaluations
eval_episodes: ${families.${env.family}.eval_episodes}  # episodes per evaluation, each on its own env and seed
families:                 # the evaluation protocol of the code the paper ran, per env family
  mujoco:                 # paper B.2: every 5,000 steps (the TD3 paper's protocol), "10 different random seeds"
    eval_every: 5000
    eval_episodes: 10
  classic:                # Pendulum, CartPole: as MuJoCo
    eval_every: 5000
    eval_episodes: 10
  minatar:                # the paper ran CleanRL's dqn.py, which evaluates only once, after training (10 episodes,
    eval_every: 100000    # cleanrl_utils/evals/dqn_eval.py) and logs training returns (train.csv's episode_return);
    eval_episodes: 10     # asymq adds 10 such episodes every 100k steps: 50 points over MinAtar's 5M
  atari:                  # Tianshou atari_dqn.py: one test per epoch (step_per_epoch 100,000) of
    eval_every: 100000    # test_num = 10 episodes, ε = eps_test
    eval_episodes: 10
eval_video_every: 0       # every this many evaluations, record evaluation episode 0 as videos/eval_<step>.mp4
                          # (and log it to W&B); 0: never. MuJoCo renders in software here, ~0.2 s per frame
checkpoint_every: 100000  # env steps between checkpoints (the buffer is in them)
log_every: 1000           # env steps per train.csv row
precision: fp32           # fp32 | bf16. bf16: every matmul and convolution runs in bf16, accumulating in
                          # fp32, on the CPU's matrix units (AMX/AVX-512 BF16) or a GPU's tensor cores; the
                          # weights, Adam's state, TD targets, losses (SMSE's weights, EBR, SMSE*'s T), Polyak
                          # averaging and all logged numbers stay fp32. The output layers stay fp32 too (the
                          # scalar Q heads, the actors' heads, DQN's Q head): Q ~ 300 in bf16 has a resolution
                          # near 1, the size of a TD error. fp32 on CUDA lets matmuls use TF32
                          # (torch.set_float32_matmul_precision("high")); on CPU, fp32 is IEEE fp32 with
                          # denormals flushed to zero. docs/benchmarks.md#precision: the parity result.
threads: 1                # torch intra-op threads on CPU: 1 suits sweeps (one process per core); a lone run
                          # on an idle machine is faster with threads=2 (docs/benchmarks.md#threads)

bias:                     # estimation bias Q_pred − Q_true during training (paper Algorithm 2, Fig 3; asymq/bias.py)
  points: 0               # measurements, evenly spaced over training; the paper (and sweep=fig3_bias) uses 20.
                          # Off by default: at the settings below one Hopper point simulates up to 5M steps (docs/benchmarks.md)
  source: fresh           # fresh: explore bias.transitions steps anew | replay: sample the training transitions
  noise: 0.1              # exploration noise of the fresh buffer, × action scale (discrete: ε)
  transitions: 20000      # steps explored into the fresh buffer (MinAtar/Atari: steps of on-trajectory play)
  pairs: 10000            # state-action pairs per measurement
  horizon: 500            # Monte-Carlo returns cut after this many steps
  rollouts: 3             # Monte-Carlo rollouts per pair (one when policy and simulator are deterministic)
  envs: 64                # simulators per member stepped together; ~1 MB of memory each

wandb:
  mode: disabled          # disabled | offline | online (offline needs no account or network)
  project: asymq
  entity: null

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${algo.name}_${loss.name}_${env.name}_s${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${asymq_dirname:${hydra.job.override_dirname}}   # named from the overrides (shortened past 200 bytes)
  job:
    config:
      override_dirname:
        # what does not name a run (asymq/config.py NOT_EXPERIMENT, "dirname"; tests/test_config.py checks)
        exclude_keys: [device, threads, wandb.mode, wandb.project, wandb.entity, eval_video_every, sweep, campaign, debug,
                       launcher]
  help:                   # --help: asymq/__main__.py prints the groups' choices first
    template: |-
      == The config of this command (set any key with KEY=VALUE) ==
      $CONFIG
  output_subdir: null     # asymq writes .hydra/ itself, after checking it overwrites nothing
