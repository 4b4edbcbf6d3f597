"""Config → the parts of a run: the device, the process-wide numerics, the loss (one object for a
whole population), the agent, the replay buffer and each member's recorder. Nothing here checks
a value: asymq/checks.py has done that before anything is built."""

from __future__ import annotations

import hashlib
import logging
import math
import os

import numpy as np
import torch
from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from asymq import bias, envs
from asymq.buffer import ReplayBuffer
from asymq.checks import check_device
from asymq.config import ConfigError, agent_kwargs, covered, keys_where, loss_params
from asymq.losses import CriticLoss, MixedLoss
from asymq.machine import EMULATED_BF16, cpu_name, native_bf16
from asymq.nets import set_precision
from asymq.recorder import DamagedFile, Recorder, WandbUnreachable
from asymq.rundir import Member

log = logging.getLogger("asymq")


def resolve_device(device: str) -> torch.device:
    """The torch device ``device`` (auto, cpu or cuda) names here; ConfigError where it can't be had."""
    check_device(device)
    return torch.device("cuda" if device == "cuda" or (device == "auto" and torch.cuda.is_available()) else "cpu")


def build_loss(loss_cfgs: list[DictConfig]) -> CriticLoss:
    """One loss object for the population: each parameter becomes a per-member tensor [E]. A
    population of several losses gets a MixedLoss of one branch per loss class (in order of
    appearance), each over all members; members of other classes lend it its first member's
    parameters."""
    targets = list(dict.fromkeys(str(c._target_) for c in loss_cfgs))
    branches = []
    for target in targets:
        own = [loss_params(c) for c in loss_cfgs if c._target_ == target]
        params = [loss_params(c) if c._target_ == target else own[0] for c in loss_cfgs]
        tensors = {k: torch.tensor([math.inf if p[k] is None else float(p[k]) for p in params]) for k in own[0]}
        branches.append(get_class(target)(**tensors))
    if len(branches) == 1:
        return branches[0]
    return MixedLoss(branches, torch.tensor([targets.index(str(c._target_)) for c in loss_cfgs]))


def make_buffer(cfg: DictConfig, spec: envs.EnvSpec, members: int, device: torch.device) -> ReplayBuffer:
    """The replay buffer for ``cfg``: algo.buffer_size rows per member (fewer when the run is
    shorter), frames stored once, actions as integers for discrete envs."""
    N = int(cfg.env.num_envs)
    capacity = min(int(cfg.algo.buffer_size), 2 * int(cfg.total_steps) + 16 * N)
    obs_dtype = torch.float32 if np.issubdtype(spec.obs_dtype, np.floating) else getattr(torch, str(spec.obs_dtype))
    try:
        return ReplayBuffer(
            members,
            capacity,
            spec.obs_shape,
            spec.act_shape,
            device,
            obs_dtype=obs_dtype,
            act_dtype=torch.long if spec.n_actions else torch.float32,
            envs_per_member=N,
            frame_stack=spec.obs_shape[0] if cfg.env.family == "atari" else 1,
        )
    except ValueError as err:  # a capacity too small for one transition (algo.buffer_size)
        raise ConfigError(
            f"algo.buffer_size={cfg.algo.buffer_size} holds too few transitions ({err}); raise algo.buffer_size."
        ) from None


def make_agent(cfg: DictConfig, spec: envs.EnvSpec, loss: CriticLoss, seeds: list[int], device: torch.device):
    agent = get_class(cfg.algo._target_)(**agent_kwargs(cfg.algo), spec=spec, loss=loss, seeds=seeds, device=device)
    set_precision(agent, cfg.precision)
    return agent


def set_numerics(cfg: DictConfig, device: torch.device) -> None:
    """Process-wide settings of the run (config.yaml's ``precision`` and ``threads``): intra-op
    threads; on CPU, denormals flushed to zero (Adam's second moments of dead units decay into
    denormals, which x86 handles slowly), and a warning where bf16 is asked of a CPU without bf16
    instructions; on CUDA, TF32 for fp32 matmuls."""
    torch.set_num_threads(int(cfg.threads))
    if device.type == "cpu":
        torch.set_flush_denormal(True)
        if cfg.precision == "bf16" and native_bf16() is False:
            log.warning(
                "precision=bf16 gains no speed here: %s. precision=fp32 trains faster on this machine.",
                EMULATED_BF16.format(cpu=cpu_name()),
            )
    else:
        torch.set_float32_matmul_precision("high")


def member_info(cfg: DictConfig, device: torch.device, members: int) -> dict:
    return {
        "algo": cfg.algo.name,
        "loss": cfg.loss.name,
        "env": cfg.env.name,
        "env_id": cfg.env.id,
        "seed": int(cfg.seed),
        "precision": cfg.precision,
        "total_steps": int(cfg.total_steps),
        "device": str(device),
        "members": members,
        "slurm_job_id": slurm_job_id(),
    }


def slurm_job_id() -> str | None:
    """This job's id as scontrol and scancel take it (``<array>_<task>`` for a job-array task)."""
    array, task = os.environ.get("SLURM_ARRAY_JOB_ID"), os.environ.get("SLURM_ARRAY_TASK_ID")
    return f"{array}_{task}" if array and task else os.environ.get("SLURM_JOB_ID")


def wandb_group(cfg: DictConfig, overrides: list[str] | None = None) -> str:
    """W&B group: everything but the seed — env, algo, loss with its parameters, then the other
    overrides (W&B allows 128 characters; longer names end in a hash)."""
    params = ",".join(f"{k}={v}" for k, v in loss_params(cfg.loss).items())
    name = f"{cfg.env.id}/{cfg.algo.name}/{cfg.loss.name}" + (f"({params})" if params else "")
    keys = [(o, o.split("=")[0].lstrip("+~")) for o in overrides or []]
    in_name = lambda k: k in ("algo", "loss", "env") or k.startswith("loss.")
    extra = sorted(o for o, k in keys if not covered(k, keys_where("wandb_group")) and not in_name(k))
    name = ",".join([name, *extra])
    return name if len(name) <= 128 else name[:111] + "~" + hashlib.sha1(name.encode()).hexdigest()[:16]


def make_recorders(
    members: list[Member], agent, device: torch.device, step: int, saved_files: list[dict] | None
) -> list[Recorder]:
    """Each member's Recorder, resuming at ``step`` (``saved_files``: the CSV copies its checkpoint
    holds); a damaged summary.json or an unreachable W&B server is one ConfigError."""
    more_logs = {"bias": bias.COLUMNS} if int(members[0].cfg.bias.points) else {}
    try:
        return [
            Recorder(
                m.run_dir,
                member_info(m.cfg, device, len(members)),
                agent.extra_metrics,
                step,
                OmegaConf.to_container(m.cfg.wandb),
                wandb_group(m.cfg, m.overrides),
                OmegaConf.to_container(m.cfg, resolve=True),
                more_logs,
                saved_files=saved_files[i] if saved_files else None,
            )
            for i, m in enumerate(members)
        ]
    except (DamagedFile, WandbUnreachable) as err:
        raise ConfigError(str(err)) from None
