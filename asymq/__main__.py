"""``python -m asymq k=v ...``: Hydra composes conf/ into one run config and trains it."""
from __future__ import annotations

import difflib
import logging
import os
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from asymq.config import CONF_DIR, compose, options

log = logging.getLogger("asymq")


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from asymq.train import ConfigError, FinishedRun, RunFailed, train

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:
        [result] = train([cfg], [run_dir], [list(hc.overrides.task)], [hc])
    except FinishedRun as done:
        if hc.mode == RunMode.RUN:
            print(f"error: {done}", file=sys.stderr)
            sys.exit(2)
        log.info("%s", done.skipping)  # a relaunched sweep
        return done.final_return
    except ConfigError as err:
        if hc.mode == RunMode.MULTIRUN:
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    if result is None:
        failed = RunFailed(run_dir)
        if hc.mode == RunMode.MULTIRUN:
            raise failed
        log.error("%s", failed)
        sys.exit(1)
    log.info("finished: final evaluation return %.2f (%s)", result, run_dir)
    return result


def check_output_dirs(argv: list[str]) -> str | None:
    """One sentence when a ``hydra.run.dir``/``hydra.sweep.dir`` on the command line is a file or
    cannot be created or written (Hydra would fail there with a traceback)."""
    for arg in argv:
        key, _, value = arg.lstrip("+").partition("=")
        if key not in ("hydra.run.dir", "hydra.sweep.dir") or not value or "${" in value:
            continue
        path = Path(value)
        if path.exists() and not path.is_dir():
            return f"{key}={value} is a file, not a directory; choose another {key}."
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            return f"{key}={value} cannot be created ({err.strerror}); choose a {key} you can write to."
        if not os.access(path, os.W_OK | os.X_OK):
            return f"{key}={value} is not writable; choose a {key} you can write to."
    return None


def groups() -> list[str]:
    """The config groups config.yaml's defaults list picks from (its "optional paper" is paper)."""
    defaults = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "config.yaml").defaults)
    return [key.split()[-1] for entry in defaults if isinstance(entry, dict) for key in entry]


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


def print_choices() -> None:
    """``--help``'s first part (Hydra's template in config.yaml prints the config after it)."""
    print("python -m asymq [GROUP=CHOICE ...] [KEY=VALUE ...]    (--multirun: a sweep; README.md, docs/reference.md)\n")
    print("== Choices (GROUP=CHOICE) ==")
    for group in groups():
        if group != "paper":  # chosen by algo, loss and env, not on the command line
            print(f"{group}: {', '.join(options(group))}")
    print("(paper: the paper's settings for the chosen algo, loss and env, conf/paper/, picked by itself)\n")


if __name__ == "__main__":
    # Each run owns its W&B service. One inherited through WANDB_SERVICE (from a parent process that
    # used wandb) outlives a killed run and keeps its run id "in use", so the resume could not rejoin it.
    os.environ.pop("WANDB_SERVICE", None)
    if "--help" in sys.argv[1:] or "-h" in sys.argv[1:]:
        print_choices()
    problem = check_choices(sys.argv[1:]) or check_keys(sys.argv[1:]) or check_output_dirs(sys.argv[1:])
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(2)
    try:
        main()
    except KeyboardInterrupt:  # Ctrl-C before the training loop (it checkpoints and exits by itself)
        print("interrupted before training started; nothing to resume yet", file=sys.stderr)
        sys.exit(130)
