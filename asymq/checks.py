"""Every check of a run config that needs nothing built: values and types of each setting (from
the annotations of the agent's and the loss's constructors), the action space, the schedule
keys, W&B, the device, and that the members of a population may train together. Each failure is
one ConfigError sentence naming the fix, before any environment or network exists
(docs/design.md#data-path)."""

from __future__ import annotations

import inspect
import math
import types
import typing

import torch
from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from asymq import bias, envs
from asymq.agents.base import Agent
from asymq.config import TRAINER_KEYS, ConfigError, algo_kwargs, loss_params, option_value, options
from asymq.losses import CriticLoss
from asymq.nets import PRECISIONS
from asymq.recorder import wandb_key_problem
from asymq.rundir import shape_key


def check_device(device: str) -> None:
    """``device`` must be auto, cpu or cuda, and cuda only where there is a usable GPU."""
    if device not in ("auto", "cpu", "cuda"):
        raise ConfigError(f"device must be auto, cpu or cuda (got {device}).")
    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but this machine has no usable CUDA GPU; use device=cpu or device=auto.")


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
        f"the continuous ones ({', '.join(algos['continuous'])}) fit {short(envs_of['continuous'])}."
    )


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
        raise ConfigError(
            f"{group}._target_={target} is not an asymq {base.__name__} class; pick a file of "
            f"conf/{group}/ with {group}=NAME instead of setting {group}._target_."
        )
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
    return {float: "a number", int: "a whole number", bool: "true or false", str: "a string", type(None): "null"}.get(
        hint, str(hint)
    )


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
            raise ConfigError(
                f"{group}.{key} is not a setting of {group}={name} ({have}); remove it or correct its name."
            )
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
        raise ConfigError(
            f"total_steps ({cfg.total_steps}) must be a multiple of env.num_envs "
            f"({cfg.env.num_envs}): every step moves all of a run's envs."
        )
    if not int(cfg.total_steps) > int(cfg.algo.learning_starts):
        raise ConfigError(
            f"total_steps ({cfg.total_steps}) must exceed algo.learning_starts "
            f"({cfg.algo.learning_starts}): raise total_steps or lower algo.learning_starts."
        )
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
    check_device(cfg.device)


def check_population(cfgs: list[DictConfig]) -> None:
    """Members of one population share everything but the seed and the loss (rundir.shape_key)."""
    first = shape_key(cfgs[0])
    for cfg in cfgs[1:]:
        other = shape_key(cfg)
        if other != first:
            keys = sorted(k for k in set(first) | set(other) if first.get(k) != other.get(k))
            raise ConfigError(
                f"runs in one population may differ only in seed and loss, "
                f"not in {', '.join(keys)}; train them separately."
            )


def check_spec(cfg: DictConfig, spec: envs.EnvSpec) -> None:
    """The env the config names has the kind of actions its env config says (the one check that
    needs the env's spaces: env.id may be set by hand)."""
    if (spec.n_actions is not None) != (cfg.env.actions == "discrete"):
        kind = "discrete" if spec.n_actions is not None else "continuous"
        raise ConfigError(
            f"env.id={cfg.env.id} has {kind} actions, but env={cfg.env.name} is configured for "
            f"{cfg.env.actions} ones; choose that env's own config (env=NAME) instead of setting env.id."
        )
