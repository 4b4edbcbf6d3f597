"""The conf/ tree: composing run configs outside the CLI (tests, benchmarks, populations), the keys
that do not define an experiment, the groups' choices, and reading a run config's groups."""

from __future__ import annotations

import hashlib
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).parent / "conf"


class ConfigError(ValueError):
    """Bad input, reported as one sentence that names the fix."""


# The keys (top-level; a group such as ``wandb`` covers its sub-keys) that do not define an
# experiment, and where each may differ — the one table the rest derives from:
#   resume:      may change between a run and its resume (the saved config is compared without it)
#   report:      runs that differ only here are seeds of one group in the report
#   dirname:     left out of a sweep job's directory name (config.yaml's override_dirname.exclude_keys,
#                which tests/test_config.py checks against this table)
#   wandb_group: left out of the W&B group name
NOT_EXPERIMENT = {
    "seed": {"report", "wandb_group"},
    "device": {"resume", "report", "dirname", "wandb_group"},
    "threads": {"resume", "report", "dirname", "wandb_group"},
    "wandb": {"resume", "report", "dirname", "wandb_group"},
    "eval_video_every": {"resume", "report", "dirname", "wandb_group"},
    "checkpoint_every": {"resume", "report"},
    "log_every": {"resume", "report"},
    "families": {"resume", "report"},  # a lookup table: the keys it fills (eval_every, ...) are compared
    "bias": {"report", "wandb_group"},  # how estimation bias is measured, not how the agent trains
    "hydra": {"report", "wandb_group"},
    "sweep": {"dirname", "wandb_group"},  # config groups that only select presets
    "campaign": {"dirname", "wandb_group"},
    "debug": {"dirname", "wandb_group"},
    "launcher": {"dirname", "wandb_group"},
}


NAME_BYTES = 200  # a sweep job's directory name at most (file systems allow 255 bytes a name)


def short_dirname(name: str) -> str:
    """A sweep job's directory name from its overrides (``hydra.job.override_dirname``), kept under
    the file-system limit: a name longer than NAME_BYTES keeps its start and ends in a hash of the
    whole, so relaunching the same sweep finds the same directory (the full overrides are in its
    ``.hydra/overrides.yaml``). Registered as the ``asymq_dirname`` resolver."""
    raw = name.encode()
    if len(raw) <= NAME_BYTES:
        return name
    digest = hashlib.sha1(raw).hexdigest()[:16]
    head = raw[: NAME_BYTES - len(digest) - 1].decode(errors="ignore")
    return f"{head}~{digest}"


OmegaConf.register_new_resolver("asymq_dirname", short_dirname, replace=True)


def keys_where(use: str) -> tuple[str, ...]:
    """The NOT_EXPERIMENT keys with ``use`` (resume, report, dirname or wandb_group)."""
    return tuple(k for k, uses in NOT_EXPERIMENT.items() if use in uses)


def covered(name: str, keys: tuple[str, ...]) -> bool:
    """Whether the dotted key ``name`` is one of ``keys`` or below one of them."""
    return any(name == k or name.startswith(k + ".") for k in keys)


def options(group: str) -> list[str]:
    """The choices of a config group: its files, without the bases (``_*.yaml``) they build on."""
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml") if not p.stem.startswith("_"))


def option_value(group: str, name: str, key: str) -> object:
    """``key`` as ``conf/<group>/<name>.yaml`` sets it, or else the first of its bases (its defaults
    list) that does, without composing (None when none does; interpolations stay unresolved)."""
    cfg = OmegaConf.load(CONF_DIR / group / f"{name}.yaml")
    if key in cfg:
        return cfg[key]
    for base in cfg.get("defaults", []):
        if isinstance(base, str) and base != "_self_":
            value = option_value(group, base, key)
            if value is not None:
                return value
    return None


def compose(overrides: list[str] = ()) -> DictConfig:
    """The run config ``python -m asymq *overrides`` would train (without the hydra node)."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("config", list(overrides))


# --- a run config's groups as the builders and the checks read them ---------------------------
def loss_params(loss_cfg: DictConfig) -> dict[str, float | None]:
    """The loss's parameters (T, clip, ...): its config without _target_ and name."""
    return {k: v for k, v in loss_cfg.items() if k not in ("_target_", "name")}


TRAINER_KEYS = ("learning_starts", "buffer_size", "batch_size", "utd")  # algo.* that the trainer and buffer read


def algo_kwargs(algo_cfg: DictConfig) -> dict:
    """The algo config's settings (without _target_ and the per-family tables), as Agent.check takes them."""
    algo = OmegaConf.to_container(algo_cfg, resolve=True)
    return {k: v for k, v in algo.items() if k not in ("_target_", "families")}


def agent_kwargs(algo_cfg: DictConfig) -> dict:
    """The agent's own constructor arguments: the algo settings but its name and TRAINER_KEYS."""
    return {k: v for k, v in algo_kwargs(algo_cfg).items() if k not in ("name", *TRAINER_KEYS)}
