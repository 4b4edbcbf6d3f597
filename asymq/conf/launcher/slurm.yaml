# @package _global_
# SLURM through hydra-submitit-launcher 1.2.0: one job per run (a job array per sweep). A job that
# is requeued (preemption, scontrol requeue, timeout) restarts in the same run directory, named
# from its overrides, and resumes from its checkpoint. Cluster specifics (partition, account,
# setup lines) go in conf/local/slurm.yaml — git-ignored; see conf/local/slurm.yaml.example.
defaults:
  - optional /local: slurm
  - override /hydra/launcher: submitit_slurm

hydra:
  launcher:
    timeout_min: 1440          # 24 h per job; longer runs are requeued and resume
    cpus_per_task: 1           # one CPU thread per run (threads=1); raise with threads
    gpus_per_node: 0           # 1 for device=cuda
    mem_gb: 4                  # a 1M-step Humanoid buffer is ~1.6 GB
    partition: null
    account: null
    array_parallelism: 256     # most jobs of the array running at once
    max_num_timeout: 20        # requeues after a timeout before submitit gives up
    setup: null                # shell lines before the job starts, e.g. ["module load cuda"]
