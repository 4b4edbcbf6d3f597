# @package _global_
# launcher=slurm with packing: the sweep's jobs that differ only in seed and loss (any loss, any parameters) are
# grouped into populations of at most max_members, and each population is ONE SLURM job (a job
# array per sweep) training all its members in one process; every job keeps its own run
# directory. A requeued job (preemption, scontrol requeue, timeout) reruns its pack, which
# resumes every member from its checkpoint. Cluster specifics go in conf/local/slurm.yaml, as
# for launcher=slurm.
defaults:
  - optional /local: slurm
  - override /hydra/launcher: packed_slurm

hydra:
  launcher:
    max_members: 10            # most runs per SLURM job
    timeout_min: 1440          # 24 h per job; longer runs are requeued and resume
    cpus_per_task: 1           # one thread trains the whole pack (threads=1)
    gpus_per_node: 0           # 1 for device=cuda (a GPU is where packs pay most)
    mem_gb: 16                 # up to 10 members' buffers (a 1M-step Humanoid buffer is ~1.6 GB)
    partition: null
    account: null
    array_parallelism: 256
    max_num_timeout: 20
    setup: null
