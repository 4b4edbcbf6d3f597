"""The command line's overrides checked before Hydra composes them: a misspelt choice or key, or an
output directory that cannot be written, is one sentence naming the fix (``python -m asymq`` and
``asymq.train_from`` both ask ``problem``)."""

from __future__ import annotations

import difflib
import functools
import os
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from asymq.config import CONF_DIR, compose, options


def problem(overrides: list[str]) -> str | None:
    """The first sentence any check below has for ``overrides``, or None."""
    return check_choices(overrides) or check_keys(overrides) or check_output_dirs(overrides)


def check_output_dirs(argv: list[str]) -> str | None:
    """One sentence when a ``hydra.run.dir``/``hydra.sweep.dir`` on the command line is empty, is a
    file, or cannot be created or written (Hydra would fail there with a traceback, or train into
    the current directory)."""
    made: list[Path] = []  # the dirs made here, removed again when a later one is refused
    sentence = _output_dir_problem(argv, made)
    if sentence:
        for path in reversed(made):
            try:
                path.rmdir()
            except OSError:
                pass
    return sentence


def _output_dir_problem(argv: list[str], made: list[Path]) -> str | None:
    for arg in argv:
        key, _, value = arg.lstrip("+").partition("=")
        if key not in ("hydra.run.dir", "hydra.sweep.dir") or "${" in value:
            continue
        if not value.strip():  # an unset shell variable: Hydra would train into the current directory
            return (
                f"{key}= is empty (an unset shell variable?); give it a directory, or leave {key} out for the default."
            )
        path = Path(value)
        if path.exists() and not path.is_dir():
            return f"{key}={value} is a file, not a directory; choose another {key}."
        try:
            missing = [p for p in (path, *path.parents) if not p.exists()]
            path.mkdir(parents=True, exist_ok=True)
            made += reversed(missing)  # outermost first, so the innermost is removed first
        except OSError as err:
            return f"{key}={value} cannot be created ({err.strerror}); choose a {key} you can write to."
        if not os.access(path, os.W_OK | os.X_OK):
            return f"{key}={value} is not writable; choose a {key} you can write to."
    return None


@functools.cache
def groups() -> tuple[str, ...]:
    """The config groups config.yaml's defaults list picks from (its "optional paper" is paper),
    read once: every check asks it for every argument."""
    defaults = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "config.yaml").defaults)
    return tuple(key.split()[-1] for entry in defaults if isinstance(entry, dict) for key in entry)


# Flags that take configs from elsewhere than asymq/conf: Hydra alone can judge their choices and keys.
OTHER_CONFIGS = ("--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn", "hydra.searchpath")


def check_choices(argv: list[str]) -> str | None:
    """One sentence when a config group on the command line (``env=hoper``, ``--multirun
    loss=mse,smsee``) names none of its configs: the closest one, and the group's choices. Hydra
    would print its own list, with the bases (``_mujoco``) among the choices."""
    if any(arg.partition("=")[0] in OTHER_CONFIGS for arg in argv):
        return None
    for arg in argv:
        key, _, value = arg.lstrip("+").partition("=")
        if key not in groups() or not value or any(c in value for c in "()[]{}$*"):
            continue  # not a group, or a sweep function (glob(*), choice(...)) or interpolation
        for choice in (c.strip().strip("'\"") for c in value.split(",")):
            if choice in options(key):
                continue
            if choice == "null":
                return f"{key}=null names no {key} config; leave {key} out (or write ~{key}) for none."
            close = difflib.get_close_matches(choice, options(key), n=1)
            hint = f" (did you mean {key}={close[0]}?)" if close else ""
            return f"{key}={choice} names no {key} config{hint}; choose from {', '.join(options(key))}."
    return None


def check_keys(argv: list[str]) -> str | None:
    """One sentence when a ``key=value`` on the command line sets a key the config does not have
    (``totl_steps=5``, ``algo.hiden=[64]``, ``bais.points=2``): the closest key, or the keys beside
    it. Hydra would say "Key 'hiden' is not in struct" and suggest ``+algo.hiden``, which adds a key
    nothing reads."""
    picks, keys = [], []
    for arg in argv:
        key, eq, value = arg.partition("=")
        if key in OTHER_CONFIGS:
            return None
        if not eq or arg.startswith("-") or key.startswith(("hydra", "~")) or any(c in key for c in "/@"):
            continue
        if key.lstrip("+") in ("sweep", "campaign"):
            return None  # a preset's sweep picks algo, loss and env per job: one composition cannot tell
        if key.lstrip("+") in groups():
            picks.append(f"{key}={value.split(',')[0]}")  # the config of a sweep's first choice
        elif key.startswith("+"):
            picks += [] if "," in value else [arg]
        else:
            keys.append(key)
    if not keys:
        return None
    try:
        cfg = compose(picks)
    except Exception:  # noqa: BLE001 - any other problem: Hydra reports it as it composes
        return None
    for key in keys:
        node, parts = cfg, key.split(".")
        for i, part in enumerate(parts):
            if not isinstance(node, DictConfig):
                break  # below a list or a value: Hydra judges it
            if part not in node:
                return missing_key(node, parts[:i], part, key)
            try:
                node = node[part]
            except Exception:  # noqa: BLE001 - an interpolation that resolves only in a run
                break
    return None


def missing_key(node: DictConfig, parents: list[str], name: str, key: str) -> str:
    """The sentence for ``name``, which ``node`` (at ``parents``) lacks, where ``key`` was set."""
    from asymq.envs import OPTIONAL_KEYS

    parent = ".".join(parents)
    full = ".".join([*parents, name])
    where = f"{parent}={node.name}" if parent in groups() and "name" in node else parent or "the config"
    if parents == ["env"] and name in OPTIONAL_KEYS:
        return f"{full} is an optional key that {where} does not set; add it with +{key}=VALUE."
    siblings = [k for k in node if k not in ("_target_", "name")]
    if not siblings:
        return f"{where} has no keys; remove {key}."
    close = difflib.get_close_matches(name, siblings, n=1)
    hint = f"did you mean {parent + '.' if parent else ''}{close[0]}?" if close else f"its keys: {', '.join(siblings)}"
    return f"{full} is not a key of {where} ({hint}); correct its name (python -m asymq --help prints the config)."
