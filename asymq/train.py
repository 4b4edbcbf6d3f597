"""Build everything from run configs and train them: a lone run, or a population of runs that
differ only in seed and loss (docs/design.md#data-path, #packing). Bad input fails here, in a second,
before any environment or network exists.
"""
from __future__ import annotations

import fcntl
import hashlib
import inspect
import logging
import math
import os
import shlex
import sys
import types
import typing
from pathlib import Path
from typing import TextIO

import numpy as np
import torch
from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from asymq import bias, checkpoint, envs
from asymq.config import covered, keys_where, option_value, options
from asymq.agents.base import Agent
from asymq.buffer import ReplayBuffer
from asymq.losses import CriticLoss, MixedLoss
from asymq.nets import PRECISIONS, set_precision
from asymq.recorder import (EMULATED_BF16, DamagedFile, Recorder, WandbUnreachable, cpu_name, native_bf16, read_summary,
                             wandb_key_problem)
from asymq.trainer import Trainer

log = logging.getLogger("asymq")


class ConfigError(ValueError):
    """Bad input, reported as one sentence that names the fix."""


# --- what a run directory already holds: the one policy for finished and failed runs ----------
# A finished run is never trained again: a lone run refuses (FinishedRun, exit 2), a sweep, a pack
# or a campaign skips it with FinishedRun.skipping. A run that failed says so with RunFailed.
class FinishedRun(ConfigError):
    """The run directory already holds a finished run."""

    def __init__(self, run_dir: Path, final_return: float | None) -> None:
        super().__init__(f"{run_dir} already holds a finished run; choose another hydra.run.dir "
                         f"(or delete that directory to redo it).")
        self.run_dir, self.final_return = run_dir, final_return
        self.skipping = f"skipping {run_dir}: it already holds a finished run"

    def __reduce__(self):  # pickled (the packed launcher's processes) with its own arguments
        return type(self), (self.run_dir, self.final_return)


class RunFailed(RuntimeError):
    """A run that failed while training (its summary.json says how)."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__(f"run failed; see {Path(run_dir) / 'summary.json'}")
        self.run_dir = run_dir

    def __reduce__(self):
        return type(self), (self.run_dir,)


def finished_run(run_dir: Path) -> FinishedRun | None:
    """The FinishedRun that ``run_dir`` holds, or None."""
    try:
        summary = read_summary(Path(run_dir))
    except DamagedFile as err:
        raise ConfigError(str(err)) from None
    if summary and summary.get("status") == "finished":
        return FinishedRun(Path(run_dir), summary.get("final_eval_return"))
    return None


# --- validation ------------------------------------------------------------------------------
def loss_params(loss_cfg: DictConfig) -> dict[str, float | None]:
    return {k: v for k, v in loss_cfg.items() if k not in ("_target_", "name")}


def resolve_device(device: str) -> torch.device:
    if device not in ("auto", "cpu", "cuda"):
        raise ConfigError(f"device must be auto, cpu or cuda (got {device}).")
    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but this machine has no usable CUDA GPU; use device=cpu or device=auto.")
    return torch.device("cuda" if device == "cuda" or (device == "auto" and torch.cuda.is_available()) else "cpu")


TRAINER_KEYS = ("learning_starts", "buffer_size", "batch_size", "utd")  # algo.* that the trainer and buffer read


def algo_kwargs(algo_cfg: DictConfig) -> dict:
    """The algo config's settings (without _target_ and the per-family tables), as Agent.check takes them."""
    algo = OmegaConf.to_container(algo_cfg, resolve=True)
    return {k: v for k, v in algo.items() if k not in ("_target_", "families")}


def agent_kwargs(algo_cfg: DictConfig) -> dict:
    """The agent's own constructor arguments: the algo settings but its name and TRAINER_KEYS."""
    return {k: v for k, v in algo_kwargs(algo_cfg).items() if k not in ("name", *TRAINER_KEYS)}


def _algo_class(name: str) -> type:
    """The agent class an algo config names (td3 inherits ddpg's, and so on)."""
    return get_class(str(option_value("algo", name, "_target_")))


def check_action_space(cfg: DictConfig, algo_cls: type) -> None:
    """Discrete algos on discrete envs only (and continuous on continuous), before anything else
    of the algo config is resolved."""
    wanted = "discrete" if algo_cls.discrete else "continuous"
    if cfg.env.actions == wanted:
        return
    algos = {"discrete": [], "continuous": []}
    for name in options("algo"):
        algos["discrete" if _algo_class(name).discrete else "continuous"].append(name)
    envs_of = {"discrete": [], "continuous": []}
    for name in options("env"):
        envs_of[option_value("env", name, "actions")].append(name)
    def short(names: list[str]) -> str:  # minatar_asterix, minatar_breakout, ... → minatar_*
        families = {n.split("_")[0] for n in names if sum(m.startswith(n.split("_")[0] + "_") for m in names) > 1}
        return ", ".join(sorted({f"{n.split('_')[0]}_*" if n.split("_")[0] in families else n for n in names}))

    raise ConfigError(
        f"algo={cfg.algo.name} needs {wanted} actions but env={cfg.env.name} has {cfg.env.actions} ones: "
        f"the discrete algos ({', '.join(algos['discrete'])}) fit {short(envs_of['discrete'])}; "
        f"the continuous ones ({', '.join(algos['continuous'])}) fit {short(envs_of['continuous'])}.")


def whole(cfg: DictConfig, key: str, low: int) -> int:
    """``cfg[key]`` as a whole number >= ``low``, or one sentence naming the key."""
    value = OmegaConf.select(cfg, key)
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
        raise ConfigError(f"{key} must be a whole number >= {low} (got {value}).")
    return value


def component_class(cfg: DictConfig, group: str, base: type) -> type:
    """The class ``<group>._target_`` names, which must be an asymq ``base`` subclass."""
    target = cfg[group].get("_target_")
    try:
        cls = get_class(str(target))
    except Exception:  # noqa: BLE001 - Hydra wraps import errors in several types
        cls = None
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise ConfigError(f"{group}._target_={target} is not an asymq {base.__name__} class; pick a file of "
                          f"conf/{group}/ with {group}=NAME instead of setting {group}._target_.")
    return cls


def settings_of(cls: type) -> list[str]:
    """The keyword arguments ``cls`` takes from its config (its own and its bases', torch's aside)."""
    built = ("self", "spec", "loss", "seeds", "device")  # supplied by the builder, not the config
    names = []
    for klass in cls.__mro__:
        if "__init__" in vars(klass) and not klass.__module__.startswith(("torch", "builtins")):
            for p in inspect.signature(vars(klass)["__init__"]).parameters.values():
                if p.kind == p.KEYWORD_ONLY or p.kind == p.POSITIONAL_OR_KEYWORD:
                    names += [] if p.name in built or p.name in names else [p.name]
    return names


def declared_types(cls: type) -> dict[str, object]:
    """The annotated type of each setting of ``cls``: from its and its bases' ``__init__``, then
    ``check``, whose annotations win (a loss is built from tensors but configured with numbers)."""
    hints: dict[str, object] = {}
    for method in ("__init__", "check"):
        for klass in reversed(cls.__mro__):
            fn = vars(klass).get(method)
            if fn is not None and not klass.__module__.startswith(("torch", "builtins")):
                try:
                    hints.update(typing.get_type_hints(getattr(fn, "__func__", fn)))
                except NameError:  # a type imported only for type checkers: those settings go unchecked
                    pass
    return hints


def fits(value: object, hint: object) -> bool:
    """Whether a config value is of an annotated type; types a config cannot hold pass unchecked."""
    if hint is float:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return False
        try:
            return not math.isnan(float(value))
        except OverflowError:  # a whole number past float's range (1e308)
            return False
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint in (bool, type(None)):
        return isinstance(value, hint)
    if hint is str:
        return True  # a string setting's check names the values it takes
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return any(fits(value, h) for h in typing.get_args(hint))
    if typing.get_origin(hint) is list:
        return isinstance(value, list) and all(fits(v, typing.get_args(hint)[0]) for v in value)
    return True


def described(hint: object) -> str:
    """An annotated type in words, as the error sentences name it."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join(described(h) for h in typing.get_args(hint))
    if typing.get_origin(hint) is list:
        return f"a list of {described(typing.get_args(hint)[0]).removeprefix('a ')}s"
    return {float: "a number", int: "a whole number", bool: "true or false", str: "a string",
            type(None): "null"}.get(hint, str(hint))


def shown(value: object) -> str:
    """A config value as the command line spells it (true, null)."""
    return "null" if value is None else str(value).lower() if isinstance(value, bool) else str(value)


def check_params(group: str, name: str, params: dict, cls: type, also: tuple[str, ...] = ()) -> None:
    """Every ``group.key`` must be a setting of ``cls`` (or in ``also``): a loss parameter a number or
    null, any other setting of the type its class annotates (``algo.lr=abc`` is one sentence, not a
    TypeError, and ``algo.gamma=true`` is no number)."""
    accepted = settings_of(cls) + list(also)
    types_of = {key: float | None for key in params} if group == "loss" else declared_types(cls)
    for key, value in params.items():
        if key not in accepted and key != "name":
            have = f"its settings: {', '.join(accepted)}" if accepted else "it has no settings"
            raise ConfigError(f"{group}.{key} is not a setting of {group}={name} ({have}); "
                              f"remove it or correct its name.")
        if key in types_of and not fits(value, types_of[key]):
            raise ConfigError(f"{group}.{key} must be {described(types_of[key])} (got {shown(value)}).")


def validate(cfg: DictConfig) -> None:
    """Every check that needs only the config; raises ConfigError."""
    whole(cfg, "seed", 0)  # numpy's seed sequences take no negative seeds
    whole(cfg, "total_steps", 1)
    loss_cls, algo_cls = component_class(cfg, "loss", CriticLoss), component_class(cfg, "algo", Agent)
    check_action_space(cfg, algo_cls)  # before the algo config resolves its per-family keys
    check_params("loss", cfg.loss.name, loss_params(cfg.loss), loss_cls)
    check_params("algo", cfg.algo.name, algo_kwargs(cfg.algo), algo_cls, also=TRAINER_KEYS)
    try:
        loss_cls.check(**loss_params(cfg.loss))
        algo_cls.check(**algo_kwargs(cfg.algo))
        envs.check(cfg.env)
        bias.check(cfg)
    except (ValueError, ImportError) as err:
        raise ConfigError(str(err)) from None
    if not (isinstance(cfg.env.num_envs, int) and cfg.env.num_envs >= 1):
        raise ConfigError(f"env.num_envs must be a whole number >= 1 (got {cfg.env.num_envs}).")
    if int(cfg.total_steps) % int(cfg.env.num_envs):
        raise ConfigError(f"total_steps ({cfg.total_steps}) must be a multiple of env.num_envs "
                          f"({cfg.env.num_envs}): every step moves all of a run's envs.")
    if not int(cfg.total_steps) > int(cfg.algo.learning_starts):
        raise ConfigError(f"total_steps ({cfg.total_steps}) must exceed algo.learning_starts "
                          f"({cfg.algo.learning_starts}): raise total_steps or lower algo.learning_starts.")
    for key in ("eval_every", "eval_episodes", "checkpoint_every", "log_every", "threads"):
        whole(cfg, key, 1)
    whole(cfg, "eval_video_every", 0)
    if cfg.precision not in PRECISIONS:
        raise ConfigError(f"precision must be {' or '.join(PRECISIONS)} (got {cfg.precision}).")
    if cfg.wandb.mode not in ("disabled", "offline", "online"):
        raise ConfigError(f"wandb.mode must be disabled, offline or online (got {cfg.wandb.mode}).")
    sentence = wandb_key_problem(cfg.wandb.mode)
    if sentence:
        raise ConfigError(sentence)
    resolve_device(cfg.device)


def shape_key(cfg: DictConfig) -> dict:
    """What members of one population must share: everything but the seed and the loss (any loss
    and any loss parameters mix in one population)."""
    c = OmegaConf.to_container(cfg, resolve=True)
    c.pop("seed")
    c.pop("loss")
    return c


def check_population(cfgs: list[DictConfig]) -> None:
    first = shape_key(cfgs[0])
    for cfg in cfgs[1:]:
        other = shape_key(cfg)
        if other != first:
            keys = sorted(k for k in set(first) | set(other) if first.get(k) != other.get(k))
            raise ConfigError(f"runs in one population may differ only in seed and loss, "
                              f"not in {', '.join(keys)}; train them separately.")


def config_diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    keys = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            keys += config_diff(va, vb, f"{prefix}{k}.")
        elif va != vb:
            keys.append(prefix + k)
    return keys


CSV_FILES = ("train.csv", "eval.csv", "bias.csv")


def holds_nothing(run_dir: Path) -> bool:
    """No checkpoint and no logged row (a CSV holds at most its header): a start that failed
    before it trained anything."""
    return not checkpoint.exists(run_dir) and not any(
        len((run_dir / n).read_text().splitlines()) > 1 for n in CSV_FILES if (run_dir / n).exists())


def check_run_dir(cfg: DictConfig, run_dir: Path) -> bool:
    """True when ``run_dir`` holds a checkpoint to resume. Refuses a finished run and a directory
    whose run has other settings, so nothing already written is overwritten; a directory with the
    same settings and no checkpoint (killed before its first one) starts over."""
    done = finished_run(run_dir)
    if done:
        raise done
    saved = run_dir / ".hydra" / "config.yaml"
    if saved.exists():
        try:
            old = OmegaConf.to_container(OmegaConf.load(saved), resolve=True)
            if not isinstance(old, dict):
                raise ValueError("not a mapping of settings")
        except Exception as err:  # noqa: BLE001 - yaml's and OmegaConf's errors have many types
            raise ConfigError(f"{saved} is damaged ({(str(err).splitlines() or [type(err).__name__])[0]}); it records the "
                              "settings a resume must match: restore it from a copy, or choose another "
                              "hydra.run.dir.") from None
        new = OmegaConf.to_container(cfg, resolve=True)
        for key in keys_where("resume"):
            old.pop(key, None), new.pop(key, None)
        diff = config_diff(old, new)
        if diff and holds_nothing(run_dir):
            log.warning("%s held a start with other settings (%s) that logged nothing; starting over there with "
                        "the new settings", run_dir, ", ".join(diff))
            for name in (".hydra/config.yaml", ".hydra/overrides.yaml", ".hydra/hydra.yaml", *CSV_FILES, "summary.json"):
                (run_dir / name).unlink(missing_ok=True)
            return False
        if diff:
            raise ConfigError(f"{run_dir} holds a run with other settings ({', '.join(diff)}); resume it "
                              f"with the same overrides or choose another hydra.run.dir.")
    return saved.exists() and checkpoint.exists(run_dir)


def lock_run_dir(run_dir: Path) -> TextIO:
    """Hold an exclusive lock on ``run_dir`` while training (released when the process dies)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / ".lock"
    while True:
        handle = open(path, "a")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            raise ConfigError(f"another process is training in {run_dir}; wait for it or choose another "
                              f"hydra.run.dir.") from None
        try:  # the holder we waited on may have removed the file: lock the one now at the path
            if os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino:
                return handle
        except FileNotFoundError:
            pass
        handle.close()


def unlock_run_dir(handle: TextIO) -> None:
    """Release a run dir's lock and remove its file (nothing is left behind)."""
    Path(handle.name).unlink(missing_ok=True)
    handle.close()


# --- building --------------------------------------------------------------------------------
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
    return ReplayBuffer(members, capacity, spec.obs_shape, spec.act_shape, device, obs_dtype=obs_dtype,
                        act_dtype=torch.long if spec.n_actions else torch.float32, envs_per_member=N,
                        frame_stack=spec.obs_shape[0] if cfg.env.family == "atari" else 1)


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
            log.warning("precision=bf16 gains no speed here: %s. precision=fp32 trains faster on this machine.",
                        EMULATED_BF16.format(cpu=cpu_name()))
    else:
        torch.set_float32_matmul_precision("high")


def member_info(cfg: DictConfig, device: torch.device, members: int) -> dict:
    return {"algo": cfg.algo.name, "loss": cfg.loss.name, "env": cfg.env.name, "env_id": cfg.env.id,
            "seed": int(cfg.seed), "precision": cfg.precision, "total_steps": int(cfg.total_steps),
            "device": str(device), "members": members, "slurm_job_id": slurm_job_id()}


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
    in_name = lambda k: k in ("algo", "loss", "env") or k.startswith("loss.")  # noqa: E731 - already named above
    extra = sorted(o for o, k in keys if not covered(k, keys_where("wandb_group")) and not in_name(k))
    name = ",".join([name, *extra])
    return name if len(name) <= 128 else name[:111] + "~" + hashlib.sha1(name.encode()).hexdigest()[:16]


def save_hydra_files(cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None,
                     hydra_cfg: DictConfig | None = None) -> None:
    """The run's composed config (resolved), as Hydra would write it; left alone when present."""
    hydra_dir = run_dir / ".hydra"
    hydra_dir.mkdir(parents=True, exist_ok=True)
    if not (hydra_dir / "config.yaml").exists():
        OmegaConf.save(cfg, hydra_dir / "config.yaml", resolve=True)
        if overrides is not None:
            OmegaConf.save(OmegaConf.create(list(overrides)), hydra_dir / "overrides.yaml")
        if hydra_cfg is not None:
            OmegaConf.save(OmegaConf.create({"hydra": hydra_cfg}), hydra_dir / "hydra.yaml")


def resume_command(run_dirs: list[Path], overrides: list[list[str]] | None, hydra_cfg: DictConfig | None) -> str:
    """The exact command that resumes ``run_dirs``: the command line that started them (or, from
    Python, their overrides), pinned to their directory — ``hydra.run.dir`` for a lone run,
    ``hydra.sweep.dir`` for a sweep's jobs (relaunching the sweep resumes the unfinished ones). A
    campaign's runs name the campaign runner's command instead ($ASYMQ_RESUME_COMMAND, set by
    asymq.campaign)."""
    campaign = os.environ.get("ASYMQ_RESUME_COMMAND")
    if campaign:
        return campaign
    sweep = hydra_cfg is not None and str(OmegaConf.select(hydra_cfg, "mode")) in ("MULTIRUN", "RunMode.MULTIRUN")
    from_cli = Path(sys.argv[0]).parts[-2:] == ("asymq", "__main__.py")
    args = sys.argv[1:] if from_cli else (["--multirun"] if sweep else []) + list((overrides or [[]])[0])
    args = [a for a in args if not a.lstrip("+~").startswith(("hydra.run.dir=", "hydra.sweep.dir="))]
    pin = (f"hydra.sweep.dir={os.path.abspath(str(hydra_cfg.sweep.dir))}" if sweep
           else f"hydra.run.dir={run_dirs[0].resolve()}")
    return shlex.join(["python", "-m", "asymq", *args, pin])


def train(cfgs: list[DictConfig], run_dirs: list[Path], overrides: list[list[str]] | None = None,
          hydra_cfgs: list[DictConfig] | None = None) -> list[float | None]:
    """Train ``cfgs`` as one population, member i writing into ``run_dirs[i]``; returns the final
    evaluation return of each member (None where it failed). Per member, and only from the CLI
    and the launchers: ``overrides``, its command-line overrides (the W&B group, the resume
    command), and ``hydra_cfgs``, the hydra node saved as its .hydra/hydra.yaml."""
    for cfg in cfgs:
        validate(cfg)
    check_population(cfgs)
    run_dirs = [Path(d) for d in run_dirs]
    locks: list[TextIO] = []
    try:
        for d in run_dirs:
            locks.append(lock_run_dir(d))
        return _train_locked(cfgs, run_dirs, overrides, hydra_cfgs)
    finally:  # released even when the run raises and its traceback lives on
        for handle in locks:
            unlock_run_dir(handle)


def _train_locked(cfgs: list[DictConfig], run_dirs: list[Path], overrides: list[list[str]] | None,
                  hydra_cfgs: list[DictConfig] | None) -> list[float | None]:
    resume = [check_run_dir(cfg, d) for cfg, d in zip(cfgs, run_dirs)]
    if any(resume) and not all(resume):
        raise ConfigError("some members of this population have checkpoints and some do not; train them separately.")
    for i, (cfg, d) in enumerate(zip(cfgs, run_dirs)):
        save_hydra_files(cfg, d, overrides[i] if overrides else None, hydra_cfgs[i] if hydra_cfgs else None)

    cfg = cfgs[0]
    device = resolve_device(cfg.device)
    set_numerics(cfg, device)
    seeds = [int(c.seed) for c in cfgs]
    states = None
    if all(resume):
        try:
            states, warnings = checkpoint.load_population(run_dirs)
        except checkpoint.Unreadable as err:
            raise ConfigError(str(err)) from None
        for line in warnings:
            log.warning("%s", line)
    if states and len({int(s["step"]) for s in states}) > 1:
        raise ConfigError("the members' checkpoints are at different steps; train them separately.")
    step = int(states[0]["step"]) if states else 0

    spec = envs.spec_of(cfg.env)
    if (spec.n_actions is not None) != (cfg.env.actions == "discrete"):
        kind = "discrete" if spec.n_actions is not None else "continuous"
        raise ConfigError(f"env.id={cfg.env.id} has {kind} actions, but env={cfg.env.name} is configured for "
                          f"{cfg.env.actions} ones; choose that env's own config (env=NAME) instead of setting env.id.")
    agent = make_agent(cfg, spec, build_loss([c.loss for c in cfgs]), seeds, device)
    try:
        buffer = make_buffer(cfg, spec, len(seeds), device)
    except ValueError as err:  # a capacity too small for one transition (algo.buffer_size)
        raise ConfigError(f"algo.buffer_size={cfg.algo.buffer_size} holds too few transitions ({err}); "
                          "raise algo.buffer_size.") from None
    try:
        more_logs = {"bias": bias.COLUMNS} if int(cfg.bias.points) else {}
        recorders = [Recorder(d, member_info(c, device, len(cfgs)), agent.extra_metrics, step,
                              OmegaConf.to_container(c.wandb), wandb_group(c, overrides[i] if overrides else None),
                              OmegaConf.to_container(c, resolve=True), more_logs,
                              saved_files=states[i].get("files") if states else None)
                     for i, (c, d) in enumerate(zip(cfgs, run_dirs))]
    except (DamagedFile, WandbUnreachable) as err:
        raise ConfigError(str(err)) from None
    trainer = Trainer(cfg, agent, buffer, recorders, run_dirs, seeds,
                      resume_command(run_dirs, overrides, hydra_cfgs[0] if hydra_cfgs else None), step)
    if states:
        trainer.load_checkpoints(states)
        log.info("resumed %d run(s) from step %d", len(cfgs), step)
    return trainer.run()
